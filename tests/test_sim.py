"""Simulated execution: a box is scooped, caged and lifted; misses fail; bad plans raise; backends agree."""

from __future__ import annotations

import math
import types

import jax
import numpy as np
import pytest

from scoopjax.model.hand import HandParams
from scoopjax.sim import (
    ControllerConfig,
    PhysicsConfig,
    SimScene,
    agreement_plans,
    box_plan,
    plan_for,
    simulate,
    simulate_batch,
)
from scoopjax.sim.closed_loop import ClosedLoop, Measurement
from scoopjax.sim.controller import PHASES, as_plan
from scoopjax.sim.schedule import schedule
from scoopjax.sim.success import SuccessConfig

ATOL_TILT_REL = 0.03  # relative; the tilt is integrated once per control period from the D measured at its start
ATOL_LIFT_LAG = 0.005  # m; the stiff in-plane wrist servos lag their targets a little under load
ATOL_DIRECTION = 1e-9  # m; the targets are evaluated in closed form from the (ideal) measurements
MAX_FINGER_FORCE_PER_WEIGHT = 10.0  # the bound on the peak finger force (× object weight)
REL_EQUILIBRIUM = 0.05  # relative; the wrist and dovetail servos are compliant, the joints settle to ≈ 3 %
MIN_AGREEMENT = 0.9  # the requirement for C vs MJX success labels
ATOL_SOFT_LIMIT = 3e-3  # rad; MuJoCo's joint limits are soft constraints: a pressed limit gives a little


@pytest.fixture(scope="module")
def scene() -> SimScene:
    return SimScene.box((0.06, 0.06, 0.04), mass=0.1)


def _events(res) -> dict[str, float]:
    return {e.name: e.time for e in res.contact_events}


def test_box_is_scooped_caged_and_lifted(scene):
    res = simulate(box_plan(scene, d=0.02), scene)
    assert res.success and res.failure == "" and res.finger_at_lift, res.reason
    ev = _events(res)
    # Phases in order; the scoop gets under the box during the slide, the box leaves the table
    # only after the fingers flexed; it is never dropped.
    names = [f"phase_{p}" for p in PHASES[1:]]
    assert [ev[n] for n in names] == sorted(ev[n] for n in names)
    assert ev["phase_slide"] <= ev["scoop_object"] <= ev["phase_flex"]
    assert ev["lift_off"] >= ev["phase_flex"]
    assert "dropped" not in ev
    assert res.lift >= 0.05 and res.slip <= 0.03
    assert res.start_collisions == ()
    weight = scene.mass * 9.81
    assert 0.0 < res.peak_finger_force <= MAX_FINGER_FORCE_PER_WEIGHT * weight
    # At the end of the slide the box rests on the scoop.
    i_slide = np.searchsorted(res.times, ev["phase_flex"])
    p_h = _to_hand(res.hand_trajectory[i_slide], res.object_trajectory[i_slide, :3])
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
    assert not res.success and res.failure == "not_lifted"
    assert "never touched" in res.reason
    assert "scoop_object" not in _events(res)


