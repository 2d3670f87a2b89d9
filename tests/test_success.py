"""The success rules (``scoopjax.sim.success``), the disturbance force, the soft finger joints and the
support sensors, each against an analytic or a MuJoCo-C reference."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from scoopjax.model.hand import HandParams
from scoopjax.sim import (
    ControllerConfig,
    PhysicsConfig,
    SimScene,
    box_plan,
    hand_mjcf,
    plan_for,
    scoring,
    simulate,
    steppers,
)
from scoopjax.sim import rollout as R
from scoopjax.sim import success as S
from scoopjax.sim.controller import PHASES, as_plan
from scoopjax.sim.scene import box_vertices
from scoopjax.sim.schedule import schedule
from scoopjax.sim.success import DISTURBANCE_DIRECTIONS, SuccessConfig

G = 9.81
ATOL_FREE_FALL = 1e-6  # m; the discrete (semi-implicit Euler) free flight, written out below
ATOL_FLOAT = 1e-4  # m; an object whose weight is cancelled by the +z force drifts by round-off only
REL_STATICS = 0.05  # relative; the servos holding the wrist are compliant and the joints settle to ≈ 1 %
ATOL_STOP = 0.02  # rad; MuJoCo's joint limit is a soft constraint (solref 0.02 s): it penetrates a little
ATOL_ANGLE = 1e-9


def test_rules_thresholds_are_the_papers():
    cfg = SuccessConfig()
    h = cfg.pickup_height
    assert S.paper(h, h, True, True, cfg)
    assert not S.paper(h - 1e-6, h, True, True, cfg)  # not picked up
    assert not S.paper(0.1, h - 1e-6, True, True, cfg)  # fell during the transport
    assert not S.paper(0.1, 0.1, False, True, cfg)  # stopped before the end
    assert not S.paper(0.1, 0.1, True, False, cfg)  # not in the hand at the end
    assert not S.paper(float("nan"), 0.1, True, True, cfg)
    assert S.with_finger(True, True) and not S.with_finger(True, False) and not S.with_finger(False, True)
    lim_t, lim_r = cfg.disturbance_translation, cfg.disturbance_rotation
    assert S.disturbance(True, lim_t * 0.99, lim_r * 0.99, cfg)
    assert not S.disturbance(True, lim_t, 0.0, cfg) and not S.disturbance(True, 0.0, lim_r, cfg)
    assert not S.disturbance(False, 0.0, 0.0, cfg) and not S.disturbance(True, float("nan"), 0.0, cfg)
    assert cfg.disturbance_total == 0.0 and SuccessConfig(disturbance=True).disturbance_total == pytest.approx(3.0)
    with pytest.raises(ValueError, match="pickup_height"):
        SuccessConfig(pickup_height=-1.0)


def test_failure_kinds_their_order_and_thresholds():
    """The failure label: its precedence, and the thrown / pushed-off thresholds at their boundaries."""
    cfg = SuccessConfig()
    h = cfg.pickup_height
    base = dict(finite=True, paper_ok=False, rise_at_lift_end=0.0, lowest_rise_after_lift=0.0, was_thrown=False,
                rise_before_lift=0.0, was_pushed_off=False, push=0.0, scoop_touched=False, cfg=cfg)
    assert S.failure(**{**base, "finite": False, "paper_ok": True})[0] == "diverged"
    assert S.failure(**{**base, "paper_ok": True}) == ("", "")
    assert S.failure(**{**base, "rise_at_lift_end": h, "lowest_rise_after_lift": h, "was_thrown": True}) == (
        "dropped", "the object was not held at the end: no hand contact in the last control period")
    assert S.failure(**{**base, "was_thrown": True, "was_pushed_off": True})[0] == "thrown"
    assert S.failure(**{**base, "was_pushed_off": True})[0] == "pushed_off"
    assert S.failure(**base)[1] == "the scoop never touched the object: object rose 0.0 cm < 5.0 cm"
    assert set(S.FAILURES) == {"diverged", "thrown", "pushed_off", "not_lifted", "dropped"}
    w = 10
    free = np.r_[np.zeros(5, bool), np.ones(w, bool)]
    assert S.thrown(free, S.THROWN_RISE * 1.01, w)
    assert not S.thrown(free, S.THROWN_RISE, w) and not S.thrown(free[:-1], 1.0, w)  # not higher / not long enough
    assert S.pushed_off(False, S.PUSH_LIMIT * 1.01, 0.0) and S.pushed_off(False, 0.0, S.PUSH_LIMIT * 1.01)
    assert not S.pushed_off(False, S.PUSH_LIMIT, S.PUSH_LIMIT) and not S.pushed_off(True, 1.0, 1.0)


def test_disturbance_motion_is_the_largest_excursion():
    p = np.array([[0.0, 0.0, 0.0], [0.03, 0.04, 0.0], [0.01, 0.0, 0.0]])  # 5 cm at the second sample
    q = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    q[2] = [math.cos(0.1), math.sin(0.1), 0.0, 0.0]  # 0.2 rad about x
    tr, rot = S.disturbance_motion(p, q)
    assert tr == pytest.approx(0.05, abs=ATOL_ANGLE) and rot == pytest.approx(0.2, abs=1e-9)
    assert all(math.isnan(v) for v in S.disturbance_motion(np.zeros((0, 3)), np.zeros((0, 4))))


def test_counts_and_not_run():
    class Res:
        def __init__(self, ok, fing, dist):
            self.success, self.with_finger, self.disturbance = ok, fing, dist

    rs = [Res(True, True, None), Res(True, False, None), Res(False, False, None)]
    assert (S.count(rs, "paper"), S.count(rs, "with_finger"), S.count(rs, "disturbance")) == ("2/3", "1/3", "not run")
    rs[0].disturbance, rs[1].disturbance, rs[2].disturbance = True, False, False
    assert S.count(rs, "disturbance") == "1/3"
    assert S.count([{"success": True, "with_finger": False, "disturbance": None}], "paper") == "1/1"
    with pytest.raises(ValueError, match="rule"):
        S.count(rs, "strict")


def _stepper_with_free_object(z: float):
    """The box scene's model with the object z up in the air, far from the hand."""
    sc = SimScene.box()
    m = R.build_model(sc)
    q = m.qpos0.copy()
    a = R._qadr(m, "object")
    q[a + 2] = z
    return sc, m, steppers.chunk_stepper("mujoco", m, q[None])


