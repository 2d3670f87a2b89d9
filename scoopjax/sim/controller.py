"""The paper's execution (Sec. II.C) as a closed-loop controller on the simulated hand.

The controller runs at ``ControllerConfig.control_period`` (20 ms, the rate of the camera that
measures the object): between two control instants the simulator integrates a chunk of steps with the targets
computed from the state measured at the start of the chunk (``ClosedLoop.controls``); the C and
MJX backends both roll out chunk by chunk (``scoopjax.sim.rollout``). What is measured is what the
real set-up measures: the wrist joint values (the arm's encoders), the wrist force (the ATI
sensor), the scoop motor's torque and angle, and the object's position (the camera tracking the
object; here the simulated object body, so d(t) is the object's real distance as it moves).

Phases (``PHASES``), each ended by an event or a duration:

1. **settle** — the dovetails at θ, the wrist yaw at the plan's heading, the hand
   ``approach_height`` above the plane and ``slide length`` behind the pre-grasp pose.
2. **approach** — the hand descends along the normal at ``approach_speed`` until the wrist force
   reaches ``force_threshold`` (or ``t_approach_max``), then holds ``t_press`` in force control.
3. **slide** (hybrid force–velocity) — along the normal a force controller: every control step the
   normal servo's target is put ``normal_force / normal_kp`` below the measured wrist position,
   so the servo presses with ``normal_force`` whatever the plane's height; in the plane the target
   moves at the constant speed ``slide_speed`` along the hand's +x. The tilt follows the paper's
   ω(t) = k · (v / D(t)) · α with D(t) the distance from the scoop hinge line to the object
   centre; k = 1 / ln(D0 / D*) (D0 the planned start distance) so an object that does not move
   receives exactly α at D* (ω = (v/D)·α alone integrates to α·ln(D0/D*)). D(t) is, by default,
   the paper's one measurement before the slide minus the measured hand travel
   (``ControllerConfig.d_estimate = "once"``), or the object tracked every period (``"camera"``,
   which also stops when the object stops approaching). The slide ends when D(t) reaches the
   planned D* (= x of the object centre in H at d*), when the wrist force along the slide exceeds
   ``slide_force_limit`` (the scoop is blocked by a wall or the table), or after the hand
   travelled ``slide_overshoot`` beyond the planned slide length.
4. **flex** — the tendon motor's force ramps to ``tendon_force`` over ``t_flex`` (one tendon over
   the 8 soft joints: a blocked link stops while the distal ones go on); the tilt, if the slide
   ended short of α, completes to α over the same ramp.
5. **scoop** — the scoop servo's target closes at ``scoop_speed`` and stops as soon as the scoop
   motor's torque reaches ``scoop_stop_torque`` (the object is caged against the fingers) or the
   object touches the palm (pushed against it, the paper's "until it is caged"), or at
   ``scoop_close``; then ``t_scoop_hold``.
6. **lift**, **move**, **hold** — the press is released at the measured wrist position and the
   hand rises by ``lift_height`` against gravity (world +z, whatever the sliding plane), moves by
   ``transport`` (the hand frame's x, y made horizontal, ``lift_and_transport``), holds; lift and
   move follow minimum-jerk profiles, as an arm carrying a load does.

A rollout whose object was not lifted at the end of the lift is stopped there: its outcome
(failure) is decided. Success is judged by ``scoopjax.sim.success`` (the one home of the rules and
their thresholds); the optional disturbance test runs after the hold (``scoopjax.sim.rollout``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import numpy as np

from scoopjax.model.hand import HandParams
from scoopjax.sim.mjcf import PhysicsConfig
from scoopjax.sim.scene import SimScene
from scoopjax.spatial import quat_matrix

DEFAULT_BOUNDS = (
    (-math.pi, 0.0),
    (0.0, math.pi),
    (0.0, 0.080),
    (-math.pi, math.pi),
    (-math.radians(20.0), math.radians(20.0)),
)
"""Default bounds of x = [θR, θL, d, γ, α] (rad, rad, m, rad, rad), from SSG.md."""

_BOUND_TOL = 1e-6


PHASES = ("settle", "approach", "slide", "flex", "scoop", "lift", "move", "hold")
"""Phase names in order; ``Schedule``/``ClosedLoop`` number them 0 … 7 (8 = done)."""

D_ESTIMATES = ("camera", "once")
"""How the slide knows d(t): ``ControllerConfig.d_estimate``."""


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Set-points, speeds and limits of the closed-loop execution (SI units).

    Example:
      >>> ControllerConfig(slide_speed=0.1).slide_speed
      0.1
    """

    control_period: float = 0.02
    """Outer control loop period (s): targets are recomputed from the measured state every 20 ms
    (50 Hz). The object's distance d(t) comes from a camera (the paper's Kinect One delivers 30
    frames/s), so a faster loop would not see d any sooner; between two control instants the
    servos (the arm's inner loops) track the targets at every step."""
    t_settle: float = 0.05
    """Initial settle (s)."""
    approach_height: float = 0.02
    """Start height of the scoop above the plane (m)."""
    approach_speed: float = 0.1
    """Descent speed toward the plane (m/s)."""
    t_approach_max: float = 0.4
    """Longest approach (s); the slide starts then even if the force threshold was not reached."""
    t_press: float = 0.05
    """Force-controlled settle on the plane after touching it (s)."""
    force_threshold: float = 3.0
    """Wrist force that ends the approach: "until it touches the surface" (N)."""
    normal_force: float = 6.0
    """Normal force held on the sliding plane (N): it keeps the scoop flat under the reaction of
    an object riding onto its edge (≤ 5 N for the 510 g pasta pack)."""
    start_gap: float = 0.015
    """Gap between the hand's leading point and the object's nearest point at the start of the slide
    (m): the scoop tip, or the straight fingertips when the object reaches their height (fingers
    longer than the scoop would otherwise start inside a tall object)."""
    min_slide: float = 0.03
    """Minimum slide length (m)."""
    slide_speed: float = 0.2
    """Constant slide speed v (m/s): quasi-static for these objects (kinetic energy of a 0.5 kg
    object ≈ 10 mJ)."""
    slide_overshoot: float = 0.04
    """How far the hand may travel beyond the planned slide length while the measured d has not
    reached d* (m); then the slide ends with the object pushed."""
    d_estimate: str = "once"
    """How the controller knows d(t) during the slide. ``"once"`` (default): the paper's protocol,
    the object is seen by the camera once, before the slide, and d(t) = d0 − (the measured hand
    travel), so the slide ends after the planned travel whatever the object does (nothing is
    measured to stop it earlier). ``"camera"``: the object is measured every control period (a
    camera tracking it) and the slide also stops when the object stops approaching
    (``stall_travel``, ``stall_ratio``), the first issue-14 controller. On 89 fixed plans
    (``benchmarks/sim_study.py``) "once" grasped 48 against 40: an object partly on the table
    creeps onto the scoop while it is pushed (the scoop advances under it more slowly than the
    hand), and the stall test stopped those slides with the object still on the bevel; the
    price is a longer push (median 37 mm against 15 mm in Exp. 1)."""
    slide_force_limit: float = 10.0
    """In-plane wrist force that ends the slide (N): the scoop is blocked (its tip against a wall,
    the table, a box side). The hybrid controller's velocity axis is guarded by the wrist F/T
    sensor as any contact move is; without the guard the position servo kept driving a blocked
    hand and the wrist force along the slide reached 40–200 N in wall slides. Pushing the heaviest
    object (510 g) across the table takes ≤ 0.8 × 5 N = 4 N, the scoop's own drag at 6 N normal
    force ≈ 0.3 × 6 = 1.8 N, and at α = 20° the press leaks 6 sin 20° ≈ 2 N into the palm's x: 10 N
    is above all of them together. 0 disables the guard."""
    d_tolerance: float = 0.005
    """With ``d_estimate="once"``: how close to D* the object must really be at the end of the
    slide for the slide to count as having reached d* (reporting only; ≈ the depth resolution of
    a Kinect-class camera at 1 m)."""
    stall_travel: float = 0.01
    """Window of hand travel over which the slide checks that the object still approaches (m)."""
    stall_ratio: float = 0.5
    """The slide ends ("object moves with the hand") when the measured d decreased by less than
    this fraction of the hand's travel over the last ``stall_travel``: the object rides on the
    scoop or is pushed, and sliding on would only push it further."""
    t_flex: float = 0.3
    """Finger flexion ramp (s)."""
    tendon_force: float = 0.38
    """Final tendon motor force (N m of joint torque on each flexion joint): 1.2 × the torque that
    holds a free joint at its 60° limit (``PhysicsConfig.flex_stiffness`` 0.3 × 1.05 rad), so a
    finger that closes on nothing curls fully, as the planning model's closing rule assumes, and a
    link blocked early presses with the remainder (0.38 − 0.3 q N m at 22–45 mm: 3–15 N)."""
    scoop_speed: float = 1.5
    """Closing speed of the scoop servo's target (rad/s)."""
    scoop_close: float = 1.0
    """Largest closing of the scoop from flat (rad)."""
    scoop_stop_torque: float = 1.0
    """Scoop motor torque at which the closing stops (N m): above the 0.7 N m the heaviest object
    (510 g) needs at the scoop tip, below the servo's torque limit."""
    scoop_contact_rise: float = 0.0
    """Rise of the scoop motor's torque within one control period that stops the closing (N m):
    a contact stalls the servo and its torque climbs at kp·ω ≈ 45 N m/s, while the load of an
    object riding on the closing scoop changes slowly. 0 disables the test."""
    t_scoop_hold: float = 0.1
    """Hold after the scoop stopped (s)."""
    t_lift: float = 0.4
    """Lift duration (s), minimum-jerk profile (peak acceleration 5.8 × 0.1 m / 0.4² ≈ 3.6 m/s²)."""
    lift_height: float = 0.10
    """Lift against gravity, world +z (m)."""
    t_move: float = 0.5
    """Transport duration (s), minimum-jerk profile (peak acceleration ≈ 3.5 m/s² for 15 cm)."""
    transport: tuple[float, float] = (0.0, 0.15)
    """Transport move in the hand frame's (x, y) after the lift (m)."""
    t_hold: float = 0.15
    """Final hold (s)."""
    preclose: bool = True
    """Close the fingers before the slide when a constraint lies ahead of them (a wall slide heading
    for the table, a table slide toward a wall, the Exp. 3 box): the paper's fingers "need to be
    closed before reaching the object with the scoop to avoid their collapse over the table", and
    then "the fingers slide on the table". The posture is the planning model's
    (``scoopjax.model.hand.preclose_flexion_planes``, ``schedule``); the tendon holds it from the
    settle on, and the flex ramps from there (``docs/simulation.md``, "The wall grasp"). On plans
    made without pre-closed fingers (the first releases' Table III plans) it costs wall and table
    slides, whose pre-closed fingers then land on the object (``sim_fidelity.md``)."""
    preclose_tilts: str = "alpha"
    """At which tilts the pre-closed posture must keep the fingers short of the constraint:
    ``"alpha"`` (the planning model's posture at the plan's α) or ``"slide"`` (the larger of the
    postures at tilt 0, where the slide starts, and at α, where it ends: with α > 0 a finger
    pre-closed for α reaches farther at the smaller tilts on the way)."""
    early_stop: bool = True
    """Stop a rollout at the end of the lift when its object was not lifted (its failure is
    decided; the outcome does not change)."""

    def __post_init__(self):
        if self.d_estimate not in D_ESTIMATES:
            raise ValueError(f"d_estimate must be one of {D_ESTIMATES}, got {self.d_estimate!r}")

    def max_duration(self, slide_length: float) -> float:
        """Longest simulated time of a rollout with this slide length (s).

        Args:
          slide_length: the planned slide length (m).

        Returns:
          Seconds from the start to the end of the hold when every phase runs to its limit.

        Example:
          >>> round(ControllerConfig().max_duration(0.2), 3)
          3.817
        """
        slide = (slide_length + self.slide_overshoot) / self.slide_speed
        scoop = self.scoop_close / self.scoop_speed + self.t_scoop_hold
        return (self.t_settle + self.t_approach_max + self.t_press + slide + self.t_flex + scoop + self.t_lift
                + self.t_move + self.t_hold)


