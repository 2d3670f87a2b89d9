"""Rollouts of the scripted execution: C MuJoCo (``mujoco.rollout``, threads) and MJX (jit/vmap/scan).

Both backends run the same MJCF (``scene_mjcf``) with the same precomputed controls
(``controller.schedule``) and are scored by the same host-side code (``_score``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import os
import time
from typing import Any, Sequence

import mujoco
import numpy as np

from scoopjax.hand import HandParams
from scoopjax.sim.controller import ControllerConfig, Schedule, as_plan, schedule
from scoopjax.sim.mjcf import ModelConfig, scene_mjcf
from scoopjax.sim.scene import SimScene

BACKENDS = ("mujoco", "mjx")
"""Names accepted by ``simulate(backend=...)``."""


@dataclasses.dataclass(frozen=True)
class ContactEvent:
    """One event of a rollout (first occurrence).

    Example:
      >>> ContactEvent("lift_off", 1.7).name
      'lift_off'
    """

    name: str
    """e.g. ``surface_touch``, ``scoop_object``, ``finger_r_object``, ``lift_off``, ``dropped``."""
    time: float
    """Simulated time (s)."""


@dataclasses.dataclass(frozen=True)
class SimResult:
    """Outcome of one simulated execution (returned by ``simulate`` and ``simulate_batch``).

    Example:
      >>> res = simulate(box_plan(SimScene.box()), SimScene.box())
      >>> res.success, res.backend, res.object_trajectory.shape
      (True, 'mujoco', (125, 7))
    """

    success: bool
    """Lifted ≥ ``success_lift`` and held (slip ≤ ``success_slip``) after the transport move."""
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
    """Motion of the object in H from the end of the lift to the end (m)."""
    timings: dict
    """``build_s``, ``compile_s`` (MJX only), ``run_s`` (per batch, wall clock), ``batch``."""
    backend: str
    """``mujoco`` or ``mjx``."""
    qpos: np.ndarray | None = None
    """(T, nq) recorded joint positions (only with ``return_qpos=True``; for rendering)."""


@functools.lru_cache(maxsize=32)
def _build(scene_key: str, scene: SimScene, hand: HandParams, model_cfg: ModelConfig) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(scene_mjcf(scene, hand, model_cfg))


def build_model(scene: SimScene, hand: HandParams | None = None, model_cfg: ModelConfig | None = None) -> mujoco.MjModel:
    """The compiled MuJoCo model of ``scene`` (cached by content).

    Args:
      scene: the scene.
      hand: hand dimensions (default ``HandParams()``).
      model_cfg: physics settings (default ``ModelConfig()``).

    Returns:
      The ``mujoco.MjModel``; the same scene with equal settings returns the same object.

    Example:
      >>> scene = SimScene.box()
      >>> m = build_model(scene)
      >>> m.nu, m is build_model(scene)
      (10, True)
    """
    hand = HandParams() if hand is None else hand
    model_cfg = ModelConfig() if model_cfg is None else model_cfg
    return _build(scene.key() + repr(hand) + repr(model_cfg), scene, hand, model_cfg)


def _qadr(m: mujoco.MjModel, joint: str) -> int:
    return int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)])


def _sens(m: mujoco.MjModel, name: str) -> slice:
    s = m.sensor(name)
    return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))


def _initial_qpos(m: mujoco.MjModel, sch: Schedule, obj_offset: np.ndarray | None) -> np.ndarray:
    q = m.qpos0.copy()
    for name, v in zip(("wrist_x", "wrist_y", "wrist_z", "wrist_yaw", "wrist_pitch", "wrist_roll"), sch.wrist0):
        q[_qadr(m, name)] = v
    q[_qadr(m, "dove_r")], q[_qadr(m, "dove_l")] = sch.theta
    q[_qadr(m, "scoop_hinge")] = 0.0
    if obj_offset is not None:
        a = _qadr(m, "object")
        q[a:a + 3] += obj_offset[:3]
        yaw = obj_offset[3]
        dq = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        qq = np.zeros(4)
        mujoco.mju_mulQuat(qq, dq, q[a + 3:a + 7])
        q[a + 3:a + 7] = qq
    return q


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of (..., 3) arrays; the same arithmetic as ``np.cross``, without its overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _quat_rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (..., 3) vectors by the inverse of (..., 4) unit quaternions (w, x, y, z)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * _cross(-u, v)
    return v + w * t + _cross(-u, t)


_HAND_LINKS = tuple(f"{s}{j}" for s in "rl" for j in range(1, 17))
_CONTACT_GROUPS = {
    "scoop_object": ("scoop_plate", "scoop_wedge"),
    "finger_r_object": tuple(h for h in _HAND_LINKS if h.startswith("r")),
    "finger_l_object": tuple(h for h in _HAND_LINKS if h.startswith("l")),
    "palm_object": ("palm", "palm_back"),
    "table": ("table",),
}
"""Contact-sensor groups scored by ``_score``: event name → the geoms whose contact with the object counts."""

_LAYOUTS: dict = {}


def _layout(m: mujoco.MjModel) -> dict:
    """Sensor slices and contact-sensor columns of ``m`` (computed once per model)."""
    key = id(m)
    if key not in _LAYOUTS:
        names = [m.sensor(i).name for i in range(m.nsensor)]
        lay = {nm: _sens(m, nm) for nm in ("obj_pos", "obj_quat", "hand_pos", "hand_quat", "wrist_force")}
        for group, geoms in _CONTACT_GROUPS.items():
            lay[group] = np.array([int(m.sensor(nm).adr[0]) for nm in names
                                   if nm.startswith("c_obj") and nm.split("_", 2)[2] in geoms], dtype=int)
        _LAYOUTS[key] = (m, lay)  # keep m alive so id(m) stays unique
    return _LAYOUTS[key][1]


def _batch_masks(m: mujoco.MjModel, sens: np.ndarray) -> list[dict]:
    """Per rollout of a (B, nstep, nsensordata) record: finiteness and the (nstep,) contact masks of each group."""
    lay = _layout(m)
    finite = np.isfinite(sens).all(axis=(1, 2))
    B, nstep = sens.shape[:2]
    cols = np.concatenate([lay[g] for g in _CONTACT_GROUPS])
    lo, hi = (int(cols.min()), int(cols.max()) + 1) if cols.size else (0, 0)
    touch = sens[:, :, lo:hi] > 0  # contact counts ("found"): integers, never NaN
    masks = {g: touch[:, :, lay[g] - lo].any(axis=2) if lay[g].size else np.zeros((B, nstep), bool)
             for g in _CONTACT_GROUPS}
    return [{"finite": bool(finite[b]), **{g: v[b] for g, v in masks.items()}} for b in range(B)]


def _score(m, sens: np.ndarray, qpos: np.ndarray | None, sch: Schedule, scene: SimScene, cfg: ControllerConfig,
           model_cfg: ModelConfig, record_every: int, timings: dict, backend: str, pre: dict | None = None) -> SimResult:
    """Success, events and trajectories from one rollout's (nstep, nsensordata) sensor record.

    ``pre`` is this rollout's entry of ``_batch_masks`` (computed here when not given).
    """
    lay = _layout(m)
    pre = _batch_masks(m, sens[None])[0] if pre is None else pre
    dt = model_cfg.timestep
    nstep = sens.shape[0]
    t = (np.arange(nstep) + 1) * dt
    op, oq = sens[:, lay["obj_pos"]], sens[:, lay["obj_quat"]]
    hp, hq = sens[:, lay["hand_pos"]], sens[:, lay["hand_quat"]]
    f = sens[:, lay["wrist_force"]]
    ps = sch.phase_steps
    f = f - f[max(ps["settle"] - 1, 0)]
    finite = pre["finite"]
    c0 = op[0]  # object body frame at the start
    lift = float(op[-1, 2] - c0[2]) if finite else float("nan")  # against gravity, world +z
    i_lift = min(ps["lift"], nstep) - 1
    ends = [i_lift, nstep - 1]  # the object in H at the end of the lift and at the end
    p_h = _quat_rotate_inv(hq[ends], op[ends] - hp[ends])
    slip = float(np.linalg.norm(p_h[1] - p_h[0])) if finite else float("nan")

    events = []
    def first(name: str, mask: np.ndarray, after: int = 0):
        idx = np.flatnonzero(mask[after:])
        if idx.size:
            events.append(ContactEvent(name, float(t[after + idx[0]])))
            return after + int(idx[0])
        return None

    first("surface_touch", np.linalg.norm(f, axis=1) >= cfg.force_threshold, ps["settle"])
    for group in ("scoop_object", "finger_r_object", "finger_l_object", "palm_object"):
        first(group, pre[group])
    table = pre["table"]
    i_off = first("lift_off", ~table, ps["scoop"] - 1 if ps["scoop"] > 0 else 0)
    if i_off is not None:
        first("dropped", table, i_off)
    events.sort(key=lambda e: e.time)

    if not finite:
        success, reason = False, "simulation diverged (non-finite state)"
    elif lift < cfg.success_lift:
        touched = any(e.name == "scoop_object" for e in events)
        why = "the scoop never touched the object" if not touched else "the object was not lifted with the hand"
        success, reason = False, f"{why}: object rose {100 * lift:.1f} cm < {100 * cfg.success_lift:.1f} cm"
    elif slip > cfg.success_slip:
        success, reason = False, f"the object slipped {100 * slip:.1f} cm in the hand during the transport (> {100 * cfg.success_slip:.1f} cm)"
    else:
        success, reason = True, ""
    sl = slice(record_every - 1, None, record_every)
    return SimResult(
        success=bool(success), reason=reason, times=t[sl], object_trajectory=np.concatenate([op[sl], oq[sl]], axis=1),
        hand_trajectory=np.concatenate([hp[sl], hq[sl]], axis=1), wrist_force=f[sl], contact_events=tuple(events),
        lift=lift, slip=slip, timings=dict(timings), backend=backend, qpos=None if qpos is None else qpos[sl].copy(),
    )


def _noise(key: Any, batch: int, pose_noise: tuple[float, float]) -> np.ndarray | None:
    if key is None:
        return None
    import jax

    k1, k2 = jax.random.split(key)
    xy = np.asarray(jax.random.normal(k1, (batch, 2))) * pose_noise[0]
    yaw = np.asarray(jax.random.normal(k2, (batch, 1))) * pose_noise[1]
    return np.c_[xy, np.zeros((batch, 1)), yaw]


def _default_nthread() -> int:
    """The CPUs this process may run on (its affinity mask, e.g. a CI container's share), else the CPU count."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):  # no affinity on this platform
        return os.cpu_count() or 1


_DATAS: dict = {}


def _run_mujoco(m: mujoco.MjModel, qpos0: np.ndarray, ctrl: np.ndarray, nthread: int, want_qpos: bool):
    """C MuJoCo rollouts: (B, nq) initial qpos, (B, nstep, nu) controls → sensordata (and qpos).

    The ``MjData`` of each thread are made once per model and reused; the full state is only
    recorded when qpos is wanted (the rollout's own output, not a re-simulation).
    """
    from mujoco import rollout

    B, nstep = qpos0.shape[0], ctrl.shape[1]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    key = (id(m), nthread)
    if key not in _DATAS:
        _DATAS[key] = (m, [mujoco.MjData(m) for _ in range(max(nthread, 1))])
    datas = _DATAS[key][1]
    d = datas[0]
    states = np.empty((B, mujoco.mj_stateSize(m, spec)))
    for b in range(B):  # the state holds no derived quantities, so no mj_forward is needed here
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos0[b]
        mujoco.mj_getState(m, d, states[b], spec)
    ctrl = np.ascontiguousarray(ctrl, dtype=np.float64)
    sens = np.empty((B, nstep, m.nsensordata))
    state = np.empty((B, nstep, states.shape[1])) if want_qpos else None
    # Shapes and dtypes are made right above, so the wrapper's checks (and its state output,
    # when qpos is not wanted) are skipped; one rollout per chunk balances the threads' loads.
    rollout.rollout([m] * B, datas, states, ctrl, control_spec=mujoco.mjtState.mjSTATE_CTRL.value,
                    skip_checks=True, nstep=nstep, state=state, sensordata=sens, chunk_size=1,
                    persistent_pool=nthread > 1)
    qpos = state[:, :, 1:1 + m.nq] if want_qpos else None
    return sens, qpos


_MJX_CACHE: dict = {}


def _mjx_fn(m: mujoco.MjModel, B: int, nstep: int, guard: bool = True):
    """The jitted ``vmap(scan(mjx.step))`` for this model and batch shape, compiled once."""
    key = (id(m), B, nstep, guard)
    if key in _MJX_CACHE:
        return _MJX_CACHE[key][1], 0.0
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from scoopjax.sim.mjx_collision import patched_capsule_convex

    mx = mjx.put_model(m)
    qadr = slice(0, m.nq)

    def one(qpos0, ctrl):
        d = mjx.make_data(mx).replace(qpos=qpos0)
        d = mjx.forward(mx, d)

        def step(d, u):
            d = mjx.step(mx, d.replace(ctrl=u))
            return d, (d.sensordata, d.qpos[qadr])

        _, out = jax.lax.scan(step, d, ctrl)
        return out

    fn = jax.jit(jax.vmap(one))
    t0 = time.perf_counter()
    with patched_capsule_convex() if guard else contextlib.nullcontext():  # see mjx_collision
        compiled = fn.lower(jnp.zeros((B, m.nq), jnp.float32), jnp.zeros((B, nstep, m.nu), jnp.float32)).compile()
    _MJX_CACHE[key] = (m, compiled)  # keep m alive so id(m) stays unique
    return compiled, time.perf_counter() - t0


def _run_mjx(m: mujoco.MjModel, qpos0: np.ndarray, ctrl: np.ndarray, want_qpos: bool, guard: bool = True):
    import jax
    import jax.numpy as jnp

    fn, compile_s = _mjx_fn(m, qpos0.shape[0], ctrl.shape[1], guard)
    t0 = time.perf_counter()
    sens, qpos = fn(jnp.asarray(qpos0, jnp.float32), jnp.asarray(ctrl, jnp.float32))
    sens = np.asarray(jax.block_until_ready(sens), dtype=float)
    run_s = time.perf_counter() - t0
    return sens, (np.asarray(qpos, dtype=float) if want_qpos else None), compile_s, run_s


def simulate_batch(
    plans: Sequence[Any],
    scenes: SimScene | Sequence[SimScene],
    *,
    backend: str = "mujoco",
    key: Any = None,
    hand: HandParams | None = None,
    model_cfg: ModelConfig | None = None,
    cfg: ControllerConfig | None = None,
    bounds: tuple[tuple[float, float], ...] | None = None,
    nthread: int | None = None,
    record_every: int = 10,
    return_qpos: bool = False,
    pose_noise: tuple[float, float] = (0.002, math.radians(2.0)),
) -> list[SimResult]:
    """Simulate many plans (one scene for all, or one per plan); plans sharing a scene are batched.

    Args:
      plans: B plans (``Plan``-like objects with ``x``, ``T_world_hand``, ``plane_normal``, or
        their JSON dicts), all validated first (``ValueError`` on NaN / out-of-bounds x).
      scenes: one ``SimScene`` or B of them.
      backend: ``"mujoco"`` (C MuJoCo, ``mujoco.rollout`` with threads; the CPU default) or
        ``"mjx"`` (``jit(vmap(scan))``, for GPUs; compiles once per model and batch shape).
      key: optional JAX PRNG key; if given, each rollout's object start pose is perturbed by
        normal noise of std ``pose_noise`` = (position m, yaw rad).
      hand, model_cfg, cfg: hand dimensions, physics settings, controller settings.
      bounds: bounds of x (default ``controller.DEFAULT_BOUNDS``).
      nthread: C backend threads (default: the CPUs this process may run on).
      record_every: keep every k-th step in the returned trajectories.
      return_qpos: also return the recorded qpos (for ``render``).
      pose_noise: see ``key``.

    Returns:
      B ``SimResult`` in the order of ``plans``.

    Example:
      >>> from scoopjax.sim import SimScene, simulate_batch, box_plan
      >>> scene = SimScene.box()
      >>> res = simulate_batch([box_plan(scene)], scene)
      >>> res[0].success
      True
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if record_every < 1:
        raise ValueError(f"record_every must be >= 1, got {record_every}")
    hand = HandParams() if hand is None else hand
    model_cfg = ModelConfig() if model_cfg is None else model_cfg
    cfg = ControllerConfig() if cfg is None else cfg
    pa = [as_plan(p, bounds) for p in plans]
    if isinstance(scenes, SimScene):
        scenes = [scenes] * len(pa)
    scenes = list(scenes)
    if len(scenes) != len(pa):
        raise ValueError(f"got {len(pa)} plans but {len(scenes)} scenes")
    noise = _noise(key, len(pa), pose_noise)
    nthread = _default_nthread() if nthread is None else int(nthread)

    groups: dict[int, list[int]] = {}
    for i, s in enumerate(scenes):
        groups.setdefault(id(s), []).append(i)
    out: list[SimResult | None] = [None] * len(pa)
    for idx in groups.values():
        scene = scenes[idx[0]]
        t0 = time.perf_counter()
        m = build_model(scene, hand, model_cfg)
        schs = [schedule(pa[i], scene, hand=hand, model_cfg=model_cfg, cfg=cfg) for i in idx]
        qpos0 = np.stack([_initial_qpos(m, sch, None if noise is None else noise[i]) for sch, i in zip(schs, idx)])
        ctrl = np.stack([sch.ctrl for sch in schs])
        build_s = time.perf_counter() - t0
        if backend == "mujoco":
            t0 = time.perf_counter()
            sens, qpos = _run_mujoco(m, qpos0, ctrl, nthread, return_qpos)
            timings = {"build_s": build_s, "compile_s": 0.0, "run_s": time.perf_counter() - t0, "batch": len(idx)}
        else:
            sens, qpos, compile_s, run_s = _run_mjx(m, qpos0, ctrl, return_qpos, model_cfg.mjx_capsule_guard)
            timings = {"build_s": build_s, "compile_s": compile_s, "run_s": run_s, "batch": len(idx)}
        pre = _batch_masks(m, sens)
        for b, i in enumerate(idx):
            out[i] = _score(m, sens[b], None if qpos is None else qpos[b], schs[b], scene, cfg, model_cfg,
                            record_every, timings, backend, pre[b])
    return out  # type: ignore[return-value]


def simulate(plan: Any, scene: SimScene, *, backend: str = "mujoco", key: Any = None, **kwargs: Any) -> SimResult:
    """Simulate the paper's execution of one plan in one scene; see ``simulate_batch`` for options.

    Args:
      plan: a ``Plan``-like object (``x`` (5,), ``T_world_hand`` (4, 4), ``plane_normal`` (3,)) or
        its JSON dict.
      scene: the ``SimScene``.
      backend: ``"mujoco"`` or ``"mjx"``.
      key: optional JAX PRNG key for object pose noise.
      **kwargs: forwarded to ``simulate_batch``.

    Returns:
      The ``SimResult``.

    Raises:
      ValueError: a bad plan (NaN, out of bounds, pose not on the plane) or an unknown backend.

    Example:
      >>> scene = SimScene.box()
      >>> res = simulate(box_plan(scene), scene)
      >>> res.success, res.lift > 0.05
      (True, True)
    """
    return simulate_batch([plan], scene, backend=backend, key=key, **kwargs)[0]


def plan_for(scene: SimScene, x: Sequence[float], *, hand: HandParams | None = None) -> dict:
    """A plan dict (the ``Plan.to_dict`` JSON layout) placing H for ``x`` around the scene's object.

    Uses the plane frame convention of SSG.md (γ measured from the plane frame's x axis) and the
    object's volume centroid as the object centre. Handy for tests and hand-chosen plans.

    Args:
      scene: the scene (its plane and object).
      x: (5,) [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      hand: hand dimensions (default ``HandParams()``).

    Returns:
      ``{"x", "T_world_hand", "plane_normal"}`` as lists.

    Example:
      >>> p = plan_for(SimScene.box(), [-0.5, 0.5, 0.02, 0.0, 0.1])
      >>> sorted(p), np.asarray(p["T_world_hand"]).shape
      (['T_world_hand', 'plane_normal', 'x'], (4, 4))
    """
    from scoopjax import hand as hand_mod
    import jax.numpy as jnp

    hand = HandParams() if hand is None else hand
    x = np.asarray(x, dtype=float)
    R_wp, o = scene.R_world_plane, np.asarray(scene.plane_origin, dtype=float)
    n = scene.unit_normal
    c = scene.object_center()
    c_plane = c - ((c - o) @ n) * n
    T_ph = np.asarray(hand_mod.T_plane_hand(jnp.asarray(x, jnp.float32), hand), dtype=float)
    T_wp = np.eye(4)
    T_wp[:3, :3], T_wp[:3, 3] = R_wp, c_plane
    return {"x": x.tolist(), "T_world_hand": (T_wp @ T_ph).tolist(), "plane_normal": n.tolist()}


def box_plan(scene: SimScene, d: float = 0.02, gamma: float = 0.0, alpha: float = math.radians(5.0),
             theta: tuple[float, float] = (-math.radians(30.0), math.radians(30.0))) -> dict:
    """A hand-chosen good plan for a box-like object: fingers slightly inward, scoop at d.

    Args:
      scene: the scene.
      d: scoop distance d (m); gamma: heading γ (rad); alpha: tilt α (rad); theta: (θR, θL) (rad).

    Returns:
      The plan dict of ``plan_for``.

    Example:
      >>> [round(v, 4) for v in box_plan(SimScene.box())["x"]]
      [-0.5236, 0.5236, 0.02, 0.0, 0.0873]
    """
    return plan_for(scene, [theta[0], theta[1], d, gamma, alpha])


def agreement_plans(scene: SimScene) -> list[dict]:
    """The fixed set of 16 plans on which the two backends are compared (tests, ``sim_fidelity``).

    Five hand-chosen plans (the first is ``box_plan(scene)``, a success on the default box), nine
    random ones (seed 0, x within the default bounds) and two clear misses last (the scoop passes
    20 cm and 25 cm beside the object).

    Args:
      scene: the scene (made for ``SimScene.box()``).

    Returns:
      16 plan dicts (``plan_for`` layout).

    Example:
      >>> len(agreement_plans(SimScene.box()))
      16
    """
    rng = np.random.default_rng(0)
    plans = [box_plan(scene, d=0.02), box_plan(scene, d=0.0, theta=(-1.2, 1.2)), box_plan(scene, gamma=2.0),
             box_plan(scene, d=0.04, alpha=-0.2), box_plan(scene, gamma=-1.0, theta=(-0.8, 0.3))]
    plans += [plan_for(scene, [rng.uniform(-1.5, 0), rng.uniform(0, 1.5), rng.uniform(0, 0.05),
                               rng.uniform(-3, 3), rng.uniform(-0.3, 0.3)]) for _ in range(9)]
    p = box_plan(scene)
    for side in (0.2, -0.25):
        T = np.array(p["T_world_hand"])
        T[:3, 3] += side * T[:3, 1]  # the scoop passes beside the box
        plans.append(dict(p, T_world_hand=T.tolist()))
    return plans