@pytest.mark.parametrize("k", range(len(DISTURBANCE_DIRECTIONS)))
def test_disturbance_force_is_the_weight_along_a_world_axis(k):
    """MuJoCo C, an object in free flight: the applied force (the object's weight along a world axis)
    gives it g along that axis on top of gravity (the +z force makes it float): after n steps of dt,
    semi-implicit Euler's a dt² k (k + 1) / 2 at k = n − 1 (a step's sensors are read before it
    integrates), i.e. ½ a t² less ½ a t dt."""
    sc, m, st_ = _stepper_with_free_object(3.0)  # 3 m up: it falls at most 2.45 m in 0.5 s, clear of the table
    lay = scoring.layout(m)
    n = 250  # 0.5 s
    obj = m.body("object").id
    xf = np.zeros((1, m.nbody, 6))
    xf[0, obj, :3] = G * sc.mass * DISTURBANCE_DIRECTIONS[k]
    sens = st_.disturb(np.array([0]), np.zeros((1, m.nu)), xf, n)
    p0 = st_.sens0[0, lay["obj_pos"]]
    dt = m.opt.timestep
    acc = G * DISTURBANCE_DIRECTIONS[k] + np.array([0.0, 0.0, -G])
    expect = p0 + acc * dt * dt * (n - 1) * n / 2
    got = sens[0, -1, lay["obj_pos"]]
    tol = ATOL_FLOAT if np.allclose(acc, 0) else ATOL_FREE_FALL
    assert np.allclose(got, expect, atol=tol), (got, expect)