@dataclasses.dataclass(frozen=True)
class PlanArrays:
    """A plan reduced to what the simulator needs (host NumPy, SI).

    Example:
      >>> pa = PlanArrays(x=np.zeros(5), T_world_hand=np.eye(4), plane_normal=np.array([0.0, 0.0, 1.0]))
      >>> pa.x.shape
      (5,)
    """

    x: np.ndarray
    """(5,) [θR, θL, d, γ, α] (rad, rad, m, rad, rad)."""
    T_world_hand: np.ndarray
    """(4, 4) pre-grasp pose of H in the world (m)."""
    plane_normal: np.ndarray
    """(3,) unit sliding-plane normal in the world."""


def as_plan(plan: Any, bounds: tuple[tuple[float, float], ...] | None = None) -> PlanArrays:
    """Validate a plan (an object with ``x``, ``T_world_hand``, ``plane_normal``, or its JSON dict).

    Args:
      plan: a ``Plan``-like object or a mapping with keys ``x``, ``T_world_hand``, ``plane_normal``.
      bounds: five (lo, hi) pairs for x; default ``DEFAULT_BOUNDS``.

    Returns:
      The validated ``PlanArrays``.

    Raises:
      ValueError: missing fields, wrong shapes, non-finite values, x out of bounds, a
        non-rigid ``T_world_hand`` or one whose z axis is not the plane normal.

    Example:
      >>> p = {"x": [-0.5, 0.5, 0.02, 0.0, 0.1], "T_world_hand": np.eye(4), "plane_normal": [0, 0, 2.0]}
      >>> as_plan(p).plane_normal.tolist()
      [0.0, 0.0, 1.0]
      >>> as_plan(dict(p, x=[0.5, 0.5, 0.02, 0.0, 0.1]))
      Traceback (most recent call last):
      ...
      ValueError: plan.x[0] (θR) = 0.5 is outside its bounds [-3.14159, 0]
    """
    get = (lambda k: plan[k]) if isinstance(plan, Mapping) else (lambda k: getattr(plan, k))
    try:
        x = np.asarray(get("x"), dtype=float)
        T = np.asarray(get("T_world_hand"), dtype=float)
        n = np.asarray(get("plane_normal"), dtype=float)
    except (KeyError, AttributeError) as e:
        raise ValueError(f"plan lacks a field: {e}; needs x, T_world_hand, plane_normal") from None
    if x.shape != (5,):
        raise ValueError(f"plan.x must have shape (5,) = [θR, θL, d, γ, α], got {x.shape}")
    if T.shape != (4, 4):
        raise ValueError(f"plan.T_world_hand must have shape (4, 4), got {T.shape}")
    if n.shape != (3,):
        raise ValueError(f"plan.plane_normal must have shape (3,), got {n.shape}")
    for name, a in (("x", x), ("T_world_hand", T), ("plane_normal", n)):
        if not np.isfinite(a).all():
            raise ValueError(f"plan.{name} has non-finite values: {a.tolist()}")
    bounds = DEFAULT_BOUNDS if bounds is None else bounds
    names = ("θR", "θL", "d", "γ", "α")
    for i, (lo, hi) in enumerate(bounds):
        if not lo - _BOUND_TOL <= x[i] <= hi + _BOUND_TOL:
            raise ValueError(f"plan.x[{i}] ({names[i]}) = {x[i]:.6g} is outside its bounds [{lo:.6g}, {hi:.6g}]")
    R = T[:3, :3]
    eye, last = np.eye(3), np.array([0.0, 0.0, 0.0, 1.0])
    rigid = (np.abs(R.T @ R - eye) <= 1e-4 + 1e-5 * eye).all() and (np.abs(T[3] - last) <= 1e-8 + 1e-5 * last).all()
    if not rigid or np.linalg.det(R) < 0:  # np.allclose's tests (atol 1e-4 and 1e-8), written out: they are faster
        raise ValueError("plan.T_world_hand is not a rigid transform")
    nn = np.linalg.norm(n)
    if nn < 1e-9:
        raise ValueError("plan.plane_normal is zero")
    n = n / nn
    if R[:, 2] @ n < math.cos(math.radians(5.0)):
        raise ValueError("plan.T_world_hand's z axis is not the plane normal (the scoop must lie on the plane)")
    return PlanArrays(x=x, T_world_hand=T, plane_normal=n)


