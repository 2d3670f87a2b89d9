"""Simulated execution: a box is scooped, caged and lifted; misses fail; bad plans raise; backends agree."""

from __future__ import annotations

import math
import types

import jax
import numpy as np
import pytest

from scoopjax.hand import HandParams
from scoopjax.sim import (
    agreement_plans,
    ControllerConfig,
    ModelConfig,
    SimScene,
    box_plan,
    plan_for,
    simulate,
    simulate_batch,
)
from scoopjax.sim.controller import as_plan, schedule

ATOL_TILT = 1e-9  # rad; the tilt law is evaluated in closed form, so it hits α exactly
ATOL_LIFT_LAG = 0.005  # m; the stiff in-plane wrist servos lag their targets a little under load
ATOL_PREGRASP = 0.004  # m; the in-plane servo lags its moving target by ≈ v·kv/kp ≈ 3 mm
MIN_AGREEMENT = 0.9  # the requirement for C vs MJX success labels


@pytest.fixture(scope="module")
def scene() -> SimScene:
    return SimScene.box((0.06, 0.06, 0.04), mass=0.1)


def _events(res) -> dict[str, float]:
    return {e.name: e.time for e in res.contact_events}


def test_box_is_scooped_caged_and_lifted(scene):
    res = simulate(box_plan(scene, d=0.02), scene)
    assert res.success, res.reason
    ev = _events(res)
    ph = ControllerConfig().phase_times()
    # The scoop gets under the box during the slide, the box leaves the table only after caging.
    assert ph["approach"] <= ev["scoop_object"] <= ph["slide"]
    assert ev["lift_off"] >= ph["flex"]
    assert "dropped" not in ev
    assert res.lift >= 0.05 and res.slip <= 0.03
    # At the end of the slide the box rests on the scoop (a box fully on the scoop is dragged
    # along by its friction, as on the real hand, so its final d can be smaller than planned).
    i_slide = np.searchsorted(res.times, ph["slide"])
    o, h = res.object_trajectory[i_slide, :3], res.hand_trajectory[i_slide]
    p_h = _to_hand(h, o)
    assert 0.0 < p_h[0] < 0.16 and abs(p_h[1]) < 0.055 and 0.0 < p_h[2] < 0.04, p_h


def _to_hand(h: np.ndarray, p: np.ndarray) -> np.ndarray:
    """World point ``p`` (3,) in the hand frame of pose ``h`` = (position, quaternion w x y z)."""
    w, x, y, z = h[3:]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return R.T @ (p - h[:3])


def test_scoop_that_misses_fails(scene):
    p = box_plan(scene, d=0.02)
    T = np.array(p["T_world_hand"])
    T[:3, 3] += 0.2 * T[:3, 1]  # 20 cm sideways: the scoop passes beside the box
    res = simulate(dict(p, T_world_hand=T.tolist()), scene)
    assert not res.success
    assert "never touched" in res.reason
    assert "scoop_object" not in _events(res)


def test_pregrasp_pose_and_tilt_law(scene):
    """The hand reaches the planned pose at d* and the tilt reaches α there (not α·ln(D0/D*))."""
    alpha = math.radians(12.0)
    p = box_plan(scene, d=0.03, alpha=alpha)
    cfg, mc, hand = ControllerConfig(), ModelConfig(), HandParams()
    sch = schedule(as_plan(p), scene, hand=hand, model_cfg=mc, cfg=cfg)
    i_end = sch.phase_steps["slide"] - 1
    assert abs(sch.ctrl[i_end, 4] - alpha) <= ATOL_TILT
    # ω ∝ 1/D(t): tilt increments grow as the hand approaches the object.
    dtilt = np.diff(sch.ctrl[sch.phase_steps["approach"]:i_end, 4])
    assert np.all(np.diff(dtilt) > -1e-12)
    res = simulate(p, scene, record_every=1)
    T = np.array(p["T_world_hand"])
    expected = T[:3, 3] + float(hand.scoop_thickness) * np.array(p["plane_normal"])
    got = res.hand_trajectory[sch.phase_steps["slide"] + 25, :3]  # after 50 ms of settling at d*
    np.testing.assert_allclose(got, expected, atol=ATOL_PREGRASP)


ATOL_DIRECTION = 1e-9  # m; the targets are evaluated in closed form


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, -0.6, 0.8)])
def test_lift_is_against_gravity_and_transport_horizontal(normal):
    """Table, wall and slope: the hand rises by lift_height along world +z and then moves horizontally."""
    n = np.asarray(normal) / np.linalg.norm(normal)
    base = SimScene.box()
    sc = SimScene(base.parts, base.mass, object_pos=np.array([0.0, 0.0, 0.03]) + 0.02 * n, plane_normal=n,
                  plane_origin=np.zeros(3))
    cfg, mc, hand = ControllerConfig(), ModelConfig(), HandParams()
    sch = schedule(as_plan(plan_for(sc, [-0.5, 0.5, 0.02, 0.3, 0.1])), sc, hand=hand, model_cfg=mc, cfg=cfg)
    ps = sch.phase_steps
    world = lambda k: sc.R_world_plane @ sch.ctrl[k, :3]  # wrist slide targets in the world (m)
    lift = world(ps["lift"] - 1) - world(ps["scoop"] - 1)
    lift_in_plane = lift - (lift @ n) * n  # the part along n releases the press
    up_in_plane = np.array([0.0, 0.0, 1.0]) - n[2] * n
    np.testing.assert_allclose(lift_in_plane, cfg.lift_height * up_in_plane, atol=ATOL_DIRECTION)
    assert lift[2] > cfg.lift_height - ATOL_DIRECTION - cfg.press_depth
    move = world(ps["move"] - 1) - world(ps["lift"] - 1)
    assert abs(move[2]) <= ATOL_DIRECTION
    assert np.linalg.norm(move) == pytest.approx(np.hypot(*cfg.transport))


