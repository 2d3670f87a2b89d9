"""From a validated plan to what the closed loop needs: the start pose, the slide and its set-points.

``schedule`` turns a plan (``controller.as_plan``) into a ``Schedule`` in the arm-base frame P (the
sliding-plane frame of the scene): where the hand starts, how far it slides, the distances of the
tilt law, the lift and transport directions (``lift_and_transport``) and the pre-closed finger
posture (``preclose_angle`` on the scene's constraint planes, ``scene_planes``). The phase machine
that runs it is ``scoopjax.sim.closed_loop``; the phases are described in ``scoopjax.sim.controller``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from scoopjax.model.hand import HandParams
from scoopjax.sim.controller import ControllerConfig, PlanArrays
from scoopjax.sim.mjcf import PhysicsConfig
from scoopjax.sim.scene import SimScene
from scoopjax.spatial import quat_matrix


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
      >>> from scoopjax.sim.controller import as_plan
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
          >>> from scoopjax.sim.controller import as_plan
          >>> from scoopjax.sim.rollout import box_plan
          >>> sc = SimScene.box()
          >>> sch = schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=PhysicsConfig(), cfg=ControllerConfig())
          >>> sch.nstep_max(ControllerConfig(), 0.002)
          1680
        """
        k = max(int(round(cfg.control_period / dt)), 1)
        n = int(math.ceil(cfg.max_duration(self.slide_length) / dt))
        return k * int(math.ceil(n / k))


def slide_geometry(T_world_hand: np.ndarray, R_world_plane: np.ndarray, plane_origin: np.ndarray, plane_normal: np.ndarray,
                   vertices: np.ndarray, center: np.ndarray, hand: HandParams, cfg: ControllerConfig) -> dict:
    """Where the slide starts and ends, in the arm-base frame P: the one home of that geometry,
    used by the simulated controller (:func:`schedule`) and the robot trajectory
    (``scoopjax.workflows.trajectory``) alike.

    The planning model's scoop has no thickness (H on the plane); the plate's top is at z = 0 of
    H, its bottom at −thickness, so the executed H sits ``hand.scoop_thickness`` above the plane.
    The slide starts where the hand's leading point (the scoop tip, or the straight fingertips
    when the object reaches the fingers' height) is ``cfg.start_gap`` short of the object's
    nearest point along the slide, and at least ``cfg.min_slide`` before the pre-grasp pose.

    Args:
      T_world_hand: (4, 4) the plan's H in the world (the planning model's, on the plane).
      R_world_plane: (3, 3) the plane frame P in the world (columns x, y, z = normal).
      plane_origin: (3,) P's origin in the world, a point of the plane (m).
      plane_normal: (3,) the unit plane normal in the world (P's z).
      vertices: (V, 3) the object's points in the world (m).
      center: (3,) the object's centre in the world (m).
      hand: the hand (``scoop_thickness``, ``scoop_length``, the fingers).
      cfg: the controller settings (``start_gap``, ``min_slide``).

    Returns:
      A dict, positions of H in P (m): ``p_pre`` (3,) at the end of the slide (d = d*),
      ``p_start`` (3,) at its start, ``x_a`` (3,) the unit slide direction in the plane,
      ``slide_length`` s (m), ``D_star`` (m, hinge line to the object centre at d*).

    Example:
      >>> T = np.eye(4); T[:3, 3] = [0.1, 0.0, 0.0]
      >>> box = np.array([[0.2, -0.02, 0.0], [0.24, 0.02, 0.04]])
      >>> g = slide_geometry(T, np.eye(3), np.zeros(3), np.array([0, 0, 1.0]), box, box.mean(0), HandParams(),
      ...                    ControllerConfig())
      >>> g["p_pre"].round(4).tolist(), round(g["slide_length"], 4)  # 1.5 mm plate; tip 15 mm short of x = 0.2
      ([0.1, 0.0, 0.0015], 0.075)
    """
    R_wp, o, T = np.asarray(R_world_plane, float), np.asarray(plane_origin, float), np.asarray(T_world_hand, float)
    n = np.asarray(plane_normal, float)
    t_sc = float(hand.scoop_thickness)
    p_pre = R_wp.T @ (T[:3, 3] + t_sc * n - o)
    p_pre[2] = t_sc  # on the plane, whatever T's offset along the normal
    x_a = R_wp.T @ T[:3, 0]
    x_a[2] = 0.0
    x_a /= np.linalg.norm(x_a)
    verts = (np.asarray(vertices, float) - o) @ R_wp
    c = (np.asarray(center, float) - o) @ R_wp
    x_min = float(((verts - p_pre) @ x_a).min())
    L = float(hand.scoop_length)
    # The hand's leading point: the scoop tip, or the straight fingertips (188 mm ahead of the hinge
    # by default) when the object is tall enough to reach the fingers' height above the plane.
    r = float(hand.finger_radius)
    tall = float(verts[:, 2].max()) >= float(hand.finger_base_z) - r
    lead = max(L, int(hand.n_phalanges) * float(hand.phalanx_length) + r) if tall else L
    s = max(lead - x_min + cfg.start_gap, cfg.min_slide)
    D_star = max(float((c - p_pre) @ x_a), 0.03)
    return {"p_pre": p_pre, "p_start": p_pre - s * x_a, "x_a": x_a, "slide_length": s, "D_star": D_star}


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
      >>> from scoopjax.sim.controller import as_plan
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
    t_sc = float(hand.scoop_thickness)
    c_w = scene.object_center()
    g = slide_geometry(plan.T_world_hand, R_wp, o, n, scene.world_vertices(), c_w, hand, cfg)
    p_start, x_a, s, D_star = g["p_start"], g["x_a"], g["slide_length"], g["D_star"]
    y_a = np.array([-x_a[1], x_a[0], 0.0])
    yaw = math.atan2(x_a[1], x_a[0])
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
      >>> from scoopjax.sim.controller import as_plan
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