def lift_and_transport(R_world_plane: np.ndarray, x_a: np.ndarray, y_a: np.ndarray,
                       cfg: ControllerConfig) -> tuple[np.ndarray, np.ndarray]:
    """Directions of the lift and the transport move in the arm-base (plane) frame P.

    The lift is against gravity (world +z) whatever the sliding plane; the transport is
    ``cfg.transport`` in the hand frame's (x, y) with its vertical part removed (rescaled to the
    same length), or, where that move is vertical, the same length horizontally away from the
    plane. On a table both reduce to the plane normal and the hand-frame move.

    Args:
      R_world_plane: (3, 3) plane frame P in the world (columns x, y, z = normal).
      x_a: (3,) hand x (slide direction) in P, unit, in the plane.
      y_a: (3,) hand y in P, unit, in the plane.
      cfg: the controller settings (``transport``, m).

    Returns:
      ``(up, move)``: (3,) unit world +z in P, and (3,) the transport move in P (m).

    Example:
      >>> import numpy as np
      >>> wall = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # normal = world y
      >>> up, move = lift_and_transport(wall, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), ControllerConfig())
      >>> up.round(6).tolist(), float(np.linalg.norm(move)), float((wall @ move)[2])
      ([0.0, 1.0, 0.0], 0.15, 0.0)
    """
    R = np.asarray(R_world_plane, dtype=float)
    up = R.T @ np.array([0.0, 0.0, 1.0])
    move_w = R @ (cfg.transport[0] * np.asarray(x_a) + cfg.transport[1] * np.asarray(y_a))
    length = float(np.linalg.norm(move_w))
    horiz = move_w - move_w[2] * np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(horiz) < 1e-6 * max(length, 1e-12):
        horiz = R[:, 2] - R[2, 2] * np.array([0.0, 0.0, 1.0])  # away from the plane, horizontally
    nh = float(np.linalg.norm(horiz))
    move_w = horiz * (length / nh) if nh > 0 else np.zeros(3)
    return up, R.T @ move_w