def _ideal_drive(sch, mc, cfg, scene, t_end=6.0, rides=False):
    """Run ``ClosedLoop`` on ideal measurements: every servo reaches its target, the object stays put
    (or, with ``rides``, moves with the hand from the start of the slide: it rides on the scoop).

    The wrist force exceeds the threshold once the hand is on the plane, the scoop motor's torque
    exceeds the stop torque once it closes. Returns the times, the (T, nu) targets and the loop.
    """
    cl = ClosedLoop([sch], mc, cfg)
    R_wp, o = scene.R_world_plane, np.asarray(scene.plane_origin, dtype=float)
    ts, rows = [], []
    t, step = 0.0, 0
    q = np.r_[sch.wrist0, 0.0][None]
    ctrl = None
    while t < t_end and cl.phase[0] < len(PHASES):
        if ctrl is not None:
            q = np.r_[ctrl[0, -1, :6], ctrl[0, -1, 9]][None]
        yaw, pitch = q[0, 3], q[0, 4]
        R_ph = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        hand_pos = o + R_wp @ q[0, :3]
        R_wh = R_wp @ R_ph  # the scoop stays flat: H is the yawed plane frame
        qw = np.zeros(4)
        import mujoco

        mujoco.mju_mat2Quat(qw, R_wh.ravel())
        del pitch
        on_plane = q[0, 2] <= sch.z_touch + 1e-9
        obj = np.asarray(scene.object_pos, dtype=float).copy()
        if rides and cl.phase[0] >= PHASES.index("slide"):
            x0 = cl.slide_x0[0]
            obj += R_wp @ np.r_[q[0, :2] - x0, 0.0]
        m = Measurement(q=q, wrist_force=np.array([[0.0, 0.0, 10.0 if on_plane else 0.0]]),
                        obj_pos=obj[None], obj_quat=scene.object_quat[None].astype(float),
                        hand_pos=hand_pos[None], hand_quat=qw[None],
                        f_scoop=np.array([2.0 if cl.closing[0] > 0.05 else 0.0]), palm_contact=np.zeros(1, bool))
        ctrl = cl.controls(t, step, m, np.ones(1, bool))
        if on_plane:  # the plane stops the normal axis: it presses but does not sink
            ctrl[0, :, 2] = np.maximum(ctrl[0, :, 2], np.where(cl.phase[0] <= 4, sch.z_touch, -np.inf))
        n = ctrl.shape[1]
        ts.append(t + mc.timestep * (np.arange(n) + 1))
        rows.append(ctrl[0])
        t += n * mc.timestep
        step += n
    return np.concatenate(ts), np.concatenate(rows), cl


def test_slide_tilt_law_and_stop_at_measured_dstar(scene):
    """With an object that does not move the slide ends at D*, and the tilt, ω = k (v/D) α with
    k = 1/ln(D0/D*), reaches α there and follows α·ln(D0/D)/ln(D0/D*) on the way (not α·ln(D0/D*))."""
    alpha = math.radians(12.0)
    cfg, mc, hand = ControllerConfig(), PhysicsConfig(), HandParams()
    sch = schedule(as_plan(box_plan(scene, d=0.03, alpha=alpha)), scene, hand=hand, physics=mc, cfg=cfg)
    t, u, cl = _ideal_drive(sch, mc, cfg, scene)
    assert cl.slide_reached[0] and not cl.slide_stalled[0]
    assert abs(cl.tilt_end[0] - alpha) <= ATOL_TILT_REL * alpha
    i0, i1 = cl.start_step[0, PHASES.index("slide")], cl.start_step[0, PHASES.index("flex")]
    travel = np.einsum("ti,i->t", u[i0:i1, :2] - u[i0, :2], sch.x_a[:2])
    D = sch.D0 - travel
    ref = alpha * np.log(sch.D0 / np.maximum(D, sch.D_star)) / math.log(sch.D0 / sch.D_star)
    np.testing.assert_allclose(u[i0:i1, 4], ref, atol=ATOL_TILT_REL * alpha)
    assert np.all(np.diff(u[i0:i1, 4]) >= -1e-12)  # ω ≥ 0 for α > 0, growing as D shrinks
    assert abs(travel[-1] - sch.slide_length) <= cfg.slide_speed * cfg.control_period + 1e-9


def test_slide_end_with_d_measured_once_or_by_camera(scene):
    """An object riding on the scoop: with d measured once (d(t) = d0 − travel) the slide ends
    after the planned travel, at α; with the camera the slide stops once the object stops
    approaching, after about one stall window, and is not counted as having reached d*."""
    alpha = math.radians(12.0)
    mc, hand = PhysicsConfig(), HandParams()
    for mode in ("once", "camera"):
        cfg = ControllerConfig(d_estimate=mode)
        sch = schedule(as_plan(box_plan(scene, d=0.03, alpha=alpha)), scene, hand=hand, physics=mc, cfg=cfg)
        t, u, cl = _ideal_drive(sch, mc, cfg, scene, rides=True)
        i0, i1 = cl.start_step[0, PHASES.index("slide")], cl.start_step[0, PHASES.index("flex")]
        travel = float((u[i1 - 1, :2] - u[i0, :2]) @ sch.x_a[:2])
        if mode == "once":
            assert abs(travel - sch.slide_length) <= cfg.slide_speed * cfg.control_period + 1e-9
            assert abs(cl.tilt_end[0] - alpha) <= ATOL_TILT_REL * alpha
            assert not cl.slide_stalled[0]
        else:
            assert cl.slide_stalled[0] and travel <= 2 * cfg.stall_travel + cfg.slide_speed * cfg.control_period
        assert not cl.slide_reached[0]  # the object really is D0 − D* farther out than planned
    with pytest.raises(ValueError, match="d_estimate"):
        ControllerConfig(d_estimate="lidar")