def test_box_scooped_down_a_wall_is_lifted_upward():
    """Sliding down a wall onto a box standing against it: the hand lifts it against gravity."""
    from scoopjax.sim.scene import box_vertices

    floor = (np.array([0.0, 0.0, -0.02]), np.array([0.5, 0.5, 0.02]))  # the table, as a box
    sc = SimScene((box_vertices((0.06, 0.06, 0.04)),), 0.1, object_pos=np.array([0.0, 0.0, 0.02]),
                  plane_normal=np.array([0.0, -1.0, 0.0]), plane_origin=np.array([0.0, 0.032, 0.0]), boxes=(floor,))
    res = simulate(plan_for(sc, [-0.5, 0.5, 0.02, -math.pi / 2, 0.0]), sc)  # γ = −90°: slide down, world −z
    assert res.success, res.reason
    cfg = ControllerConfig()
    i_caged = np.searchsorted(res.times, cfg.phase_times()["scoop"])
    moved = res.hand_trajectory[-1, :3] - res.hand_trajectory[i_caged, :3]
    assert moved[2] > 0.0  # up (the scoop tip had been stopped by the floor above its target)
    assert abs(moved[1]) <= cfg.press_depth + ATOL_LIFT_LAG  # not pulled off the wall along the normal
    assert abs(np.hypot(moved[0], moved[1]) - np.hypot(*cfg.transport)) <= ATOL_LIFT_LAG  # moved sideways
    assert res.object_trajectory[-1, 2] - res.object_trajectory[0, 2] >= cfg.success_lift


ATOL_PLANE = 1e-9  # m; kinematics only


def _palm_lowest_z(scene: SimScene, alpha: float, mc: ModelConfig) -> float:
    """World height of the palm's lowest point with H on the plane and the palm pitched by α."""
    import mujoco

    from scoopjax.sim import build_model

    m = build_model(scene, None, mc)
    d = mujoco.MjData(m)
    adr = lambda j: m.jnt_qposadr[m.joint(j).id]
    d.qpos[adr("wrist_z")] = float(HandParams().scoop_thickness)  # H on the scoop's top, as in schedule
    d.qpos[adr("wrist_pitch")] = d.qpos[adr("scoop_hinge")] = alpha  # scoop flat, palm tilted
    mujoco.mj_kinematics(m, d)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    low = []
    for g in range(m.ngeom):
        if m.geom(g).name.startswith("palm"):
            corners = signs * m.geom_size[g]
            low.append((d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T)[:, 2].min())
    return float(min(low))


@pytest.mark.parametrize("alpha_deg", [-20.0, -10.0, 0.0, 20.0])
def test_palm_stays_above_the_plane(scene, alpha_deg):
    """For every α in its bounds the stepped palm clears the table; the plain box dips at α = −20°."""
    alpha = math.radians(alpha_deg)
    assert _palm_lowest_z(scene, alpha, ModelConfig(palm_bevel=math.radians(20.0))) >= -ATOL_PLANE
    if alpha_deg == -20.0:
        assert _palm_lowest_z(scene, alpha, ModelConfig()) < -0.003  # 20 mm · sin 20° − 3 mm


def test_plan_object_and_dict_agree(scene):
    p = box_plan(scene)
    obj = types.SimpleNamespace(x=np.array(p["x"]), T_world_hand=np.array(p["T_world_hand"]),
                                plane_normal=np.array(p["plane_normal"]))
    a, b = simulate_batch([p, obj], scene)
    np.testing.assert_array_equal(a.object_trajectory, b.object_trajectory)  # C MuJoCo is deterministic


def test_recording_and_threads_do_not_change_results(scene):
    """The C rollouts are bit-identical with or without the recorded state (qpos), on 1 or 2 threads."""
    plans = [box_plan(scene), box_plan(scene, d=0.0, theta=(-1.2, 1.2)), box_plan(scene, gamma=2.0)]
    a = simulate_batch(plans, scene, nthread=2)
    b = simulate_batch(plans, scene, nthread=2, return_qpos=True)
    c = simulate_batch(plans, scene, nthread=1)
    for ra, rb, rc in zip(a, b, c):
        assert ra.qpos is None and rb.qpos.shape[0] == ra.times.size
        for r in (rb, rc):
            assert (r.success, r.reason, r.lift, r.slip, r.contact_events) == (ra.success, ra.reason, ra.lift, ra.slip,
                                                                                ra.contact_events)
            np.testing.assert_array_equal(r.object_trajectory, ra.object_trajectory)
            np.testing.assert_array_equal(r.hand_trajectory, ra.hand_trajectory)
            np.testing.assert_array_equal(r.wrist_force, ra.wrist_force)