@dataclasses.dataclass(frozen=True)
class Schedule:
    """What the controller derives from a plan before the rollout (host NumPy, SI; made by ``schedule``).

    Positions are in the arm-base frame P (the sliding-plane frame of the scene), the frame of
    the wrist joints.

    Example:
      >>> from scoopjax.sim.rollout import box_plan
      >>> sc = SimScene.box()
      >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
      >>> round(sch.slide_length, 4), round(sch.D_star, 4)
      (0.105, 0.1)
    """

    wrist0: np.ndarray
    """(6,) initial wrist joint values (m, m, m, rad, rad, rad)."""
    theta: np.ndarray
    """(2,) dovetail angles (rad)."""
    x_a: np.ndarray
    """(3,) slide direction (the hand's +x) in P, unit, in the plane."""
    up: np.ndarray
    """(3,) world +z in P (the lift direction)."""
    move: np.ndarray
    """(3,) the transport move in P (m)."""
    alpha: float
    """Planned tilt α (rad)."""
    slide_length: float
    """Planned slide length s (m): from the start pose to the pre-grasp pose."""
    D_star: float
    """Planned hinge-line-to-object-centre distance at d* (m)."""
    D0: float
    """Planned distance at the start of the slide, D* + s (m)."""
    center_local: np.ndarray
    """(3,) the object centre (the planner's) in the object's body frame (m)."""
    z_touch: float
    """Normal coordinate of H when the scoop lies on the plane (m): the plate's thickness."""
    preclose_q: float = 0.0
    """Pre-closed flexion of every finger joint (rad) held from the settle to the flex; 0 when no
    constraint lies ahead of the fingers (``ControllerConfig.preclose``)."""

    def nstep_max(self, cfg: ControllerConfig, dt: float) -> int:
        """Most steps the rollout may take (every phase at its limit).

        Args:
          cfg: the controller settings.
          dt: the model's timestep (s).

        Returns:
          ``ceil(cfg.max_duration(slide_length) / dt)`` rounded up to whole control periods.

        Example:
          >>> from scoopjax.sim.rollout import box_plan
          >>> sc = SimScene.box()
          >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
          >>> sch.nstep_max(ControllerConfig(), 0.002)
          1680
        """
        k = max(int(round(cfg.control_period / dt)), 1)
        n = int(math.ceil(cfg.max_duration(self.slide_length) / dt))
        return k * int(math.ceil(n / k))


def schedule(plan: PlanArrays, scene: SimScene, *, hand: HandParams, physics: PhysicsConfig,
             cfg: ControllerConfig) -> Schedule:
    """The plan's start pose, slide geometry and set-points in the arm-base frame (see module docstring).

    Args:
      plan: a validated plan.
      scene: the scene (its plane must be the plan's plane).
      hand: the hand the model was built from.
      physics: the model's physics settings.
      cfg: the controller settings.

    Returns:
      The ``Schedule``.

    Raises:
      ValueError: the plan's plane normal is not the scene's.

    Example:
      >>> from scoopjax.sim.rollout import box_plan
      >>> sc = SimScene.box()
      >>> sch = schedule(as_plan(box_plan(sc, alpha=0.2)), sc, hand=HandParams(), physics=PhysicsConfig(),
      ...                cfg=ControllerConfig())
      >>> round(sch.alpha, 6), sch.wrist0.round(4).tolist()
      (0.2, [-0.205, 0.0, 0.0215, 0.0, 0.0, 0.0])
    """
    del physics  # the settings the controller needs are passed to ClosedLoop
    R_wp, o = scene.R_world_plane, np.asarray(scene.plane_origin, dtype=float)
    n = scene.unit_normal
    if plan.plane_normal @ n < math.cos(math.radians(5.0)):
        raise ValueError("the plan's plane_normal differs from the scene's sliding plane normal")
    T = plan.T_world_hand
    # The planning model's scoop has no thickness (H on the plane); the MJCF plate's top is at
    # z = 0 of H, its bottom at −thickness, so the simulated H sits `thickness` above the plane.
    t_sc = float(hand.scoop_thickness)
    p_pre = R_wp.T @ (T[:3, 3] + t_sc * n - o)
    p_pre[2] = t_sc  # on the plane, whatever T's offset along the normal
    x_a = R_wp.T @ T[:3, 0]
    x_a[2] = 0.0
    x_a /= np.linalg.norm(x_a)
    y_a = np.array([-x_a[1], x_a[0], 0.0])
    yaw = math.atan2(x_a[1], x_a[0])
    verts = (scene.world_vertices() - o) @ R_wp
    c_w = scene.object_center()
    c = (c_w - o) @ R_wp
    x_min = float(((verts - p_pre) @ x_a).min())
    L = float(hand.scoop_length)
    # The hand's leading point: the scoop tip, or the straight fingertips (188 mm ahead of the hinge
    # by default) when the object is tall enough to reach the fingers' height above the plane.
    r = float(hand.finger_radius)
    tall = float(verts[:, 2].max()) >= float(hand.finger_base_z) - r
    lead = max(L, int(hand.n_phalanges) * float(hand.phalanx_length) + r) if tall else L
    s = max(lead - x_min + cfg.start_gap, cfg.min_slide)
    D_star = max(float((c - p_pre) @ x_a), 0.03)
    p_start = p_pre - s * x_a
    up, move = lift_and_transport(R_wp, x_a, y_a, cfg)
    R_wo = quat_matrix(scene.object_quat)
    center_local = R_wo.T @ (c_w - np.asarray(scene.object_pos, dtype=float))
    wrist0 = np.array([p_start[0], p_start[1], t_sc + cfg.approach_height, yaw, 0.0, 0.0])
    q_pre = preclose_angle(plan, scene, hand, tilts=cfg.preclose_tilts) if cfg.preclose else 0.0
    return Schedule(wrist0=wrist0, theta=plan.x[:2].copy(), x_a=x_a, up=up, move=move, alpha=float(plan.x[4]),
                    slide_length=s, D_star=D_star, D0=D_star + s, center_local=center_local, z_touch=t_sc,
                    preclose_q=q_pre)