def test_blocked_slide_stops_on_the_wrist_force(scene):
    """A wall just beyond the box stops the scoop tip: the force guard ends the slide, the wrist
    force along the slide stays near its limit (without the guard the servo drove on into it)."""
    p = box_plan(scene, d=0.02)
    far = scene.object_pos + np.array([0.03 + 0.02 + 0.01, 0.0, 0.0])  # 20 mm behind the box's far face
    walled = SimScene(scene.parts, scene.mass, scene.object_pos, boxes=((far + [0.0, 0.0, 0.05], np.array([0.01, 0.2, 0.05])),))
    peak = {}
    for limit in (ControllerConfig().slide_force_limit, 0.0):
        r = simulate(p, walled, cfg=ControllerConfig(slide_force_limit=limit))
        ev = _events(r)
        i0, i1 = np.searchsorted(r.times, ev["phase_slide"]), np.searchsorted(r.times, ev["phase_flex"])
        peak[limit] = float(np.abs(r.wrist_force[i0:i1, 0]).max())
    guard = ControllerConfig().slide_force_limit
    assert peak[guard] <= 2.0 * guard < peak[0.0], peak


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, -0.6, 0.8)])
def test_lift_is_against_gravity_and_transport_horizontal(normal):
    """Table, wall and slope: the hand rises by lift_height along world +z and then moves horizontally."""
    n = np.asarray(normal) / np.linalg.norm(normal)
    base = SimScene.box()
    sc = SimScene(base.parts, base.mass, object_pos=np.array([0.0, 0.0, 0.03]) + 0.02 * n, plane_normal=n,
                  plane_origin=np.zeros(3))
    cfg, mc, hand = ControllerConfig(), PhysicsConfig(), HandParams()
    sch = schedule(as_plan(plan_for(sc, [-0.5, 0.5, 0.02, 0.3, 0.1])), sc, hand=hand, physics=mc, cfg=cfg)
    t, u, cl = _ideal_drive(sch, mc, cfg, sc)
    st = cl.start_step[0]
    world = lambda k: sc.R_world_plane @ u[k, :3]  # wrist slide targets in the world (m)
    i_lift, i_move, i_hold = (int(st[PHASES.index(p)]) for p in ("lift", "move", "hold"))
    lift = world(i_move - 1) - world(i_lift - 1)
    np.testing.assert_allclose(lift, cfg.lift_height * np.array([0.0, 0.0, 1.0]), atol=ATOL_DIRECTION)
    move = world(i_hold - 1) - world(i_move - 1)
    assert abs(move[2]) <= ATOL_DIRECTION
    assert np.linalg.norm(move) == pytest.approx(np.hypot(*cfg.transport))


def test_box_scooped_down_a_wall_is_lifted_upward():
    """Sliding down a wall onto a box standing against it (its tip down to the table, d = 60 mm): the
    hand lifts it against gravity (the fingers straight until the flex)."""
    from scoopjax.sim.scene import box_vertices

    floor = (np.array([0.0, 0.0, -0.02]), np.array([0.5, 0.5, 0.02]))  # the table, as a box
    sc = SimScene((box_vertices((0.06, 0.045, 0.04)),), 0.1, object_pos=np.array([0.0, 0.0075, 0.02]),
                  plane_normal=np.array([0.0, -1.0, 0.0]), plane_origin=np.array([0.0, 0.032, 0.0]), boxes=(floor,))
    plan = plan_for(sc, [-0.3, 0.3, 0.06, -math.pi / 2, 0.0])  # γ = −90°: slide down, world −z
    res = simulate(plan, sc, cfg=ControllerConfig(preclose=False))
    cfg = ControllerConfig()
    i_move = np.searchsorted(res.times, _events(res)["phase_move"])
    rose = res.object_trajectory[i_move, 2] - res.object_trajectory[0, 2]
    assert rose >= SuccessConfig().pickup_height, res.reason  # the box went up with the hand (its transport is not asserted)
    i_caged = np.searchsorted(res.times, _events(res)["phase_lift"])
    moved = res.hand_trajectory[-1, :3] - res.hand_trajectory[i_caged, :3]
    assert moved[2] > 0.0  # up (the scoop tip had been stopped by the floor)
    assert abs(moved[1]) <= ATOL_LIFT_LAG  # not pulled off the wall along the normal
    assert abs(np.hypot(moved[0], moved[1]) - np.hypot(*cfg.transport)) <= ATOL_LIFT_LAG  # moved sideways