def test_every_support_surface_is_sensed_and_a_resting_object_is_not_thrown():
    """A wall scene (the sliding plane is the wall, the table a box): the object resting on the table
    box touches a support sensor; a scoop that misses leaves it there: not lifted, never "thrown"
    (before the fix only the sliding plane was sensed, and an object on the table box counted as airborne)."""
    floor = (np.array([0.0, 0.0, -0.02]), np.array([0.5, 0.5, 0.02]))
    sc = SimScene((box_vertices((0.06, 0.06, 0.04)),), 0.1, object_pos=np.array([0.0, 0.0, 0.02]),
                  plane_normal=np.array([0.0, -1.0, 0.0]), plane_origin=np.array([0.0, 0.032, 0.0]), boxes=(floor,))
    m = R.build_model(sc)
    names = {m.sensor(i).name for i in range(m.nsensor)}
    assert {"c_obj0_table", "c_obj0_box0"} <= names
    lay = scoring.layout(m)
    p = plan_for(sc, [-0.5, 0.5, 0.02, -math.pi / 2, 0.0])
    T = np.array(p["T_world_hand"])
    T[:3, 3] += 0.25 * T[:3, 1]  # beside the object
    sch = schedule(as_plan(dict(p, T_world_hand=T.tolist())), sc, hand=HandParams(), physics=PhysicsConfig(),
                   cfg=ControllerConfig())
    d = mujoco.MjData(m)
    d.qpos[:] = R._initial_qpos(m, sch, None)
    d.ctrl[:6], d.ctrl[6:8] = sch.wrist0, sch.theta  # the hand held at its start pose
    for _ in range(50):  # 0.1 s: the object settles onto the table box
        mujoco.mj_step(m, d)
    assert (d.sensordata[lay["support"]] > 0).any()  # resting on the table box
    res = simulate(dict(p, T_world_hand=T.tolist()), sc)
    assert res.failure in ("not_lifted", "pushed_off") and res.lift < 0.005, res.reason  # never "thrown"
    assert not {"lift_off", "dropped"} & {e.name for e in res.contact_events}  # it stayed on the table box


def _box_rollout(scene, success):
    """One C rollout of the box plan, returning the raw pieces ``_score`` takes."""
    hand, phys, cfg = HandParams(), PhysicsConfig(), ControllerConfig()
    m = R.build_model(scene, hand, phys)
    lay = scoring.layout(m)
    sch = schedule(as_plan(box_plan(scene)), scene, hand=hand, physics=phys, cfg=cfg)
    q0 = R._initial_qpos(m, sch, None)[None]
    stp = steppers.chunk_stepper("mujoco", m, q0)
    sens, _, ctl, steps, dist = R._run(stp, lay, [sch], phys, cfg, False, success, m)
    return m, lay, sens, ctl, int(steps[0]), dist, cfg, phys


def test_a_scripted_drop_fails_the_paper_rule():
    """The box plan's real rollout passes every rule; the same rollout with the object scripted to fall
    back to the table during the transport (its height and contacts rewritten) is "dropped"."""
    sc = SimScene.box()
    m, lay, sens, ctl, n, dist, cfg, phys = _box_rollout(sc, SuccessConfig())
    score = lambda s: scoring.score(m, s, None, ctl, 0, n, cfg, phys, 10, {}, "mujoco", (), SuccessConfig(), None)
    ok = score(sens[0])
    assert ok.success and ok.with_finger and ok.held_at_end and ok.disturbance is None, ok.reason
    s = sens[0].copy()
    i_move = int(ctl.start_step[0, list(PHASES).index("move")])
    z = lay["obj_pos"].start + 2
    s[i_move + 50:n, z] = s[0, z]  # back on the table 0.1 s into the transport
    for g in ("scoop_object", "finger_r_object", "finger_l_object", "palm_object"):
        s[i_move + 50:n, lay[g]] = 0.0
    s[i_move + 50:n, lay["support"][0]] = 1.0
    bad = score(s)
    assert not bad.success and not bad.with_finger and bad.failure == "dropped", bad.reason


