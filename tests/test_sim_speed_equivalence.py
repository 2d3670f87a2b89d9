"""The C backend's speed-ups change no outcome: each is checked against the plain way of doing the same.

* scene groups run at once (``rollout._run_concurrently``) give what one call per scene gives;
* the thread count (which MjData and which thread step a rollout) does not matter;
* the controller's per-phase row subsets give each rollout what a batch of that rollout alone gives
  (same measurements, same chunk lengths);
* the start collisions found in the stepper's initial forward pass are those of a separate pass;
* a rollout gives the same alone as in any batch (the control grid is the same for every rollout).

Equality is exact (bit for bit): these are the same floating-point operations, only scheduled or
batched differently.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mujoco import rollout as mj_rollout

from scoopjax.model.hand import HandParams
from scoopjax.sim import (
    ControllerConfig,
    PhysicsConfig,
    SimScene,
    box_plan,
    build_model,
    scoring,
    simulate_batch,
    steppers,
)
from scoopjax.sim import closed_loop as ctl_mod
from scoopjax.sim import rollout as rollout_mod
from scoopjax.sim.controller import as_plan
from scoopjax.sim.schedule import schedule

SEED = 0


@pytest.fixture(scope="module")
def scene() -> SimScene:
    return SimScene.box((0.06, 0.06, 0.04), mass=0.1)


def _plans(scene: SimScene, n: int) -> list[dict]:
    rng = np.random.default_rng(SEED)
    return [box_plan(scene, d=rng.uniform(0, 0.05), gamma=rng.uniform(-3, 3), alpha=rng.uniform(-0.3, 0.3),
                     theta=(rng.uniform(-1.5, 0), rng.uniform(0, 1.5))) for _ in range(n)]


def _fields(r) -> list:
    """Every field of a SimResult but its timings, arrays as bytes (NaN == NaN, exact floats)."""
    out = []
    for f in dataclasses.fields(r):
        if f.name == "timings":
            continue
        v = getattr(r, f.name)
        out.append((f.name, v.dtype.str, v.shape, v.tobytes()) if isinstance(v, np.ndarray) else (f.name, repr(v)))
    return out


def _moved(scene: SimScene, dx: float) -> SimScene:
    return dataclasses.replace(scene, object_pos=np.asarray(scene.object_pos, float) + np.array([dx, 0.0, 0.0]))


def test_concurrent_scene_groups_equal_one_call_per_scene(scene):
    """Three scenes in one call (groups run at once, on pools of their own) = one call per scene."""
    worlds = [scene, _moved(scene, 0.004), _moved(scene, -0.003)]
    plans = _plans(scene, 2)
    together = simulate_batch([p for p in plans for _ in worlds], [w for _ in plans for w in worlds], nthread=2,
                              return_qpos=True)
    apart = {j: simulate_batch(plans, w, nthread=2, return_qpos=True) for j, w in enumerate(worlds)}
    for i in range(len(plans)):
        for j in range(len(worlds)):
            assert _fields(together[i * len(worlds) + j]) == _fields(apart[j][i])


def test_thread_count_does_not_change_outcomes(scene):
    """One thread or two: the same rollouts, bit for bit (each chunk starts from its own saved state)."""
    plans = _plans(scene, 3)
    one = simulate_batch(plans, scene, nthread=1)
    two = simulate_batch(plans, scene, nthread=2)
    assert [_fields(r) for r in one] == [_fields(r) for r in two]


def test_controller_rows_do_not_depend_on_the_batch(scene, monkeypatch):
    """Replaying a batch's measurements row by row (same chunk lengths) gives each row's controls exactly."""
    plans = _plans(scene, 4)
    calls = []
    real = ctl_mod.ClosedLoop.controls

    def record(self, t, step, m, active):
        # the measurement's fields may be views of the stepper's last sensor row, which the next chunk overwrites
        frozen = ctl_mod.Measurement(**{f.name: np.array(getattr(m, f.name)) for f in dataclasses.fields(m)})
        u = real(self, t, step, m, active)
        calls.append((t, step, frozen, active.copy(), u))
        return u

    monkeypatch.setattr(ctl_mod.ClosedLoop, "controls", record)
    simulate_batch(plans, scene, nthread=1)
    monkeypatch.setattr(ctl_mod.ClosedLoop, "controls", real)
    phys, cfg = PhysicsConfig(), ControllerConfig()
    phases_seen = set()
    for b, p in enumerate(plans):
        alone = ctl_mod.ClosedLoop([schedule(as_plan(p), scene, hand=HandParams(), physics=phys, cfg=cfg)], phys, cfg)
        for t, step, m, active, u in calls:
            if not active[b]:
                break
            row = ctl_mod.Measurement(**{f.name: getattr(m, f.name)[b:b + 1] for f in dataclasses.fields(m)})
            mine = alone.controls(t, step, row, np.ones(1, bool))
            phases_seen.add(int(alone.phase[0]))
            np.testing.assert_array_equal(mine[0], u[b])
    assert phases_seen >= {0, 1, 2, 3, 4, 5, 6, 7}  # every phase's branch was compared


def test_a_rollout_is_the_same_alone_and_in_any_batch(scene):
    """Each plan simulated alone gives, bit for bit, what it gives in a batch of other plans (and in
    the reversed batch): every rollout decides on the same control-period grid, so its control
    instants, and each chunk's solver start, do not depend on the other rollouts."""
    plans = _plans(scene, 6)
    together = simulate_batch(plans, scene, nthread=2, return_qpos=True)
    reversed_ = simulate_batch(plans[::-1], scene, nthread=2, return_qpos=True)[::-1]
    assert len({r.steps for r in together}) > 1  # the batch mixes rollouts of different lengths
    assert len({r.success for r in together}) == 2  # and successes with failures (early stops)
    for i, p in enumerate(plans):
        alone = simulate_batch([p], scene, nthread=1, return_qpos=True)[0]
        assert _fields(alone) == _fields(together[i]) == _fields(reversed_[i]), i