def test_tendon_finger_is_underactuated():
    """One tendon, soft joints: with the proximal joint blocked the distal ones still flex, each to
    the static equilibrium τ/k of its tendon torque τ against its stiffness k (gravity off here: the
    fingers' own weight is ``test_success.test_a_horizontal_finger_carries_its_own_weight``)."""
    import mujoco

    from scoopjax.sim import hand_mjcf

    mc = PhysicsConfig()
    m = mujoco.MjModel.from_xml_string(hand_mjcf(HandParams(), mc))
    m.opt.gravity[:] = 0.0
    j1 = m.joint("flex_r1").id
    m.jnt_range[j1] = (0.0, 0.05)  # the proximal link blocked after 0.05 rad (an obstacle)
    d = mujoco.MjData(m)
    tau = 0.045  # N m per joint: an interior equilibrium (0.15 rad), the fingertips clear of the scoop
    d.ctrl[m.actuator("tendon").id] = tau
    for _ in range(3000):
        mujoco.mj_step(m, d)
    q = lambda nm: float(d.qpos[m.jnt_qposadr[m.joint(nm).id]])
    assert q("flex_r1") <= 0.05 + ATOL_SOFT_LIMIT
    for j in (2, 3, 4):
        assert q(f"flex_r{j}") == pytest.approx(tau / mc.flex_stiffness, rel=REL_EQUILIBRIUM)
        assert q(f"flex_l{j}") == pytest.approx(tau / mc.flex_stiffness, rel=REL_EQUILIBRIUM)


def test_free_finger_curls_onto_the_scoop_not_through_the_palm():
    """A finger that closes on nothing ends with its tip on the scoop in front of the palm face
    (the palm stops its distal links); without the palm contact it curled through the palm."""
    import mujoco

    from scoopjax.sim import hand_mjcf

    for contact in (True, False):
        m = mujoco.MjModel.from_xml_string(hand_mjcf(HandParams(), PhysicsConfig(finger_palm_contact=contact)))
        d = mujoco.MjData(m)
        d.ctrl[m.actuator("tendon").id] = ControllerConfig().tendon_force
        for _ in range(3000):
            mujoco.mj_step(m, d)
        x = [float(d.site_xpos[m.site(f"{s}_j{j}").id][0] - d.xpos[m.body("palm").id][0]) for s in "rl" for j in (2, 3, 4)]
        if contact:
            assert min(x) >= 0.0, x  # every joint and the tip in front of the palm's face x = 0
        else:
            assert min(x) < 0.0, x  # behind the palm's face: into it