PLANE_ROWS = 8
"""Obstacle planes passed to the pre-closing posture, padded to a multiple of this (one compiled shape)."""


def scene_planes(scene: SimScene) -> tuple[np.ndarray, np.ndarray]:
    """The scene's constraint planes in the world: per static box, its face that faces the object.

    A box is the intersection of its six face half-spaces; the face whose plane the object centre is
    farthest outside of is the one the object rests against or stands in front of (the table's top
    in a wall scene, a wall's front face, an open box's inner faces). Free side: n · p ≥ c.

    Args:
      scene: the scene.

    Returns:
      ``(normals, offsets)``: (K, 3) unit free-side normals and (K,) offsets (m), K = boxes.

    Example:
      >>> sc = SimScene.box(wall=0.0)  # a wall 1 cm thick just beyond the box's +x face
      >>> n, c = scene_planes(sc)
      >>> (n.round(6) + 0.0).tolist(), c.round(6).tolist()
      ([[-1.0, 0.0, 0.0]], [-0.03])
    """
    c_obj = scene.object_center()
    normals, offsets = [], []
    for b in scene.boxes:
        c, hs = np.asarray(b[0], float), np.asarray(b[1], float)
        R = quat_matrix(np.asarray(b[2], float)) if len(b) > 2 else np.eye(3)
        best = None
        for i in range(3):
            for sign in (1.0, -1.0):
                n = sign * R[:, i]
                off = float(n @ c + hs[i])
                dist = float(n @ c_obj - off)
                if best is None or dist > best[0]:
                    best = (dist, n, off)
        normals.append(best[1])
        offsets.append(best[2])
    return np.asarray(normals, float).reshape(-1, 3), np.asarray(offsets, float)


def preclose_angle(plan: PlanArrays, scene: SimScene, hand: HandParams, tilts: str = "alpha") -> float:
    """Flexion (rad) of every finger joint before the slide: the planning model's pre-closed posture.

    ``scoopjax.model.hand.preclose_flexion_planes`` with the planning model's clearance
    ``scoopjax.model.contact.PRECLOSE_GAP`` at the plan's α (the one definition, shared with the
    planning model's ``contact.preclosed_q``), on the scene's constraint planes
    (``scene_planes``) in the plan's pre-grasp H; of the two fingers the larger, since one tendon
    pulls both. 0 when no plane lies ahead of the fingers or the straight fingers stop short of it.
    (The slide starts at tilt 0, where the fingers reach a little farther than at α > 0; they
    meet the constraint only near d*, where the tilt is close to α.)

    Args:
      plan: the validated plan (its ``T_world_hand`` is the pre-grasp H).
      scene: the scene (its boxes are the constraints).
      hand: the hand.

    Returns:
      The flexion in [0, ``hand.flex_max``] (rad).

    Example:
      >>> from scoopjax.sim.rollout import box_plan
      >>> sc = SimScene.box()
      >>> preclose_angle(as_plan(box_plan(sc)), sc, HandParams())  # the open table: nothing ahead
      0.0
    """
    normals, offsets = scene_planes(scene)
    if not len(normals):
        return 0.0
    from scoopjax.model.contact import PRECLOSE_GAP
    from scoopjax.model.hand import preclose_flexion_planes

    T = plan.T_world_hand
    R, t = T[:3, :3], T[:3, 3]
    n_h = normals @ R  # rows: R^T n
    c_h = offsets - normals @ t
    K = PLANE_ROWS * int(math.ceil(len(n_h) / PLANE_ROWS))
    N = np.zeros((K, 3), np.float32)
    C = np.zeros(K, np.float32)
    N[:len(n_h)], C[:len(n_h)] = n_h, c_h
    active = np.arange(K) < len(n_h)
    if tilts not in ("alpha", "slide"):
        raise ValueError(f"preclose_tilts must be 'alpha' or 'slide', got {tilts!r}")
    alphas = (float(plan.x[4]),) if tilts == "alpha" else (0.0, float(plan.x[4]))
    q = np.max([np.asarray(preclose_flexion_planes(plan.x[:2], a, N, C, hand, active, gap=PRECLOSE_GAP)) for a in alphas])
    return float(np.clip(np.max(q), 0.0, float(hand.flex_max)))


