"""From the recorded sensors of one rollout to its ``SimResult``: measurements, events, the verdicts.

``score`` reads the sensor rows of a rollout (``scoopjax.sim.rollout``) and the controller's record
(``closed_loop.ClosedLoop``): the object's rise, slip and push, the contact events and peak
forces, and hands the numbers to the success rules (``scoopjax.sim.success``, the one home of the
rules and their thresholds) for the verdicts and the failure kind.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from scoopjax.sim import success as rules
from scoopjax.sim.closed_loop import ClosedLoop, Measurement
from scoopjax.sim.controller import PHASES, ControllerConfig
from scoopjax.sim.mjcf import WRIST_JOINTS, PhysicsConfig
from scoopjax.sim.steppers import remember
from scoopjax.sim.success import SuccessConfig
from scoopjax.spatial import quat_matrix, quat_rotate_inv


@dataclasses.dataclass(frozen=True)
class ContactEvent:
    """One event of a rollout (first occurrence).

    Example:
      >>> ContactEvent("lift_off", 1.7).name
      'lift_off'
    """

    name: str
    """e.g. ``surface_touch``, ``scoop_object``, ``finger_r_object``, ``lift_off``, ``dropped``, or
    ``phase_<name>`` (the start of a controller phase)."""
    time: float
    """Simulated time (s)."""


@dataclasses.dataclass(frozen=True)
class SimResult:
    """Outcome of one simulated execution (returned by ``simulate`` and ``simulate_batch``).

    Example:
      >>> from scoopjax.sim import SimScene, box_plan, simulate
      >>> res = simulate(box_plan(SimScene.box()), SimScene.box())
      >>> res.success, res.backend, res.failure
      (True, 'mujoco', '')
    """

    success: bool
    """The paper's rule (``scoopjax.sim.success.paper``): picked up ≥ ``SuccessConfig.pickup_height``,
    still held at the final position after the transport and hold, never dropped."""
    reason: str
    """Why it failed ("" on success)."""
    times: np.ndarray
    """(T,) times of the recorded samples (s)."""
    object_trajectory: np.ndarray
    """(T, 7) object body pose in the world: position (m), quaternion (w, x, y, z)."""
    hand_trajectory: np.ndarray
    """(T, 7) pose of H (the scoop frame) in the world: position (m), quaternion (w, x, y, z)."""
    wrist_force: np.ndarray
    """(T, 3) wrist force sensor reading minus its value at the end of the settle phase (N), U frame."""
    contact_events: tuple[ContactEvent, ...]
    """First occurrences of contacts and phase events, in time order."""
    lift: float
    """Rise of the object centre against gravity (world +z) at the end (m)."""
    slip: float
    """Motion of the object in H from the end of the lift to the end (m); NaN when stopped early.
    Measured, not judged (caging pushes an object toward the palm)."""
    timings: dict
    """``build_s``, ``compile_s`` (MJX only), ``run_s`` (per batch, wall clock), ``batch``."""
    backend: str
    """``mujoco`` or ``mjx``."""
    qpos: np.ndarray | None = None
    """(T, nq) recorded joint positions (only with ``return_qpos=True``; for rendering)."""
    failure: str = ""
    """One of ``success.FAILURES`` ("" on success)."""
    finger_at_lift: bool = False
    """A finger touched the object during the last 20 ms of the lift."""
    push: float = float("nan")
    """In-plane displacement of the object centre during the slide (m): how far the scoop pushed it."""
    slide_reached: bool = False
    """The slide ended because the measured d reached d* (False: the travel limit ended it)."""
    d_error: float = float("nan")
    """Measured D − planned D* at the end of the slide (m); > 0 when the object was pushed."""
    peak_finger_force: float = float("nan")
    """Largest normal force of one finger–object contact pair over the rollout (N)."""
    peak_scoop_force: float = float("nan")
    """Largest normal force of one scoop–object contact pair over the rollout (N)."""
    start_collisions: tuple[str, ...] = ()
    """Geom pairs in contact (penetrating) at the rollout's initial state that involve the hand; a
    valid start has none."""
    steps: int = 0
    """Steps simulated (fewer than the maximum when stopped early), the disturbance phase excluded."""
    with_finger: bool = False
    """``success`` and a finger on the object at the end of the lift (``success.with_finger``)."""
    disturbance: bool | None = None
    """``success`` and the object moved < 5 cm and < 15° under the six disturbance forces
    (``success.disturbance``); None when the disturbance phase did not run (``SuccessConfig.disturbance``)."""
    disturbance_translation: float = float("nan")
    """Largest displacement of the object centre during the disturbance phase (m); NaN when not run."""
    disturbance_rotation: float = float("nan")
    """Largest rotation of the object during the disturbance phase (rad); NaN when not run."""
    held_at_end: bool = False
    """A hand geom (scoop, palm, finger) touched the object in the last ``SuccessConfig.hold_window``
    of the hold."""

    def to_dict(self, arrays: bool = False) -> dict[str, Any]:
        """JSON-ready values, SI units as the fields (m, rad, s, N): every scalar field (NaN → None),
        ``contact_events`` as ``[{"name", "time_s"}]``, ``start_collisions`` as a list; with
        ``arrays`` also ``times``, ``object_trajectory``, ``hand_trajectory``, ``wrist_force`` and
        ``qpos`` as nested lists (large: one row per recorded step).

        Example:
          >>> r = SimResult(True, "", np.zeros(2), np.zeros((2, 7)), np.zeros((2, 7)), np.zeros((2, 3)),
          ...               (ContactEvent("lift_off", 1.7),), 0.1, 0.002, {}, "mujoco")
          >>> d = r.to_dict(); d["success"], d["lift"], d["push"], d["contact_events"], "times" in d
          (True, 0.1, None, [{'name': 'lift_off', 'time_s': 1.7}], False)
        """
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) or (v is None and f.name == "qpos"):
                if arrays:
                    out[f.name] = None if v is None else np.asarray(v, float).tolist()
            elif f.name == "contact_events":
                out[f.name] = [{"name": e.name, "time_s": float(e.time)} for e in v]
            elif isinstance(v, tuple):
                out[f.name] = list(v)
            elif isinstance(v, float) or isinstance(v, np.floating):
                out[f.name] = float(v) if np.isfinite(v) else None
            elif isinstance(v, (bool, np.bool_)):
                out[f.name] = bool(v)
            elif isinstance(v, (int, np.integer)):
                out[f.name] = int(v)
            else:
                out[f.name] = v
        return out


def _sens(m: mujoco.MjModel, name: str) -> slice:
    s = m.sensor(name)
    return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))

_HAND_LINKS = tuple(f"{s}{j}" for s in "rl" for j in range(1, 17))
_CONTACT_GROUPS = {
    "scoop_object": ("scoop_plate", "scoop_wedge"),
    "finger_r_object": tuple(h for h in _HAND_LINKS if h.startswith("r")),
    "finger_l_object": tuple(h for h in _HAND_LINKS if h.startswith("l")),
    "palm_object": ("palm", "palm_back"),
    "support": ("table",),
}
"""Contact-sensor groups scored by ``score``: event name → the geoms whose contact with the object
counts. ``support`` is every support surface: the sliding plane (the geom named ``table``, a wall
in wall scenes) and every static box of the scene (``box0``, ``box1``, …: the real table, walls)."""


def _in_group(group: str, geom: str) -> bool:
    return geom in _CONTACT_GROUPS[group] or (group == "support" and geom.startswith("box") and geom[3:].isdigit())


_LAYOUTS: dict = {}


def layout(m: mujoco.MjModel) -> dict:
    """Sensor slices and contact-sensor columns of ``m`` (computed once per model).

    Args:
      m: a model of ``scene_mjcf``.

    Returns:
      ``{sensor name: slice}`` for the pose, force and torque sensors, ``"q"``: the wrist and scoop
      joint sensors' columns, and per contact group (``support``, ``scoop_object``, …) the columns
      of its contact sensors.

    Example:
      >>> from scoopjax.sim import SimScene, build_model
      >>> lay = layout(build_model(SimScene.box()))
      >>> lay["obj_pos"].stop - lay["obj_pos"].start, lay["q"].shape, lay["scoop_object"].size > 0
      (3, (7,), True)
    """
    key = id(m)
    entry = _LAYOUTS.get(key)
    if entry is not None:
        return entry[1]
    names = [m.sensor(i).name for i in range(m.nsensor)]
    lay = {nm: _sens(m, nm) for nm in ("obj_pos", "obj_quat", "hand_pos", "hand_quat", "wrist_force",
                                      "f_scoop", "f_wrist_z")}
    lay["q"] = np.array([int(m.sensor(f"q_{j}").adr[0]) for j in (*WRIST_JOINTS, "scoop_hinge")])
    for group in _CONTACT_GROUPS:
        lay[group] = np.array([int(m.sensor(nm).adr[0]) for nm in names
                               if nm.startswith("c_obj") and _in_group(group, nm.split("_", 2)[2])], dtype=int)
    remember(_LAYOUTS, key, (m, lay))  # keep m alive so id(m) stays unique while cached
    return lay


def measure(lay: dict, row: np.ndarray) -> Measurement:
    """The controller's measurement from (B, nsensordata) sensor rows.

    Args:
      lay: the model's :func:`layout`.
      row: (B, nsensordata) sensor readings at one instant.

    Returns:
      The ``closed_loop.Measurement`` of the B rollouts.

    Example:
      >>> from scoopjax.sim import SimScene, build_model
      >>> m = build_model(SimScene.box())
      >>> measure(layout(m), np.zeros((2, m.nsensordata))).q.shape
      (2, 7)
    """
    return Measurement(q=row[:, lay["q"]], wrist_force=row[:, lay["wrist_force"]], obj_pos=row[:, lay["obj_pos"]],
                       obj_quat=row[:, lay["obj_quat"]], hand_pos=row[:, lay["hand_pos"]],
                       hand_quat=row[:, lay["hand_quat"]], f_scoop=row[:, lay["f_scoop"]][:, 0],
                       palm_contact=(row[:, lay["palm_object"]] > 0).any(axis=1))


def _events(t: np.ndarray, f: np.ndarray, touch: dict, st: np.ndarray, n: int, dt: float, i_settle: int,
            i_scoop: int, force_threshold: float) -> list[ContactEvent]:
    """First contacts, lift-off, drop and phase starts of a rollout, in time order."""
    events = []

    def first(name: str, mask: np.ndarray, after: int = 0):
        idx = np.flatnonzero(mask[after:])
        if idx.size:
            events.append(ContactEvent(name, float(t[after + idx[0]])))
            return after + int(idx[0])
        return None

    first("surface_touch", np.linalg.norm(f, axis=1) >= force_threshold, i_settle)
    for group in ("scoop_object", "finger_r_object", "finger_l_object", "palm_object"):
        first(group, touch[group])
    i_off = first("lift_off", ~touch["support"], max(i_scoop - 1, 0)) if i_scoop > 0 else None
    if i_off is not None:
        first("dropped", touch["support"], i_off)
    for j, name in enumerate(PHASES[1:], start=1):
        if 0 < st[j] <= n:
            events.append(ContactEvent(f"phase_{name}", float(st[j] * dt)))
    events.sort(key=lambda e: e.time)
    return events


def _slide(ctl: ClosedLoop, b: int, hq0: np.ndarray) -> tuple[float, float]:
    """In-plane push of the object during the slide (m, measured in H: the plane is H's xy) and D − D* at its end."""
    c_start, c_end = ctl.slide_start_c[b], ctl.slide_end_c[b]
    push = float("nan")
    if np.isfinite(c_start).all() and np.isfinite(c_end).all():
        R_hs = quat_rotate_inv(hq0[None], (c_end - c_start)[None])[0]
        push = float(np.hypot(R_hs[0], R_hs[1]))
    d_err = float(ctl.D_end[b] - ctl.D_star[b]) if np.isfinite(ctl.D_end[b]) else float("nan")
    return push, d_err


def score(m: mujoco.MjModel, sens: np.ndarray, qpos: np.ndarray | None, ctl: ClosedLoop, b: int, n: int,
          cfg: ControllerConfig, physics: PhysicsConfig, record_every: int, timings: dict, backend: str,
          start_coll: tuple, success: SuccessConfig, dist: np.ndarray | None) -> SimResult:
    """Success, failure kind, events, forces and trajectories of rollout ``b`` from its first ``n`` sensor rows.

    Args:
      m: the scene's model.
      sens: (≥ n, nsensordata) the rollout's sensor rows, one per step.
      qpos: (≥ n, nq) its joint positions, or None.
      ctl: the batch's controller after the rollout (its record of phases and the slide).
      b: the rollout's row in ``ctl``.
      n: steps simulated.
      cfg, physics: the controller and physics settings of the rollout.
      record_every: keep every k-th step in the trajectories.
      timings: ``SimResult.timings``.
      backend: ``"mujoco"`` or ``"mjx"``.
      start_coll: the penetrating pairs at the start (``steppers.start_collisions``).
      success: the success rules' settings.
      dist: the disturbance phase's sensor rows, or None when it did not run.

    Returns:
      The ``SimResult``.

    Example:
      >>> from scoopjax.model.hand import HandParams
      >>> from scoopjax.sim import SimScene, box_plan, build_model
      >>> from scoopjax.sim.controller import as_plan
      >>> from scoopjax.sim.schedule import schedule
      >>> sc, cfg, phys = SimScene.box(), ControllerConfig(), PhysicsConfig()
      >>> m = build_model(sc)
      >>> ctl = ClosedLoop([schedule(as_plan(box_plan(sc)), sc, hand=HandParams(), physics=phys, cfg=cfg)], phys, cfg)
      >>> res = score(m, np.zeros((50, m.nsensordata)), None, ctl, 0, 50, cfg, phys, 10, {}, "mujoco", (),
      ...             SuccessConfig(), None)  # sensors that read zero: nothing touched, nothing rose
      >>> res.success, res.reason
      (False, 'the scoop never touched the object: object rose 0.0 cm < 5.0 cm')
    """
    lay = layout(m)
    sens = sens[:n]
    dt = physics.timestep
    t = (np.arange(n) + 1) * dt
    op, oq = sens[:, lay["obj_pos"]], sens[:, lay["obj_quat"]]
    hp, hq = sens[:, lay["hand_pos"]], sens[:, lay["hand_quat"]]
    f = sens[:, lay["wrist_force"]]
    st = ctl.start_step[b]
    phase_at = lambda name: int(st[PHASES.index(name)])
    i_settle = max(min(phase_at("approach"), n) - 1, 0)
    f = f - f[i_settle]
    finite = bool(np.isfinite(sens).all())
    cols = {g: lay[g] for g in _CONTACT_GROUPS}
    touch = {g: (sens[:, c] > 0).any(axis=1) if c.size else np.zeros(n, bool) for g, c in cols.items()}
    fnorm = lambda c: float(np.nanmax(sens[:, c + 1])) if c.size and n else 0.0
    peak_f = max(fnorm(cols["finger_r_object"]), fnorm(cols["finger_l_object"]))
    peak_s = fnorm(cols["scoop_object"])
    c0 = op[0]
    lift = float(op[-1, 2] - c0[2]) if finite else float("nan")
    reached_lift_end = ctl.phase[b] >= PHASES.index("move") and phase_at("move") > 0
    i_lift = (phase_at("move") - 1) if reached_lift_end else n - 1
    i_lift = min(max(i_lift, 0), n - 1)
    full = ctl.phase[b] >= len(PHASES)
    if full:
        p_h = quat_rotate_inv(hq[[i_lift, n - 1]], op[[i_lift, n - 1]] - hp[[i_lift, n - 1]])
        slip = float(np.linalg.norm(p_h[1] - p_h[0])) if finite else float("nan")
    else:
        slip = float("nan")
    w = max(int(round(success.hold_window / dt)), 1)
    fingers = touch["finger_r_object"] | touch["finger_l_object"]
    hand = fingers | touch["scoop_object"] | touch["palm_object"]
    finger_at_lift = bool(fingers[max(i_lift - w + 1, 0):i_lift + 1].any())
    held_at_end = bool(full and hand[max(n - w, 0):].any())
    lift_at_end_of_lift = float(op[i_lift, 2] - c0[2]) if finite else float("nan")
    min_after_lift = float((op[i_lift:, 2] - c0[2]).min()) if finite else float("nan")
    events = _events(t, f, touch, st, n, dt, i_settle, phase_at("scoop"), cfg.force_threshold)
    push, d_err = _slide(ctl, b, hq[0])
    # before the lift: free (no contact with anything, every support surface is sensed) and how high it rose
    i_lift0 = phase_at("lift") if phase_at("lift") > 0 else n
    free = ~(touch["support"] | hand)[:i_lift0]
    rose = (op[:i_lift0, 2] - c0[2]).max() if i_lift0 > 0 and finite else 0.0

    paper_ok = rules.paper(lift_at_end_of_lift, min_after_lift, full, held_at_end, success)
    failure, reason = rules.failure(
        finite=finite, paper_ok=paper_ok, rise_at_lift_end=lift_at_end_of_lift, lowest_rise_after_lift=min_after_lift,
        was_thrown=rules.thrown(free, rose, w), rise_before_lift=rose,
        was_pushed_off=rules.pushed_off(bool(ctl.slide_reached[b]), push, d_err), push=push,
        scoop_touched=bool(touch["scoop_object"].any()), cfg=success)
    dist_ok, d_tr, d_rot = None, float("nan"), float("nan")
    if success.disturbance:
        if dist is not None:
            c = dist[:, lay["obj_pos"]] + np.einsum("tij,j->ti", quat_matrix(dist[:, lay["obj_quat"]]), ctl.c_local[b])
            d_tr, d_rot = rules.disturbance_motion(c, dist[:, lay["obj_quat"]])
        dist_ok = rules.disturbance(paper_ok, d_tr, d_rot, success)
    sl = slice(record_every - 1, None, record_every)
    return SimResult(
        success=failure == "", reason=reason, times=t[sl], object_trajectory=np.concatenate([op[sl], oq[sl]], axis=1),
        hand_trajectory=np.concatenate([hp[sl], hq[sl]], axis=1), wrist_force=f[sl], contact_events=tuple(events),
        lift=lift, slip=slip, timings=dict(timings), backend=backend,
        qpos=None if qpos is None else qpos[:n][sl].copy(), failure=failure, finger_at_lift=finger_at_lift,
        push=push, slide_reached=bool(ctl.slide_reached[b]), d_error=d_err, peak_finger_force=peak_f,
        peak_scoop_force=peak_s, start_collisions=tuple(start_coll), steps=int(n),
        with_finger=rules.with_finger(paper_ok, finger_at_lift), disturbance=dist_ok, disturbance_translation=d_tr,
        disturbance_rotation=d_rot, held_at_end=held_at_end,
    )