def test_start_collisions_are_reported(scene):
    """A box where the hand starts: the rollout reports the penetrating hand–environment pairs."""
    p = box_plan(scene)
    sch = schedule(as_plan(p), scene, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
    start = scene.R_world_plane @ sch.wrist0[:3] + scene.plane_origin
    blocked = SimScene(scene.parts, scene.mass, scene.object_pos, boxes=((start + [0.0, 0.0, 0.05], np.array([0.01, 0.01, 0.05])),))
    assert simulate(p, scene).start_collisions == ()
    pairs = simulate(p, blocked).start_collisions
    assert pairs and all("box0" in pr for pr in pairs)


ATOL_PLANE = 1e-9  # m; kinematics only


def _palm_lowest_z(scene: SimScene, alpha: float, mc: PhysicsConfig) -> float:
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
    assert _palm_lowest_z(scene, alpha, PhysicsConfig(palm_bevel=math.radians(20.0))) >= -ATOL_PLANE
    if alpha_deg == -20.0:
        assert _palm_lowest_z(scene, alpha, PhysicsConfig()) < -0.003  # 20 mm · sin 20° − 3 mm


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
    for ra, rb, rc in zip(a, b, c, strict=True):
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
    # (whether the grasp survives the noise is measured by benchmarks/bench_robust_sim.py, not asserted here)
    assert a.start_collisions == b.start_collisions == ()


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
    agree = np.mean([a.success == b.success for a, b in zip(rc, rj, strict=True)])
    assert agree >= MIN_AGREEMENT, [(a.success, b.success, a.reason, b.reason) for a, b in zip(rc, rj, strict=True)]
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


ATOL_CENTROID = 1e-9  # m; two float64 computations of the same hull integrals


@pytest.mark.parametrize("name", ["apple", "metal_mug", "plastic_funnel", "screwdriver"])
def test_object_center_is_the_hulls_volume_centroid(name):
    """The scene's object centre (the controller's D reference) against trimesh's convex-hull mass
    properties, combined by volume, after a rotation and a shift of the object."""
    import trimesh

    from scoopjax.data import objects

    parts = [np.asarray(p.vertices, float) for p in objects.load(name).parts]
    q = np.array([math.cos(0.3), 0.0, math.sin(0.3), 0.0])  # 0.6 rad about y (w, x, y, z)
    pos = np.array([0.1, -0.2, 0.05])
    sc = SimScene(tuple(parts), 0.1, pos, object_quat=q)
    hulls = [trimesh.Trimesh(vertices=p).convex_hull for p in parts]
    vol = np.array([h.volume for h in hulls])
    c_local = (np.array([h.center_mass for h in hulls]) * vol[:, None]).sum(0) / vol.sum()
    R = np.array([[math.cos(0.6), 0.0, math.sin(0.6)], [0.0, 1.0, 0.0], [-math.sin(0.6), 0.0, math.cos(0.6)]])
    np.testing.assert_allclose(sc.object_center(), R @ c_local + pos, atol=ATOL_CENTROID)


ATOL_PRECLOSE = 0.03  # rad; the tendon holds k·q_pre against the spring joints, gravity and the soft dovetail servo
ATOL_SLIDE_END = 0.005  # m; the slide ends on the estimated D (d_estimate "once"), the hand lags its target


def test_preclosed_fingers_slide_on_the_table_down_a_wall():
    """A wall slide heading for the table with fingers longer than the scoop (the object far to the
    side, so only the table is in the way): straight fingers meet the table and block the slide short
    of d*; pre-closed to the planning model's posture (``model.hand.preclose_flexion_planes``), every
    joint at q_pre when the slide starts, the fingertips reach the table as the hand reaches d*."""
    import dataclasses

    import mujoco

    from scoopjax.sim import build_model
    from scoopjax.sim.scene import box_vertices

    floor = (np.array([0.0, 0.0, -0.02]), np.array([0.5, 0.5, 0.02]))
    sc = SimScene((box_vertices((0.06, 0.045, 0.04)),), 0.1, object_pos=np.array([0.0, 0.0075, 0.02]),
                  plane_normal=np.array([0.0, -1.0, 0.0]), plane_origin=np.array([0.0, 0.032, 0.0]), boxes=(floor,))
    plan = plan_for(sc, [-0.3, 0.3, 0.06, -math.pi / 2, 0.0])  # at d* the hinge is 140 mm above the table
    far = dataclasses.replace(sc, object_pos=sc.object_pos + [0.3, 0.0, 0.0])  # beside the slide: D unchanged
    sch = schedule(as_plan(plan), far, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
    assert 0.1 < sch.preclose_q < HandParams().flex_max  # 188 mm fingers, 140 mm to the table
    straight = simulate(plan, far, cfg=ControllerConfig(preclose=False))
    assert straight.d_error > 3 * ATOL_SLIDE_END, straight.d_error  # stopped by the fingers on the table
    res = simulate(plan, far, return_qpos=True)
    assert abs(res.d_error) <= ATOL_SLIDE_END, res.d_error
    m = build_model(far)
    d = mujoco.MjData(m)
    d.qpos[:] = res.qpos[np.searchsorted(res.times, _events(res)["phase_slide"])]
    q = [float(d.qpos[m.jnt_qposadr[m.joint(f"flex_{s}{j}").id]]) for s in "rl" for j in range(1, 5)]
    assert np.allclose(q, sch.preclose_q, atol=ATOL_PRECLOSE), (q, sch.preclose_q)