def _min_jerk(r: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10 r³ − 15 r⁴ + 6 r⁵ of the clipped phase fraction r (0 → 1, zero velocity
    and acceleration at both ends: how an arm moves a held object)."""
    r = np.clip(r, 0.0, 1.0)
    return r * r * r * (10.0 + r * (-15.0 + 6.0 * r))


@dataclasses.dataclass
class Measurement:
    """What the controller reads at a control instant, for B rollouts (SI; world frame unless said).

    Example:
      >>> B = 1
      >>> m = Measurement(q=np.zeros((B, 7)), wrist_force=np.zeros((B, 3)), obj_pos=np.zeros((B, 3)),
      ...                 obj_quat=np.tile([1.0, 0, 0, 0], (B, 1)), hand_pos=np.zeros((B, 3)),
      ...                 hand_quat=np.tile([1.0, 0, 0, 0], (B, 1)), f_scoop=np.zeros(B), palm_contact=np.zeros(B, bool))
      >>> m.q.shape
      (1, 7)
    """

    q: np.ndarray
    """(B, 7) the six wrist joints (P frame: m, m, m, rad, rad, rad) and the scoop hinge (rad)."""
    wrist_force: np.ndarray
    """(B, 3) the wrist force/torque sensor's force (N, palm frame)."""
    obj_pos: np.ndarray
    """(B, 3) object body position (m)."""
    obj_quat: np.ndarray
    """(B, 4) object body orientation (w, x, y, z)."""
    hand_pos: np.ndarray
    """(B, 3) position of H (the scoop frame) (m)."""
    hand_quat: np.ndarray
    """(B, 4) orientation of H."""
    f_scoop: np.ndarray
    """(B,) scoop motor torque (N m; positive closes)."""
    palm_contact: np.ndarray
    """(B,) the object touches the palm."""


class ClosedLoop:
    """The phase machine of B rollouts: ``controls`` maps a measurement to the next chunk's targets.

    Mutable host-side state (phase, phase start times, targets) lives here, one entry per
    rollout; everything is vectorised over the batch.

    Example:
      >>> from scoopjax.sim.rollout import box_plan
      >>> sc = SimScene.box()
      >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
      >>> cl = ClosedLoop([sch], PhysicsConfig(), ControllerConfig())
      >>> cl.k, cl.phase.tolist()
      (10, [0])
    """

    def __init__(self, schedules: list[Schedule], physics: PhysicsConfig, cfg: ControllerConfig):
        self.cfg, self.mc = cfg, physics
        self.dt = physics.timestep
        self.k = max(int(round(cfg.control_period / self.dt)), 1)
        B = len(schedules)
        st = lambda f: np.stack([np.asarray(getattr(s, f), dtype=float) for s in schedules])
        self.wrist0, self.theta, self.x_a = st("wrist0"), st("theta"), st("x_a")
        self.up, self.move = st("up"), st("move")
        self.alpha, self.s, self.D_star, self.D0 = st("alpha"), st("slide_length"), st("D_star"), st("D0")
        self.c_local, self.z_touch = st("center_local"), st("z_touch")
        self.tendon_pre = physics.flex_stiffness * st("preclose_q")  # holds the pre-closed posture (free joints)
        self.k_tilt = 1.0 / np.log(self.D0 / self.D_star)
        self.phase = np.zeros(B, int)
        self.t0 = np.zeros(B)  # start time of the current phase
        self.start_step = np.zeros((B, len(PHASES) + 1), int)  # step at which each phase started (8: done)
        self.target = np.tile(self.wrist0, 1).copy()  # (B, 6) wrist targets
        self.tilt = np.zeros(B)
        self.tilt_end = np.zeros(B)  # tilt at the end of the slide
        self.closing = np.zeros(B)
        self.scoop_stopped = np.zeros(B, bool)
        self.tendon = np.zeros(B)
        self.f_ref = None  # wrist force at the end of the settle
        self.z_app0 = self.wrist0[:, 2].copy()
        self.lift0 = np.zeros((B, 3))
        self.slide_reached = np.zeros(B, bool)
        self.slide_start_c = np.full((B, 3), np.nan)  # object centre (world) at the start / end of the slide
        self.slide_end_c = np.full((B, 3), np.nan)
        self.touched = np.zeros(B, bool)
        self.D_end = np.full(B, np.nan)
        self.D_ref = np.zeros(B)
        self.travel_ref = np.zeros(B)
        self.slide_stalled = np.zeros(B, bool)
        self.slide_blocked = np.zeros(B, bool)
        self.f_scoop_prev = np.zeros(B)
        self.t_touch = np.full(B, np.nan)  # when the approach touched (or timed out)
        self.D_once = np.zeros(B)  # the one measurement of d before the slide (d_estimate "once")
        self.slide_x0 = np.zeros((B, 2))  # wrist target (x, y) at the start of the slide
        self.t_stop = np.zeros(B)  # when the scoop stopped closing

    def center(self, m: Measurement) -> np.ndarray:
        """(B, 3) the object centre in the world (m), from the measured body pose.

        Example:
          >>> from scoopjax.sim.rollout import box_plan
          >>> sc = SimScene.box()
          >>> cl = ClosedLoop([schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(),
          ...                           cfg=ControllerConfig())], PhysicsConfig(), ControllerConfig())
          >>> m = Measurement(q=np.zeros((1, 7)), wrist_force=np.zeros((1, 3)), obj_pos=np.array([[0.1, 0.0, 0.02]]),
          ...                 obj_quat=np.array([[1.0, 0, 0, 0]]), hand_pos=np.zeros((1, 3)),
          ...                 hand_quat=np.array([[1.0, 0, 0, 0]]), f_scoop=np.zeros(1), palm_contact=np.zeros(1, bool))
          >>> cl.center(m).round(3).tolist(), cl.distance(m).round(3).tolist()
          ([[0.1, 0.0, 0.02]], [0.1])
        """
        return m.obj_pos + np.einsum("bij,bj->bi", quat_matrix(m.obj_quat), self.c_local)

    def distance(self, m: Measurement, center: np.ndarray | None = None) -> np.ndarray:
        """(B,) measured D: x of the object centre in H (m), the distance from the hinge line.

        Example:
          >>> from scoopjax.sim.rollout import box_plan
          >>> sc = SimScene.box()
          >>> cl = ClosedLoop([schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(),
          ...                           cfg=ControllerConfig())], PhysicsConfig(), ControllerConfig())
          >>> m = Measurement(q=np.zeros((1, 7)), wrist_force=np.zeros((1, 3)), obj_pos=np.array([[0.0, 0.2, 0.02]]),
          ...                 obj_quat=np.array([[1.0, 0, 0, 0]]), hand_pos=np.zeros((1, 3)),
          ...                 hand_quat=np.array([[0.7071068, 0, 0, 0.7071068]]), f_scoop=np.zeros(1),
          ...                 palm_contact=np.zeros(1, bool))
          >>> cl.distance(m).round(4).tolist()  # H yawed by 90°: its x axis is world y
          [0.2]
        """
        w, x, y, z = m.hand_quat.T
        ex = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=1)  # H's x axis
        c = self.center(m) if center is None else center
        return np.einsum("bi,bi->b", ex, c - m.hand_pos)

    def _enter(self, mask: np.ndarray, phase: int, t: float, step: int) -> None:
        self.phase[mask] = phase
        self.t0[mask] = t
        self.start_step[mask, phase] = step

    def controls(self, t: float, step: int, m: Measurement, active: np.ndarray) -> np.ndarray:
        """Update the phases from the measurement at time ``t`` and return the next control period's controls.

        Every rollout decides on the same grid (t = 0, T, 2T, … with T = ``control_period``)
        whatever the others of its batch do, as a real 50 Hz controller does; a timed phase ends at
        the first control instant at or after its duration. So a rollout's trajectory is the same
        alone or in any batch.

        Args:
          t: simulated time of the measurement (s).
          step: steps done so far.
          m: the measurement (rows of the active rollouts are used).
          active: (B,) rollouts still running.

        Returns:
          (B, k, nu) actuator targets for the next k = ``self.k`` steps (one control period), in
          ``ACTUATORS`` order.

        Example:
          >>> from scoopjax.sim.rollout import box_plan
          >>> sc = SimScene.box()
          >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
          >>> cl = ClosedLoop([sch], PhysicsConfig(), ControllerConfig())
          >>> m = Measurement(q=np.r_[sch.wrist0, 0.0][None], wrist_force=np.zeros((1, 3)), obj_pos=sc.object_pos[None],
          ...                 obj_quat=sc.object_quat[None], hand_pos=np.zeros((1, 3)), hand_quat=np.array([[1.0, 0, 0, 0]]),
          ...                 f_scoop=np.zeros(1), palm_contact=np.zeros(1, bool))
          >>> u = cl.controls(0.0, 0, m, np.ones(1, bool))
          >>> u.shape, bool(np.allclose(u[0, -1, :3], sch.wrist0[:3]))  # the settle holds the start pose
          ((1, 10, 10), True)
        """
        cfg, B = self.cfg, len(self.phase)
        ph = self.phase
        q = m.q
        cen = self.center(m)
        D = self.distance(m, cen)
        if self.f_ref is None:
            self.f_ref = m.wrist_force.copy()
        # Each phase's update runs only when a rollout is in that phase: with none, every masked
        # update below would change nothing (a batch of one spends most of its control time here).
        # settle -> approach
        e = active & (ph == 0) & (t >= cfg.t_settle - 1e-9)
        if e.any():
            self.f_ref[e] = m.wrist_force[e]
            self._enter(e, 1, t, step)
        # approach: descend until the wrist force reaches the threshold, then press t_press
        a = active & (ph == 1)
        if a.any():
            touch = a & ~self.touched & (np.linalg.norm(m.wrist_force - self.f_ref, axis=1) >= cfg.force_threshold)
            self.touched |= touch
            self.t_touch[touch] = t
            late = a & ~self.touched & (t - self.t0 >= cfg.t_approach_max - 1e-9)
            self.touched |= late
            self.t_touch[late] = t
            go = a & self.touched & (t - self.t_touch >= cfg.t_press - 1e-9)
            if go.any():
                self.slide_start_c[go] = cen[go]
                self.D_once[go] = D[go]  # the one measurement of d before the slide (d_estimate "once")
                self.slide_x0[go] = self.target[go, :2]
                self._enter(go, 2, t, step)
        # slide: ends at the measured D*, or after the travel limit
        sl = active & (ph == 2)
        if sl.any():
            D_real = D  # where the object really is (D below may be the estimate)
            travel = np.einsum("bi,bi->b", q[:, :2] - self.slide_x0, self.x_a[:, :2])  # measured hand travel
            once = cfg.d_estimate == "once"
            if once:  # d(t) = d0 − travel: the object is assumed to stay where it was seen
                D = np.where(sl, self.D_once - travel, D)
            reached = sl & (D <= self.D_star)
            start = sl & (self.t0 >= t - 1e-9)
            self.D_ref[start], self.travel_ref[start] = D[start], travel[start]
            win = sl & ~reached & (travel - self.travel_ref >= cfg.stall_travel - 1e-9)
            stall = win & (self.D_ref - D < cfg.stall_ratio * (travel - self.travel_ref)) & (not once)
            self.D_ref[win], self.travel_ref[win] = D[win], travel[win]
            limit = (t - self.t0) * cfg.slide_speed >= self.s + cfg.slide_overshoot - 1e-9  # the target's travel
            blocked = np.zeros(B, bool)
            if cfg.slide_force_limit > 0:
                blocked = sl & (t > self.t0 + 1e-9) & (np.abs(m.wrist_force[:, 0] - self.f_ref[:, 0]) >= cfg.slide_force_limit)
            self.slide_blocked[blocked & ~reached] = True
            over = sl & ~reached & (stall | limit | blocked)
            self.slide_stalled[stall & sl & ~reached] = True
            done = reached | over
            self.slide_reached[(reached & (D_real <= self.D_star + cfg.d_tolerance)) if once else reached] = True
            self.slide_end_c[done] = cen[done]
            self.D_end[done] = D_real[done]
            self.tilt_end[done] = self.tilt[done]
            self._enter(done, 3, t, step)
        # flex -> scoop
        f = active & (ph == 3) & (t - self.t0 >= cfg.t_flex - 1e-9)
        if f.any():
            self._enter(f, 4, t, step)
            self.target[f, 2] = q[f, 2]  # the scoop closes with the hand held in place, not pressed
        # scoop: stop on torque or palm contact or the closing limit; then hold
        sc = active & (ph == 4)
        if sc.any():
            rise = ((m.f_scoop - self.f_scoop_prev >= cfg.scoop_contact_rise) if cfg.scoop_contact_rise > 0
                    else np.zeros(B, bool))
            moving = self.closing > 0.05  # past the servo's start-up transient
            stop = sc & ~self.scoop_stopped & ((m.f_scoop >= cfg.scoop_stop_torque) | m.palm_contact | (rise & moving)
                                               | (self.closing >= cfg.scoop_close - 1e-9))
            self.scoop_stopped |= stop
            self.t_stop[stop] = t
            lift = sc & self.scoop_stopped & (t - self.t_stop >= cfg.t_scoop_hold - 1e-9)
            self.lift0[lift] = q[lift, :3]
            self._enter(lift, 5, t, step)
        self.f_scoop_prev = m.f_scoop.copy()
        for p_from, dur in ((5, cfg.t_lift), (6, cfg.t_move), (7, cfg.t_hold)):
            nxt = active & (ph == p_from) & (t - self.t0 >= dur - 1e-9)
            if nxt.any():
                self._enter(nxt, p_from + 1, t, step)

        # ---- targets for the next chunk (piecewise per step inside the chunk) ----
        k = self.k
        dt = self.dt
        tau = t + dt * (np.arange(k) + 1)  # (k,) times at the end of each step
        ctrl = np.zeros((B, k, 10))
        tgt = np.repeat(self.target[:, None, :], k, axis=1)  # (B, k, 6)
        ph = self.phase
        # Each phase's targets are computed on its own rows only (the same arithmetic per element
        # as on the whole batch; a phase with no rollout in it costs nothing).
        # approach (before touch): descend at approach_speed from the start height
        app = (ph == 1) & ~self.touched
        if app.any():
            tgt[app, :, 2] = self.z_app0[app, None] - cfg.approach_speed * np.clip(tau[None] - self.t0[app, None], 0, None)
        force_ctl = (ph >= 1) & (ph <= 3) & self.touched
        if force_ctl.any():
            tgt[force_ctl, :, 2] = (q[force_ctl, 2] - cfg.normal_force / self.mc.normal_kp)[:, None]
        # slide: velocity along x_a from the slide start; tilt integrates ω = k (v / D) α
        sl = ph == 2
        if sl.any():
            tgt[sl, :, :2] = (self.slide_x0[sl, None, :] + cfg.slide_speed * np.clip(tau[None] - self.t0[sl, None], 0, None)[..., None]
                              * self.x_a[sl, None, :2])
        D = np.maximum(D, self.D_star)
        omega = self.k_tilt * cfg.slide_speed / D * self.alpha  # ω = k (v / D) α, D measured at this instant
        tilt = self.tilt[:, None] + np.where(sl, omega, 0.0)[:, None] * (dt * (np.arange(k) + 1))[None]
        tilt = np.where(self.alpha[:, None] >= 0, np.minimum(tilt, self.alpha[:, None]), np.maximum(tilt, self.alpha[:, None]))
        # flex: tendon ramps up; the tilt completes to α
        fl = ph == 3
        tendon = np.repeat(self.tendon_pre[:, None], k, axis=1)  # pre-closed (or 0) until the flex
        tendon[ph >= 4] = cfg.tendon_force
        if fl.any():
            r_flex = np.clip((tau[None] - self.t0[fl, None]) / cfg.t_flex, 0.0, 1.0)
            tilt[fl] = self.tilt_end[fl, None] + (self.alpha[fl] - self.tilt_end[fl])[:, None] * r_flex
            pre = self.tendon_pre[fl, None]
            tendon[fl] = pre + (cfg.tendon_force - pre) * r_flex
        self.tilt = tilt[:, -1].copy()
        # scoop: the target closes at scoop_speed until stopped
        grow = (ph == 4) & ~self.scoop_stopped
        closing = self.closing[:, None] + np.where(grow[:, None], cfg.scoop_speed * dt * (np.arange(k) + 1)[None], 0.0)
        closing = np.minimum(closing, cfg.scoop_close)
        self.closing = closing[:, -1]
        # lift and move: from the measured wrist position at the lift's start (the press released)
        lifting = ph >= 5
        if lifting.any():
            pl = ph[lifting]
            t0 = self.t0[lifting, None]
            r_lift = np.where((pl == 5)[:, None], _min_jerk((tau[None] - t0) / cfg.t_lift), 1.0)
            r_move = np.where((pl == 6)[:, None], _min_jerk((tau[None] - t0) / cfg.t_move), (pl >= 7).astype(float)[:, None])
            tgt[lifting, :, :3] = (self.lift0[lifting, None, :] + cfg.lift_height * r_lift[..., None] * self.up[lifting, None, :]
                                   + r_move[..., None] * self.move[lifting, None, :])
        self.target = tgt[:, -1].copy()
        ctrl[:, :, 0:3] = tgt[:, :, :3]
        ctrl[:, :, 3] = self.wrist0[:, 3:4]
        ctrl[:, :, 4] = tilt
        ctrl[:, :, 5] = 0.0
        ctrl[:, :, 6:8] = self.theta[:, None, :]
        ctrl[:, :, 8] = tendon
        ctrl[:, :, 9] = tilt + closing
        return ctrl
