"""The paper's execution (Sec. II.C) as open-loop actuator targets computed from a plan.

Phases (durations in ``ControllerConfig``):

1. **Set θR, θL and rotate by γ** — done in the initial state: the dovetails start at θ and the
   wrist yaw at the plan's heading, the hand ``approach_height`` above the plane and
   ``slide length`` behind the pre-grasp pose.
2. **Approach until the wrist force reaches the threshold** — the normal wrist axis is a soft
   position servo (kp = ``normal_kp``); its target descends to ``press_depth`` below the contact
   height, so the pressing force settles at kp × press_depth (≈ 6 N) whatever the exact contact
   time: the closed loop "until force ≥ threshold" is realised by the actuator's compliance, and
   the time the measured wrist force first exceeds ``force_threshold`` is logged as an event.
3. **Slide at constant speed with constant normal force, tilting by α** — the in-plane target
   moves at constant speed v = s / T_slide along the hand's +x (s = slide length). The tilt obeys
   the paper's law ω(t) = k · (v / D(t)) · α with D(t) the distance from the scoop hinge line to
   the object centre's projection. Integrated, ω = (v/D)·α alone gives α·ln(D0/D*), not α; we
   pick k = 1 / ln(D0 / D*), so the tilt is θ(t) = α · ln(D0 / D(t)) / ln(D0 / D*), which has the
   paper's 1/D(t) shape and reaches exactly α at d*. The scoop hinge follows the tilt so the
   scoop stays flat on the plane (the real hinge's compliance does that).
4. **Stop at d*, flex the fingers until touch or stall** — the tendon motor's force ramps to
   ``tendon_force``; the soft joints stop where links touch (the distal ones go on), or at their
   limits.
5. **Close the scoop to cage** — the scoop servo's target ramps by ``scoop_close``; its torque
   limit makes it stall on the caged object (pushed against the palm).
6. **Lift and move** — the press is released and the hand rises by ``lift_height`` against gravity
   (world +z, whatever the sliding plane), then moves by ``transport`` (the hand frame's x, y made
   horizontal, see ``lift_and_transport``), then holds.

**Success** (the paper's: lifted and moved to the final position without falling): at the end of
the hold the object centre is ≥ ``success_lift`` above its start (world +z, against gravity), and its
position in the hand frame H moved ≤ ``success_slip`` between the end of the lift and the end.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import numpy as np

from scoopjax.hand import HandParams
from scoopjax.sim.mjcf import ACTUATORS, ModelConfig
from scoopjax.sim.scene import SimScene

DEFAULT_BOUNDS = (
    (-math.pi, 0.0),
    (0.0, math.pi),
    (0.0, 0.080),
    (-math.pi, math.pi),
    (-math.radians(20.0), math.radians(20.0)),
)
"""Default bounds of x = [θR, θL, d, γ, α] (rad, rad, m, rad, rad), from SSG.md."""

_BOUND_TOL = 1e-6


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Timing and set-points of the scripted execution (SI units).

    Example:
      >>> ControllerConfig(t_slide=1.6).t_slide
      1.6
    """

    t_settle: float = 0.05
    """Initial settle (s)."""
    approach_height: float = 0.02
    """Start height of the scoop above the plane (m)."""
    t_approach: float = 0.25
    """Approach duration (s) including ≈ 0.05 s of settling on the plane."""
    press_depth: float = 0.015
    """Normal target below the contact height (m): force ≈ normal_kp × press_depth."""
    force_threshold: float = 3.0
    """Wrist normal force that marks "touched the surface" in the event log (N)."""
    start_gap: float = 0.015
    """Gap between the scoop tip and the object's nearest point at the start of the slide (m)."""
    min_slide: float = 0.03
    """Minimum slide length (m)."""
    t_slide: float = 0.8
    """Slide duration (s); the speed is slide length / t_slide (constant within a rollout)."""
    t_flex: float = 0.3
    """Finger flexion ramp (s)."""
    tendon_force: float = 0.6
    """Final tendon motor force (N m per joint)."""
    preflex: float = 0.0
    """Tendon force held from the approach on (N m per joint): pre-flexed fingers form a backstop
    in front of the object during the slide (0 = straight fingers, the paper's default)."""
    t_scoop: float = 0.3
    """Scoop closing ramp (s)."""
    scoop_close: float = 1.0
    """Scoop servo target increment (rad); the torque limit stalls it on the object."""
    t_lift: float = 0.3
    """Lift duration (s)."""
    lift_height: float = 0.10
    """Lift against gravity, world +z (m)."""
    t_move: float = 0.35
    """Transport duration (s)."""
    transport: tuple[float, float] = (0.0, 0.15)
    """Transport move in the hand frame's (x, y) after the lift (m)."""
    t_hold: float = 0.15
    """Final hold (s)."""
    success_lift: float = 0.05
    """Minimum rise of the object centre at the end (m)."""
    success_slip: float = 0.03
    """Maximum motion of the object in the hand frame from end of lift to end (m)."""

    def phase_times(self) -> dict[str, float]:
        """End time of every phase (s).

        Returns:
          Phase name → end time (s) from the start, in order: settle, approach, slide, flex,
          scoop, lift, move, hold.

        Example:
          >>> round(ControllerConfig().phase_times()["slide"], 6)
          1.1
        """
        names = ["settle", "approach", "slide", "flex", "scoop", "lift", "move", "hold"]
        durs = [self.t_settle, self.t_approach, self.t_slide, self.t_flex, self.t_scoop, self.t_lift, self.t_move, self.t_hold]
        return dict(zip(names, np.cumsum(durs).tolist()))

    def duration(self) -> float:
        """Total simulated time (s).

        Returns:
          The end time of the last phase (hold), s.

        Example:
          >>> round(ControllerConfig().duration(), 6)
          2.5
        """
        return self.phase_times()["hold"]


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
    """Open-loop controls and the initial configuration of one rollout (made by ``schedule``).

    Example:
      >>> from scoopjax.sim.rollout import box_plan
      >>> sc = SimScene.box()
      >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), model_cfg=ModelConfig(), cfg=ControllerConfig())
      >>> sch.ctrl.shape, sch.phase_steps["hold"]
      ((1250, 10), 1250)
    """

    ctrl: np.ndarray
    """(nstep, nu) actuator targets, in ``ACTUATORS`` order."""
    wrist0: np.ndarray
    """(6,) initial wrist joint values (arm-base frame: m, m, m, rad, rad, rad)."""
    theta: np.ndarray
    """(2,) dovetail angles (rad)."""
    phase_steps: dict
    """Step index at which every phase ends."""
    slide_length: float
    """Slide length (m)."""
    slide_speed: float
    """Constant slide speed (m/s)."""
    D_star: float
    """Hinge-line-to-object-centre distance at d* (m)."""