def test_disturbance_phase_is_opt_in_and_judges_the_held_box():
    sc = SimScene.box()
    off = simulate(box_plan(sc), sc)
    on = simulate(box_plan(sc), sc, success=SuccessConfig(disturbance=True))
    assert off.disturbance is None and math.isnan(off.disturbance_translation)
    # the default rollout is the same with or without the (later) disturbance phase
    assert on.success == off.success and on.steps == off.steps and np.array_equal(on.object_trajectory, off.object_trajectory)
    assert on.disturbance is not None
    assert on.disturbance == (on.disturbance_translation < 0.05 and on.disturbance_rotation < math.radians(15.0))


def _finger_model(gravity: bool, phys: PhysicsConfig):
    m = mujoco.MjModel.from_xml_string(hand_mjcf(HandParams(), phys))
    if not gravity:
        m.opt.gravity[:] = 0.0
    return m, mujoco.MjData(m)


def _settle(m, d, n=4000):
    for _ in range(n):
        mujoco.mj_step(m, d)
    return lambda nm: float(d.qpos[m.jnt_qposadr[m.joint(nm).id]])


def test_backstop_and_backward_stiffness_match_mujocos_joint_reading():
    """A backward torque on a proximal joint (gravity off): elastic, q = −τ/k, below the stop; a large
    one stops at the back-stop the model's joint range says (−``flex_backstop``)."""
    phys = PhysicsConfig()
    m, d = _finger_model(False, phys)
    j = m.joint("flex_r1")
    assert m.jnt_range[j.id][0] == pytest.approx(-phys.flex_backstop)
    assert m.jnt_stiffness[j.id] == pytest.approx(phys.flex_stiffness)
    tau = 0.3 * phys.flex_stiffness * phys.flex_backstop  # 30 % of the way to the stop
    d.qfrc_applied[m.jnt_dofadr[j.id]] = -tau
    q = _settle(m, d)
    assert q("flex_r1") == pytest.approx(-tau / phys.flex_stiffness, rel=REL_STATICS)
    d2 = mujoco.MjData(m)
    d2.qfrc_applied[m.jnt_dofadr[j.id]] = -3 * phys.flex_stiffness * phys.flex_backstop  # 3 × the stop's torque
    q2 = _settle(m, d2)
    assert q2("flex_r1") == pytest.approx(-phys.flex_backstop, abs=ATOL_STOP)


def _chain_statics(k: float, m_link: float, L: float, n: int) -> np.ndarray:
    """NumPy reference: joint angles of a planar chain of n links (mass at each link's middle) under
    gravity perpendicular to the straight chain, each joint a torsion spring k: k q_i = Σ_{j≥i} m g
    (horizontal lever of link j's centre from joint i); solved by fixed-point iteration."""
    q = np.zeros(n)
    for _ in range(200):
        phi = np.cumsum(q)
        joints = np.r_[0.0, np.cumsum(L * np.cos(phi))]
        centres = joints[:-1] + 0.5 * L * np.cos(phi)
        tau = np.array([m_link * G * (centres[i:] - joints[i]).sum() for i in range(n)])
        q = tau / k
    return q


def test_a_horizontal_finger_carries_its_own_weight():
    """No gravcomp: the fingers (flexion plane vertical at θ = 0, the hand level) sag under their own
    weight exactly as the spring chain's statics says, and by little (the stiffness argument of
    ``PhysicsConfig.flex_stiffness``)."""
    phys, hand = PhysicsConfig(), HandParams()
    m, d = _finger_model(True, phys)
    q = _settle(m, d)
    ref = _chain_statics(phys.flex_stiffness, phys.phalanx_mass, float(hand.phalanx_length), int(hand.n_phalanges))
    got = np.array([q(f"flex_r{j}") for j in range(1, int(hand.n_phalanges) + 1)])
    assert np.allclose(got, ref, rtol=REL_STATICS, atol=2e-3), (got, ref)
    assert got[0] < math.radians(10.0)  # the proximal joint holds the finger within 10° of straight
