"""The paper's execution script as timed waypoints for a robot driver (host-side, versioned schema).

:func:`from_plan` turns a plan (a ``Plan`` or its JSON dict) and the object cloud into the
nominal, open-loop timeline of the execution that ``scoopjax.sim`` runs closed-loop (Sec. II.C):
settle above the start pose, approach the plane until the wrist feels it, slide along the hand's
+x while tilting by α (ω = k·(v/D)·α), flex the fingers, close the scoop until it cages the
object, lift against gravity, move, hold. Where the real execution waits for a measured event
(the plane touched, d* reached, the scoop caged) the waypoint's ``until`` names the condition
and its time is the nominal one; a driver runs the phase until the condition or the time.

Schema ``scoopjax.trajectory`` version 1 (:data:`SCHEMA_VERSION`), one JSON object:

- ``schema``: ``"scoopjax.trajectory"``; ``schema_version``: 1 (a new version for any change a
  driver must know about; fields are only ever added within a version).
- ``frame``: ``"world"``: the frame of the plan's cloud. ``up``: (3,) the world direction against
  gravity used for the lift. ``units``: metres, radians, seconds, newtons.
- ``hand_frame``: what H is: origin on the scoop hinge at the scoop's top surface, +x toward the
  scoop tip, +z toward the fingers. Poses are of H, with the scoop plate's thickness added along
  the plane normal (the plate's underside on the plane).
- ``quaternion_convention``: ``"wxyz"``: unit Hamilton quaternion (w, x, y, z), the rotation of
  H in the world (it maps H's axes to world axes, as the 4 × 4 does).
- ``plane``: ``normal`` (3,) and ``point_m`` (3,) of the sliding plane.
- ``poses``: the four poses a robot program needs, each ``t_s`` (nominal), ``position_m``,
  ``quaternion_wxyz``, ``T_world_hand``: ``approach`` (above the slide's start by
  ``approach_height``, where the approach down to the plane begins), ``pregrasp`` (the scoop's
  underside on the plane at the slide's start, before the slide), ``slide_end`` (at d = d*,
  where the fingers flex; the upper hand is tilted by α about the scoop hinge, H is not), ``lift``
  (``lift_height`` above ``slide_end`` against gravity). The slide's start is the simulated
  controller's (``scoopjax.sim.schedule.slide_geometry``): a replay of these poses on the MuJoCo
  hand puts its H on each within 0.1 mm (``tests/test_robot_output.py``). Added within version 1.
- ``plan``: ``x`` [θR, θL, d, γ, α] (rad, rad, m, rad, rad), ``grasp_found``, ``no_grasp_reason``.
- ``waypoints``: list, time ascending, each with ``t_s`` (nominal time from the start),
  ``phase`` (settle, approach, press, slide, flex, scoop, lift, move, hold, end),
  ``position_m`` (3,), ``quaternion_wxyz`` (4,), ``T_world_hand`` (4 × 4), and the commands at
  that time: ``theta_r_rad``, ``theta_l_rad`` (dovetail angles), ``tilt_rad`` (the upper hand's
  tilt about the scoop hinge, 0 → α during the slide), ``tendon`` (finger flexion command, 0 open
  → 1 full tendon force ``tendon_force_n``), ``scoop_rad`` (scoop closing from flat, 0 → at most
  ``scoop_close``), ``normal_force_n`` (force to hold against the plane, 0 when not pressing) and
  ``until`` (the event that ends the phase early, or null). Between waypoints, interpolate poses
  linearly (slerp for rotation) and commands linearly.
- ``events``: list of expected events: ``t_s``, ``event`` (``plane_contact``, ``d_star_reached``,
  ``finger_contacts``, ``scoop_caged``, ``lifted``), ``condition`` and, for
  ``finger_contacts``, the model's contact ``links`` and ``points_m`` (world).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from scoopjax.spatial import pose_dict

SCHEMA = "scoopjax.trajectory"
"""The ``schema`` field of every trajectory file."""
SCHEMA_VERSION = 1
"""The ``schema_version`` this module writes."""


def _get(plan: Any, key: str, default: Any = None) -> Any:
    if isinstance(plan, Mapping):
        return plan.get(key, default)
    return getattr(plan, key, default)


def from_plan(plan: Any, cloud: Any, *, up: Any = (0.0, 0.0, 1.0), controller: Any = None, hand: Any = None,
              n_slide: int = 5) -> dict[str, Any]:
    """The nominal execution timeline of a plan, as a schema-1 trajectory dict (see the module).

    Args:
      plan: a single ``Plan`` or its ``to_dict()`` JSON (``x``, ``T_world_hand``, ``plane_normal``).
      cloud: (M, 3) the object points the plan was made for (world, m): they fix where the slide
        starts (the scoop tip ``start_gap`` short of the object's nearest point).
      up: (3,) the world direction against gravity (the lift goes this way).
      controller: ``scoopjax.sim.ControllerConfig`` (speeds, durations, forces; default settings).
      hand: ``HandParams`` (default ``HandParams()``).
      n_slide: waypoints along the slide (≥ 2), where the tilt follows the ω law.

    Returns:
      The trajectory dict (JSON-ready).

    Raises:
      ValueError: a plan without ``x``/``T_world_hand``/``plane_normal``, or non-finite values.

    Example:
      >>> from scoopjax.sim import SimScene, box_plan
      >>> sc = SimScene.box()
      >>> traj = from_plan(box_plan(sc), sc.world_vertices())
      >>> traj["schema_version"], [w["phase"] for w in traj["waypoints"]][:4]
      (1, ['settle', 'approach', 'press', 'slide'])
      >>> s = [w for w in traj["waypoints"] if w["phase"] == "slide"]
      >>> round(s[0]["tilt_rad"], 6), round(s[-1]["tilt_rad"], 6) == round(traj["plan"]["x"][4], 6)
      (0.0, True)
    """
    from scoopjax.model.geometry import plane_frame_np
    from scoopjax.model.hand import HandParams
    from scoopjax.sim.controller import ControllerConfig
    from scoopjax.sim.schedule import slide_geometry
    from scoopjax.sim.success import SuccessConfig

    cfg = ControllerConfig() if controller is None else controller
    hand = HandParams() if hand is None else hand
    try:
        x = np.asarray(_get(plan, "x"), np.float64).reshape(5)
        T = np.asarray(_get(plan, "T_world_hand"), np.float64).reshape(4, 4)
        n = np.asarray(_get(plan, "plane_normal"), np.float64).reshape(3)
    except (TypeError, ValueError):
        raise ValueError("plan needs x (5,), T_world_hand (4, 4) and plane_normal (3,)") from None
    pts = np.asarray(cloud, np.float64).reshape(-1, 3)
    if not (np.isfinite(x).all() and np.isfinite(T).all() and np.isfinite(n).all() and np.isfinite(pts).all()):
        raise ValueError("plan or cloud has non-finite values")
    if n_slide < 2:
        raise ValueError(f"n_slide must be at least 2, got {n_slide}")
    n = n / np.linalg.norm(n)
    up = np.asarray(up, np.float64)
    up = up / np.linalg.norm(up)
    R = T[:3, :3]
    # The slide's geometry is the simulated controller's own (sim.schedule.slide_geometry), in the
    # plane frame P through the plan's H; the object centre is the cloud's mean (what a robot has).
    R_wp, o = plane_frame_np(n), T[:3, 3]
    g = slide_geometry(T, R_wp, o, n, pts, pts.mean(0), hand, cfg)
    x_a = R_wp @ g["x_a"]
    p_pre = o + R_wp @ g["p_pre"]  # the plate's underside on the plane
    s, D_star = float(g["slide_length"]), float(g["D_star"])
    D0 = D_star + s
    p_start = o + R_wp @ g["p_start"]
    th_r, th_l, alpha = float(x[0]), float(x[1]), float(x[4])
    v = float(cfg.slide_speed)

    def pose_at(p):
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = R, p
        return M

    wps: list[dict] = []

    def add(t, phase, p, *, tilt=0.0, tendon=0.0, scoop=0.0, force=0.0, until=None):
        wps.append({"t_s": round(float(t), 6), "phase": phase, **pose_dict(pose_at(p)), "theta_r_rad": th_r,
                    "theta_l_rad": th_l, "tilt_rad": float(tilt), "tendon": float(tendon), "scoop_rad": float(scoop),
                    "normal_force_n": float(force), "until": until})

    t = 0.0
    above = p_start + cfg.approach_height * n
    add(t, "settle", above)
    t += cfg.t_settle
    add(t, "approach", above, until=f"wrist force along the normal >= {cfg.force_threshold:g} N")
    t_touch = t + cfg.approach_height / cfg.approach_speed
    t = t_touch
    add(t, "press", p_start, force=cfg.normal_force)
    t += cfg.t_press
    k = 1.0 / math.log(D0 / D_star) if D0 > D_star else 0.0
    for i in range(n_slide):
        f = i / (n_slide - 1)
        D = D0 - f * s
        tilt = alpha * k * math.log(D0 / D) if k else alpha * f
        add(t + f * s / v, "slide", p_start + f * s * x_a, tilt=tilt, force=cfg.normal_force,
            until="the object centre is D* from the hinge line (d = d*)" if i == 0 else None)
    t += s / v
    t_dstar = t
    add(t, "flex", p_pre, tilt=alpha, force=cfg.normal_force)
    t += cfg.t_flex
    t_fingers = t
    scoop_t = cfg.scoop_close / cfg.scoop_speed
    add(t, "scoop", p_pre, tilt=alpha, tendon=1.0, force=cfg.normal_force,
        until=f"scoop motor torque >= {cfg.scoop_stop_torque:g} N m, or the object touches the palm")
    t += scoop_t
    add(t, "scoop", p_pre, tilt=alpha, tendon=1.0, scoop=cfg.scoop_close, force=cfg.normal_force)
    t_caged = t
    t += cfg.t_scoop_hold
    add(t, "lift", p_pre, tilt=alpha, tendon=1.0, scoop=cfg.scoop_close)
    t += cfg.t_lift
    p_up = p_pre + cfg.lift_height * up
    add(t, "move", p_up, tilt=alpha, tendon=1.0, scoop=cfg.scoop_close)
    t_lifted = t
    y_a = np.cross(n, x_a)
    move = cfg.transport[0] * x_a + cfg.transport[1] * y_a
    move = move - (move @ up) * up
    length = float(np.hypot(*cfg.transport))
    move = move * (length / np.linalg.norm(move)) if np.linalg.norm(move) > 1e-9 else np.zeros(3)
    t += cfg.t_move
    add(t, "hold", p_up + move, tilt=alpha, tendon=1.0, scoop=cfg.scoop_close)
    t += cfg.t_hold
    add(t, "end", p_up + move, tilt=alpha, tendon=1.0, scoop=cfg.scoop_close)

    mask = np.asarray(_get(plan, "contact_mask", []), bool).reshape(-1)
    if isinstance(plan, Mapping):
        kinds = list(plan.get("contact_kinds", []))
        cpts = list(plan.get("contact_points_m", []))
    else:
        from scoopjax.model.results import contact_names

        names = contact_names(np.asarray(plan.q).shape[-1])
        kinds = [names[i] for i in np.flatnonzero(mask)]
        cpts = np.asarray(plan.contact_points, np.float64)[mask].tolist()
    if len(kinds) != len(cpts):
        raise ValueError(f"plan: {len(kinds)} contact_kinds but {len(cpts)} contact_points_m; the plan file is damaged "
                         "(write it again with `scoopjax plan`)")
    fingers = [(k_, p_) for k_, p_ in zip(kinds, cpts, strict=True) if k_.startswith("finger")]
    grasp_found = _get(plan, "grasp_found", None)
    reason = _get(plan, "no_grasp_reason", None)
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "frame": "world",
        "up": up.tolist(),
        "units": {"length": "m", "angle": "rad", "time": "s", "force": "N"},
        "hand_frame": "H: origin on the scoop hinge at the scoop's top surface, +x toward the scoop tip, "
                      "+z toward the fingers",
        "quaternion_convention": "wxyz",
        "plane": {"normal": n.tolist(), "point_m": T[:3, 3].tolist()},
        "plan": {"x": x.tolist(), "grasp_found": None if grasp_found is None else bool(np.asarray(grasp_found)),
                 "no_grasp_reason": reason},
        "tendon_force_n": float(cfg.tendon_force),
        "slide_length_m": s,
        "poses": {
            "approach": {"t_s": round(float(cfg.t_settle), 6), **pose_dict(pose_at(above))},
            "pregrasp": {"t_s": round(t_touch, 6), **pose_dict(pose_at(p_start))},
            "slide_end": {"t_s": round(t_dstar, 6), **pose_dict(pose_at(p_pre))},
            "lift": {"t_s": round(t_lifted, 6), **pose_dict(pose_at(p_up))},
        },
        "waypoints": wps,
        "events": [
            {"t_s": round(t_touch, 6), "event": "plane_contact",
             "condition": f"wrist force along the normal >= {cfg.force_threshold:g} N"},
            {"t_s": round(t_dstar, 6), "event": "d_star_reached",
             "condition": f"object centre {D_star:.4f} m from the hinge line along +x of H"},
            {"t_s": round(t_fingers, 6), "event": "finger_contacts", "condition": "the model's finger links touch",
             "links": [k_ for k_, _ in fingers], "points_m": [p_ for _, p_ in fingers]},
            {"t_s": round(t_caged, 6), "event": "scoop_caged",
             "condition": f"scoop motor torque >= {cfg.scoop_stop_torque:g} N m"},
            {"t_s": round(t_lifted, 6), "event": "lifted",
             "condition": f"object centre >= {SuccessConfig().pickup_height:g} m higher than at the start"},
        ],
    }