def test_start_collisions_of_the_stepper_equal_a_separate_pass(scene):
    """The stepper's initial forward pass reports the same penetrating pairs as ``_start_collisions``."""
    p = box_plan(scene)
    sch = schedule(as_plan(p), scene, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
    start = scene.R_world_plane @ sch.wrist0[:3] + scene.plane_origin
    blocked = dataclasses.replace(scene, boxes=((start + [0.0, 0.0, 0.05], np.array([0.01, 0.01, 0.05])),))
    for sc in (scene, blocked):
        m = build_model(sc)
        qpos0 = np.stack([rollout_mod._initial_qpos(m, sch, None)] * 2)
        stepper = steppers.chunk_stepper("mujoco", m, qpos0)
        assert stepper.start_collisions == steppers.start_collisions(m, qpos0)
    assert stepper.start_collisions[0]  # the blocked start has pairs


def test_stepper_on_its_own_pool_equals_the_persistent_pool(scene):
    """A chunk on a ``mujoco.rollout.Rollout`` of the stepper's own gives the persistent pool's sensors."""
    m = build_model(scene)
    sch = schedule(as_plan(box_plan(scene)), scene, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
    qpos0 = np.stack([rollout_mod._initial_qpos(m, sch, None)] * 3)
    ctrl = np.tile(np.r_[sch.wrist0, sch.theta, 0.0, 0.0][None, None], (3, 40, 1))
    idx = np.arange(3)
    a = steppers.chunk_stepper("mujoco", m, qpos0, nthread=2).step(idx, ctrl, False)[0]
    with mj_rollout.Rollout(nthread=2) as pool:
        b = steppers.chunk_stepper("mujoco", m, qpos0, nthread=2, pool=pool).step(idx, ctrl, False)[0]
    np.testing.assert_array_equal(a, b)


def test_per_model_caches_are_bounded(monkeypatch):
    """The per-model caches (sensor layouts, MjData, MJX programs) keep at most MODEL_CACHE_SIZE
    entries, dropping the oldest, and a dropped model's layout is recomputed equal."""
    monkeypatch.setattr(steppers, "MODEL_CACHE_SIZE", 2)
    cache = {}
    for i in range(5):
        steppers.remember(cache, i, str(i))
    assert list(cache) == [3, 4]
    m = build_model(SimScene.box())
    monkeypatch.setattr(scoring, "_LAYOUTS", {})
    first = scoring.layout(m)
    for i in range(3):  # push m's entry out
        steppers.remember(scoring._LAYOUTS, ("other", i), (None, {}))
    assert id(m) not in scoring._LAYOUTS and len(scoring._LAYOUTS) == 2
    again = scoring.layout(m)
    assert again.keys() == first.keys() and all(np.array_equal(np.asarray(again[k]), np.asarray(first[k]))
                                                 for k in first)