def test_key_perturbs_start_pose(scene):
    p = box_plan(scene)
    a = simulate(p, scene, key=jax.random.key(0))
    b = simulate(p, scene, key=jax.random.key(1))
    c = simulate(p, scene)
    assert not np.allclose(a.object_trajectory[0], b.object_trajectory[0])
    assert not np.allclose(a.object_trajectory[0], c.object_trajectory[0])
    assert a.success and b.success, (a.reason, b.reason)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda p: p.update(x=[math.nan, 0.5, 0.02, 0.0, 0.0]), "non-finite"),
        (lambda p: p.update(x=[0.3, 0.5, 0.02, 0.0, 0.0]), r"θR"),
        (lambda p: p.update(x=[-0.3, 0.5, 0.2, 0.0, 0.0]), r"x\[2\] \(d\)"),
        (lambda p: p.update(x=[-0.3, 0.5, 0.02, 0.0, 0.6]), r"α"),
        (lambda p: p.update(x=[-0.3, 0.5, 0.02]), "shape"),
        (lambda p: p.update(T_world_hand=(2 * np.eye(4)).tolist()), "rigid"),
        (lambda p: p.update(T_world_hand=[[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]), "plane normal"),
        (lambda p: p.pop("plane_normal"), "lacks"),
    ],
)
def test_bad_plans_raise(scene, change, match):
    p = box_plan(scene)
    change(p)
    with pytest.raises(ValueError, match=match):
        simulate(p, scene)


def test_unknown_backend_raises(scene):
    with pytest.raises(ValueError, match="backend"):
        simulate(box_plan(scene), scene, backend="bullet")


@pytest.mark.slow
def test_backends_agree(scene):
    """C MuJoCo and MJX give the same success label on ≥ 90 % of 16 fixed plans (one MJX compile)."""
    plans = agreement_plans(scene)
    rc = simulate_batch(plans, scene, backend="mujoco")
    rj = simulate_batch(plans, scene, backend="mjx")
    agree = np.mean([a.success == b.success for a, b in zip(rc, rj)])
    assert agree >= MIN_AGREEMENT, [(a.success, b.success, a.reason, b.reason) for a, b in zip(rc, rj)]
    assert rc[0].success and rj[0].success
    assert not any(r.success for r in rc[-2:] + rj[-2:])


# A fingertip capsule over the far top edge of a box (measured in a rollout): its end is 0.1 mm
# past the box's top plane, 5.5 mm outside the side face. Box-mesh frame, metres.
_TIP_END = (0.0201, 0.0092, 0.0355)
_TIP_AXIS = (0.58, 0.73, 0.36)
ATOL_CONTACT_DIST = 2e-4  # m; float32 MJX vs float64 C, and a sphere on the segment vs the capsule


def _edge_capsule_model():
    import mujoco

    from scoopjax.sim.scene import box_vertices

    ax = np.asarray(_TIP_AXIS) / np.linalg.norm(_TIP_AXIS)
    a = np.asarray(_TIP_END)
    b = a + 0.035 * ax
    verts = " ".join(f"{v:.6f}" for v in box_vertices((0.04, 0.06, 0.06)).ravel())
    xml = f"""<mujoco><asset><mesh name="box" vertex="{verts}"/></asset><worldbody>
      <body><freejoint/><geom name="box" type="mesh" mesh="box" mass="0.1"/></body>
      <geom name="tip" type="capsule" fromto="{' '.join(map(str, a))} {' '.join(map(str, b))}" size="0.008"/>
    </worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def test_mjx_capsule_edge_contact_is_guarded():
    """MJX's own capsule-convex misses this contact; the guarded collider reports C MuJoCo's depth."""
    import mujoco
    from mujoco import mjx

    from scoopjax.sim.mjx_collision import patched_capsule_convex

    m = _edge_capsule_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon >= 1
    c_dist = min(c.dist for c in d.contact[:d.ncon])
    assert c_dist < -0.002  # the tip penetrates the box by ≈ 2.5 mm

    mx = mjx.put_model(m)

    def mjx_min_dist():  # traced afresh on every call, so the patch state at call time applies
        def dists():
            dx = mjx.make_data(mx)
            return mjx.collision(mx, mjx.kinematics(mx, dx))._impl.contact.dist

        return float(np.min(np.asarray(jax.jit(dists)())))

    assert mjx_min_dist() >= 0.0  # MJX alone: no contact (the false negative this guards against)
    with patched_capsule_convex():
        guarded = mjx_min_dist()
    assert abs(guarded - c_dist) <= ATOL_CONTACT_DIST, (guarded, c_dist)