def schedule(plan: PlanArrays, scene: SimScene, *, hand: HandParams, model_cfg: ModelConfig,
             cfg: ControllerConfig) -> Schedule:
    """Actuator targets for the whole execution of ``plan`` in ``scene`` (see module docstring).

    Args:
      plan: a validated plan.
      scene: the scene (its plane must be the plan's plane).
      hand: the hand the model was built from.
      model_cfg: the model's physics settings (timestep, normal stiffness).
      cfg: the controller settings.

    Returns:
      The ``Schedule``; ``ctrl`` has ``round(duration / timestep)`` rows.

    Example:
      >>> import math
      >>> from scoopjax.sim.rollout import box_plan
      >>> sc = SimScene.box()
      >>> sch = schedule(as_plan(box_plan(sc, alpha=0.2)), sc, hand=HandParams(), model_cfg=ModelConfig(),
      ...                cfg=ControllerConfig())
      >>> round(float(sch.ctrl[sch.phase_steps["slide"] - 1, 4]), 9)  # the tilt reaches α at d*
      0.2
    """
    dt = model_cfg.timestep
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
    c = (scene.object_center() - o) @ R_wp
    x_min = float(((verts - p_pre) @ x_a).min())
    L = float(hand.scoop_length)
    s = max(L - x_min + cfg.start_gap, cfg.min_slide)
    D_star = max(float((c - p_pre) @ x_a), 0.03)
    D0 = D_star + s
    alpha = float(plan.x[4])
    theta = plan.x[:2].copy()

    ph = cfg.phase_times()
    nstep = int(round(cfg.duration() / dt))
    t = (np.arange(nstep) + 1) * dt  # control applied during step k acts until time t[k]

    def ramp(t0, t1):
        return np.clip((t - t0) / (t1 - t0), 0.0, 1.0)

    p_start = p_pre - s * x_a
    z_hi = p_pre[2] + cfg.approach_height
    z_press = p_pre[2] - cfg.press_depth
    r_app = ramp(ph["settle"], ph["approach"] - 0.05)
    r_slide = ramp(ph["approach"], ph["slide"])
    r_flex = ramp(ph["slide"], ph["flex"])
    r_scoop = ramp(ph["flex"], ph["scoop"])
    r_lift = ramp(ph["scoop"], ph["lift"])
    r_move = ramp(ph["lift"], ph["move"])
    up, move = lift_and_transport(R_wp, x_a, y_a, cfg)

    xy = p_start[None, :2] + (s * r_slide)[:, None] * x_a[None, :2] + r_move[:, None] * move[None, :2]
    xy += (cfg.lift_height * r_lift)[:, None] * up[None, :2]
    # Lift: release the press back to the contact height (along the normal), and rise by
    # lift_height against gravity (world +z); on a table both are along the normal.
    z = z_hi + (z_press - z_hi) * r_app + (p_pre[2] - z_press) * r_lift + cfg.lift_height * up[2] * r_lift
    z += r_move * move[2]
    D = D_star + s * (1.0 - r_slide)
    tilt = alpha * np.log(D0 / D) / math.log(D0 / D_star)
    ctrl = np.zeros((nstep, len(ACTUATORS)))
    ctrl[:, 0:2] = xy
    ctrl[:, 2] = z
    ctrl[:, 3] = yaw
    ctrl[:, 4] = tilt
    ctrl[:, 5] = 0.0
    ctrl[:, 6:8] = theta
    ctrl[:, 8] = np.maximum(cfg.tendon_force * r_flex, cfg.preflex * r_app)
    ctrl[:, 9] = tilt + cfg.scoop_close * r_scoop
    wrist0 = np.array([p_start[0], p_start[1], z_hi, yaw, 0.0, 0.0])
    steps = {k: int(round(v / dt)) for k, v in ph.items()}
    return Schedule(ctrl=ctrl, wrist0=wrist0, theta=theta, phase_steps=steps, slide_length=s,
                    slide_speed=s / cfg.t_slide, D_star=D_star)
