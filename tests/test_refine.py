"""Refinement: never worse than the GA under the exact model, bounds respected, no recompile."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytestmark = pytest.mark.slow  # the refinement compiles the surrogate and the planner with it (minutes on 2 cores); CI runs it in its slow pass

from conftest import box_faces_cloud

import scoopjax
from scoopjax.planning import refine

N = 256
CFG = scoopjax.ModelConfig(n_points=N)
STEPS, K = 8, 3
"""Small settings: one compile shared by every test (same static shapes)."""


def _sphere():
    v = np.random.default_rng(0).normal(size=(N, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return 0.0375 * v + [0, 0, 0.0375]


@pytest.mark.parametrize("seed", [0])
@pytest.mark.parametrize("shape", ["box", "sphere"])
def test_never_worse_than_ga(shape, seed):
    c = box_faces_cloud(N) if shape == "box" else _sphere()
    p = scoopjax.plan(c, [0, 0, 1], key=jax.random.key(seed), config=CFG)
    p2, r = refine.refine(jax.random.key(seed + 10), p, c, [0, 0, 1], steps=STEPS, k=K, config=CFG)
    assert float(p2.fitness) >= float(p.fitness)
    assert float(r.fitness_start) == pytest.approx(float(p.fitness), abs=1e-6)
    # The returned plan is what the exact model says at its x.
    ev = scoopjax.evaluate(np.asarray(p2.x), c, [0, 0, 1], config=CFG)
    assert float(ev.fitness) == pytest.approx(float(p2.fitness), abs=1e-6)
    b = scoopjax.Bounds.default()
    assert bool(jnp.all((p2.x >= b.lower - 1e-6) & (p2.x <= b.upper + 1e-6)))
    assert bool(jnp.all(jnp.diff(r.history) >= 0))
    if not bool(r.improved):
        np.testing.assert_array_equal(np.asarray(p2.x), np.asarray(p.x))


def test_refine_x_keeps_start_when_surrogate_misleads():
    """A surrogate pointing away from the optimum cannot make the result worse."""
    ex = lambda X: -jnp.sum((X - 0.5) ** 2, axis=1)
    soft = lambda x, t: jnp.sum((x - 0.5) ** 2)  # ascent moves away from 0.5
    prm = refine.RefineParams.default()
    x0 = jnp.full((2, 5), 0.5)
    r = refine.refine_x(jax.random.key(0), x0, jnp.zeros(5), jnp.ones(5), soft, ex, prm, steps=5)
    assert not bool(r.improved)
    np.testing.assert_array_equal(np.asarray(r.x), np.asarray(x0[0]))


def test_no_recompile_on_second_call():
    c = box_faces_cloud(N)
    p = scoopjax.plan(c, [0, 0, 1], config=CFG)
    refine.refine(jax.random.key(0), p, c, [0, 0, 1], steps=STEPS, k=K, config=CFG)
    n0 = refine._refine_jit._cache_size()
    prm = refine.RefineParams.default()
    refine.refine(jax.random.key(5), p, c + 0.001, [0, 0, 1], steps=STEPS, k=K,
                  config=scoopjax.ModelConfig(n_points=N), params=prm)
    assert refine._refine_jit._cache_size() == n0
