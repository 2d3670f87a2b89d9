"""Splitting batched work over devices: two CPU devices give the single-device results.

The test process has one CPU device (its backend is already running), so the two-device run goes
to a subprocess that sets ``jax_num_cpu_devices`` before JAX starts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

pytestmark = pytest.mark.slow  # subprocesses with two JAX CPU devices compile the planner again (minutes on 2 cores); CI runs them in its slow pass

import scoopjax
from scoopjax.model.config import ModelConfig
from scoopjax.planning import parallel

ATOL_FIT = 1e-6  # the same per-row float32 arithmetic on either layout
N_POINTS = 256
SUBPROCESS_TIMEOUT_S = 600


def _ball(seed: int, n: int = 400, r: float = 0.035) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return r * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, r]


def _box(seed: int, n: int = 400) -> np.ndarray:
    p = np.random.default_rng(seed).uniform(-1, 1, size=(n, 3))
    k = np.argmax(np.abs(p), axis=1)
    p[np.arange(n), k] = np.sign(p[np.arange(n), k])
    return p * [0.03, 0.05, 0.02] + [0.0, 0.0, 0.02]


SCRIPT = textwrap.dedent(
    """
    import json, sys
    import jax
    jax.config.update("jax_num_cpu_devices", 2)
    import numpy as np
    sys.path.insert(0, {tests!r})
    import scoopjax
    from scoopjax.model.config import ModelConfig
    from test_parallel import _ball, _box
    cfg = ModelConfig(n_points={n})
    clouds = [_ball(0), _box(1), _ball(2)]
    p = scoopjax.plan(clouds[1], [0, 0, 1], key=jax.random.key(7), config=cfg)
    pb = scoopjax.plan_batch(clouds, [0, 0, 1], config=cfg)
    X = np.asarray(pb.x)[[0, 1, 2, 0]]
    ev = scoopjax.evaluate(X, clouds[1], [0, 0, 1], config=cfg)
    print(json.dumps(dict(devices=len(jax.devices()), plan_x=np.asarray(p.x).tolist(),
                          plan_fit=float(p.fitness), batch_fit=np.asarray(pb.fitness).tolist(),
                          eval_fit=np.asarray(ev.fitness).tolist())))
    """
)


@pytest.fixture(scope="module")
def two_devices() -> dict:
    tests = os.path.dirname(os.path.abspath(__file__))
    code = SCRIPT.format(tests=tests, n=N_POINTS)
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=SUBPROCESS_TIMEOUT_S)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_split_over_two_devices_matches_one(two_devices):
    assert two_devices["devices"] == 2
    cfg = ModelConfig(n_points=N_POINTS)
    clouds = [_ball(0), _box(1), _ball(2)]
    p = scoopjax.plan(clouds[1], [0, 0, 1], key=jax.random.key(7), config=cfg)
    pb = scoopjax.plan_batch(clouds, [0, 0, 1], config=cfg)  # 3 problems: padded to 4 on 2 devices
    X = np.asarray(pb.x)[[0, 1, 2, 0]]
    ev = scoopjax.evaluate(X, clouds[1], [0, 0, 1], config=cfg)
    np.testing.assert_allclose(two_devices["plan_x"], np.asarray(p.x), atol=1e-6)
    assert abs(two_devices["plan_fit"] - float(p.fitness)) <= ATOL_FIT
    np.testing.assert_allclose(two_devices["batch_fit"], np.asarray(pb.fitness), atol=ATOL_FIT)
    np.testing.assert_allclose(two_devices["eval_fit"], np.asarray(ev.fitness), atol=ATOL_FIT)


def test_one_device_leaves_the_function_alone():
    assert parallel.device_count() == 1  # the test process's backend
    f = jax.vmap(lambda v: v + 1.0)
    assert parallel.split_leading(f, 8) is f
