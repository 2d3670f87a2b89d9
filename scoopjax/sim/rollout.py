"""Rollouts of the closed-loop execution: C MuJoCo (``mujoco.rollout``, threads) and MJX (jit/vmap/scan).

Both backends run the same MJCF (``scene_mjcf``) in chunks of one control period: the host-side
controller (``controller.ClosedLoop``) reads the state at the end of a chunk and sets the next
chunk's targets, so the slide ends where the *simulated* object is, not where it was planned to
be. The C backend rolls out only the rollouts still running (a rollout stops once its outcome is
decided), and the scene groups of a batch with several scenes at the same time; MJX keeps its
compiled batch shape and ignores finished rows. Both are scored by the
same host-side code (``_score``).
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

from scoopjax.model.hand import HandParams
from scoopjax.sim import success as rules
from scoopjax.sim.controller import PHASES, ClosedLoop, ControllerConfig, Measurement, Schedule, as_plan, schedule
from scoopjax.sim.mjcf import ACTUATORS, WRIST_JOINTS, PhysicsConfig, scene_mjcf
from scoopjax.sim.scene import SimScene
from scoopjax.sim.success import DISTURBANCE_DIRECTIONS, SuccessConfig
from scoopjax.spatial import quat_matrix

BACKENDS = ("mujoco", "mjx")
"""Names accepted by ``simulate(backend=...)``."""

FAILURES = ("diverged", "thrown", "pushed_off", "not_lifted", "dropped")
"""Failure kinds of ``SimResult.failure`` under the paper's rule ("" on success), see ``_score``:
``dropped`` = picked up, then lost before the end of the hold."""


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
    """One of ``FAILURES`` ("" on success)."""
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


@functools.lru_cache(maxsize=32)
def _build(scene_key: str, scene: SimScene, hand: HandParams, physics: PhysicsConfig) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(scene_mjcf(scene, hand, physics))


def build_model(scene: SimScene, hand: HandParams | None = None, physics: PhysicsConfig | None = None) -> mujoco.MjModel:
    """The compiled MuJoCo model of ``scene`` (cached by content).

    Args:
      scene: the scene.
      hand: hand dimensions (default ``HandParams()``).
      physics: physics settings (default ``PhysicsConfig()``).

    Returns:
      The ``mujoco.MjModel``; the same scene with equal settings returns the same object.

    Example:
      >>> scene = SimScene.box()
      >>> m = build_model(scene)
      >>> m.nu, m is build_model(scene)
      (10, True)
    """
    hand = HandParams() if hand is None else hand
    physics = PhysicsConfig() if physics is None else physics
    return _build(scene.key() + repr(hand) + repr(physics), scene, hand, physics)


def _qadr(m: mujoco.MjModel, joint: str) -> int:
    return int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)])


def _sens(m: mujoco.MjModel, name: str) -> slice:
    s = m.sensor(name)
    return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))


def _initial_qpos(m: mujoco.MjModel, sch: Schedule, obj_offset: np.ndarray | None) -> np.ndarray:
    q = m.qpos0.copy()
    for name, v in zip(WRIST_JOINTS, sch.wrist0):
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
    "support": ("table",),
}
"""Contact-sensor groups scored by ``_score``: event name → the geoms whose contact with the object
counts. ``support`` is every support surface: the sliding plane (the geom named ``table``, a wall
in wall scenes) and every static box of the scene (``box0``, ``box1``, …: the real table, walls)."""


def _in_group(group: str, geom: str) -> bool:
    return geom in _CONTACT_GROUPS[group] or (group == "support" and geom.startswith("box") and geom[3:].isdigit())

_LAYOUTS: dict = {}
MODEL_CACHE_SIZE = 32
"""Models whose per-model data (sensor layouts, MjData, MJX programs) are kept; the oldest beyond
it are dropped (a long-running process that verifies many scenes would otherwise keep every model)."""


def _remember(cache: dict, key, value):
    """Insert ``value`` under ``key``, dropping the oldest entries beyond :data:`MODEL_CACHE_SIZE`."""
    cache[key] = value
    while len(cache) > MODEL_CACHE_SIZE:
        cache.pop(next(iter(cache)), None)
    return value


def _layout(m: mujoco.MjModel) -> dict:
    """Sensor slices and contact-sensor columns of ``m`` (computed once per model)."""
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
    _remember(_LAYOUTS, key, (m, lay))  # keep m alive so id(m) stays unique while cached
    return lay


def _measure(lay: dict, row: np.ndarray) -> Measurement:
    """The controller's measurement from (B, nsensordata) sensor rows."""
    return Measurement(q=row[:, lay["q"]], wrist_force=row[:, lay["wrist_force"]], obj_pos=row[:, lay["obj_pos"]],
                       obj_quat=row[:, lay["obj_quat"]], hand_pos=row[:, lay["hand_pos"]],
                       hand_quat=row[:, lay["hand_quat"]], f_scoop=row[:, lay["f_scoop"]][:, 0],
                       palm_contact=(row[:, lay["palm_object"]] > 0).any(axis=1))


def _hand_bodies(m: mujoco.MjModel) -> set[int]:
    """The bodies of the hand: the palm and everything below it."""
    palm = m.body("palm").id
    out = set()
    for b in range(m.nbody):
        a = b
        while a > 0 and a != palm:
            a = int(m.body_parentid[a])
        if a == palm:
            out.add(b)
    return out


def _penetrations(m: mujoco.MjModel, d: mujoco.MjData, hand_bodies: set[int]) -> tuple[str, ...]:
    """The penetrating geom pairs of a forwarded ``d`` that involve one hand geom."""
    pairs = []
    for c in d.contact[:d.ncon]:
        b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
        if c.dist < -1e-4 and (b1 in hand_bodies) != (b2 in hand_bodies):
            pairs.append(f"{m.geom(c.geom1).name}/{m.geom(c.geom2).name}")
    return tuple(sorted(set(pairs)))


def _start_collisions(m: mujoco.MjModel, qpos0: np.ndarray) -> list[tuple[str, ...]]:
    """Per rollout, the penetrating geom pairs at the initial state that involve a hand geom."""
    d = mujoco.MjData(m)
    hand_bodies = _hand_bodies(m)
    out = []
    for q in qpos0:
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        out.append(_penetrations(m, d, hand_bodies))
    return out


_DATAS: dict = {}


class _CChunks:
    """C MuJoCo chunk stepper: ``mujoco.rollout`` over the active rollouts, states carried between chunks.

    With ``pool`` (a ``mujoco.rollout.Rollout``) the chunks run on that pool's threads with MjData of
    their own, so that several steppers may run at once (one per thread of ``simulate_batch``);
    without it, on the module's persistent pool with MjData cached per model.
    """

    def __init__(self, m: mujoco.MjModel, qpos0: np.ndarray, nthread: int, pool: Any = None):
        from mujoco import rollout

        self.rollout, self.m, self.pool = rollout, m, pool
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        if pool is None:
            key = (id(m), nthread)
            entry = _DATAS.get(key)
            if entry is None:
                entry = _remember(_DATAS, key, (m, [mujoco.MjData(m) for _ in range(max(nthread, 1))]))
            self.datas = entry[1]
        else:
            self.datas = [mujoco.MjData(m) for _ in range(max(nthread, 1))]
        self.nthread = nthread
        d = self.datas[0]
        B = qpos0.shape[0]
        self.state = np.empty((B, mujoco.mj_stateSize(m, self.spec)))
        self.sens0 = np.empty((B, m.nsensordata))
        hand_bodies = _hand_bodies(m)
        self.start_collisions = []  # the same forward pass as _start_collisions, done once
        for b in range(B):
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos0[b]
            mujoco.mj_forward(m, d)  # sensors of the initial state: the controller's first measurement
            self.sens0[b] = d.sensordata
            mujoco.mj_getState(m, d, self.state[b], self.spec)
            self.start_collisions.append(_penetrations(m, d, hand_bodies))

    def step(self, idx: np.ndarray, ctrl: np.ndarray, want_qpos: bool):
        """Advance rollouts ``idx`` by ctrl's (len(idx), k, nu) steps → (len(idx), k, ns) sensors, qpos or None."""
        m = self.m
        n, k = ctrl.shape[:2]
        sens = np.empty((n, k, m.nsensordata))
        state = np.empty((n, k, self.state.shape[1]))
        # shapes and dtypes are made right here, so the wrapper's checks are skipped
        args = ([m] * n, self.datas, np.ascontiguousarray(self.state[idx]), np.ascontiguousarray(ctrl, dtype=np.float64))
        kw = dict(control_spec=mujoco.mjtState.mjSTATE_CTRL.value, skip_checks=True, nstep=k, state=state, sensordata=sens,
                  chunk_size=1)
        if self.pool is None:
            self.rollout.rollout(*args, **kw, persistent_pool=self.nthread > 1)
        else:
            self.pool.rollout(*args, **kw)
        self.state[idx] = state[:, -1]
        return sens, (state[:, :, 1:1 + m.nq] if want_qpos else None)

    def disturb(self, idx: np.ndarray, ctrl: np.ndarray, xfrc: np.ndarray, nstep: int) -> np.ndarray:
        """Advance rollouts ``idx`` by ``nstep`` steps with constant (len(idx), nu) controls and
        (len(idx), nbody, 6) applied body wrenches (world frame, at each body's centre of mass)
        → (len(idx), nstep, ns) sensors."""
        m = self.m
        n = len(idx)
        u = np.concatenate([ctrl, xfrc.reshape(n, -1)], axis=1)
        u = np.ascontiguousarray(np.repeat(u[:, None, :], nstep, axis=1), dtype=np.float64)
        sens = np.empty((n, nstep, m.nsensordata))
        state = np.empty((n, nstep, self.state.shape[1]))
        spec = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_XFRC_APPLIED)
        args = ([m] * n, self.datas, np.ascontiguousarray(self.state[idx]), u)
        kw = dict(control_spec=spec, skip_checks=True, nstep=nstep, state=state, sensordata=sens, chunk_size=1)
        if self.pool is None:
            self.rollout.rollout(*args, **kw, persistent_pool=self.nthread > 1)
        else:
            self.pool.rollout(*args, **kw)
        self.state[idx] = state[:, -1]
        return sens


_MJX_CACHE: dict = {}


def _mjx_fns(m: mujoco.MjModel, B: int, k: int, guard: bool = True):
    """Jitted MJX init ``(B, nq) qpos → data, sensors`` and chunk ``data, (B, k, nu) → data, sensors, qpos``."""
    key = (id(m), B, k, guard)
    entry = _MJX_CACHE.get(key)
    if entry is not None:
        return entry[1], 0.0
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from scoopjax.sim.mjx_collision import patched_capsule_convex

    mx = mjx.put_model(m)

    def init(qpos0):
        d = mjx.make_data(mx).replace(qpos=qpos0)
        d = mjx.forward(mx, d)
        return d, d.sensordata

    def chunk(d, ctrl):
        def step(d, u):
            d = mjx.step(mx, d.replace(ctrl=u))
            return d, (d.sensordata, d.qpos)

        return jax.lax.scan(step, d, ctrl)

    t0 = time.perf_counter()
    with patched_capsule_convex() if guard else contextlib.nullcontext():  # see mjx_collision
        f_init = jax.jit(jax.vmap(init)).lower(jnp.zeros((B, m.nq), jnp.float32)).compile()
        d_shape = jax.eval_shape(jax.vmap(init), jnp.zeros((B, m.nq), jnp.float32))[0]
        f_chunk = jax.jit(jax.vmap(chunk)).lower(d_shape, jnp.zeros((B, k, m.nu), jnp.float32)).compile()
    _remember(_MJX_CACHE, key, (m, (f_init, f_chunk)))  # keep m alive so id(m) stays unique while cached
    return (f_init, f_chunk), time.perf_counter() - t0


def _mjx_disturb_fn(m: mujoco.MjModel, d: Any, u: Any, xf: Any, nstep: int, guard: bool):
    """Compiled MJX ``data, (B, nu) ctrl, (B, nbody, 6) xfrc → data, (B, nstep, ns) sensors`` (constant inputs)."""
    key = (id(m), u.shape[0], nstep, guard, "disturb")
    entry = _MJX_CACHE.get(key)
    if entry is not None:
        return entry[1]
    import jax
    from mujoco import mjx

    from scoopjax.sim.mjx_collision import patched_capsule_convex

    mx = mjx.put_model(m)

    def run(d, u, xf):
        def step(d, _):
            d = mjx.step(mx, d.replace(ctrl=u, xfrc_applied=xf))
            return d, d.sensordata

        return jax.lax.scan(step, d, None, length=nstep)

    with patched_capsule_convex() if guard else contextlib.nullcontext():  # see mjx_collision
        f = jax.jit(jax.vmap(run)).lower(d, u, xf).compile()
    _remember(_MJX_CACHE, key, (m, f))
    return f


class _MjxChunks:
    """MJX chunk stepper: the whole batch every chunk (one compiled shape); finished rows are ignored."""

    def __init__(self, m: mujoco.MjModel, qpos0: np.ndarray, k: int, guard: bool):
        import jax.numpy as jnp

        (self.f_init, self.f_chunk), self.compile_s = _mjx_fns(m, qpos0.shape[0], k, guard)
        self.m, self.guard = m, guard
        self.d, sens0 = self.f_init(jnp.asarray(qpos0, jnp.float32))
        self.sens0 = np.asarray(sens0, dtype=float)
        self.B, self.nu = qpos0.shape[0], m.nu
        self.last = np.zeros((self.B, k, m.nu))

    def step(self, idx: np.ndarray, ctrl: np.ndarray, want_qpos: bool):
        import jax.numpy as jnp

        # every chunk is one control period, the compiled k steps (the horizon is whole periods)
        full = self.last.copy()
        full[idx] = ctrl
        self.last = full
        self.d, (sens, qpos) = self.f_chunk(self.d, jnp.asarray(full, jnp.float32))
        sens = np.asarray(sens, dtype=float)[idx]
        return sens, (np.asarray(qpos, dtype=float)[idx] if want_qpos else None)

    def disturb(self, idx: np.ndarray, ctrl: np.ndarray, xfrc: np.ndarray, nstep: int) -> np.ndarray:
        """As ``_CChunks.disturb``; the other rows hold their last controls with no applied force."""
        import jax.numpy as jnp

        u = self.last[:, -1].copy()
        u[idx] = ctrl
        xf = np.zeros((self.B,) + xfrc.shape[1:])
        xf[idx] = xfrc
        u, xf = jnp.asarray(u, jnp.float32), jnp.asarray(xf, jnp.float32)
        f = _mjx_disturb_fn(self.m, self.d, u, xf, nstep, self.guard)
        self.d, sens = f(self.d, u, xf)
        return np.asarray(sens, dtype=float)[idx]


def _run(stepper, lay: dict, schs: list[Schedule], physics: PhysicsConfig, cfg: ControllerConfig, want_qpos: bool,
         success: SuccessConfig, m: mujoco.MjModel):
    """Closed-loop rollouts chunk by chunk: (B, nmax, ns) sensors (unset after a rollout stopped), qpos, controller,
    steps, and the disturbance phase's sensors (B rows, None for a rollout that did not run it)."""
    B = len(schs)
    dt = physics.timestep
    ctl = ClosedLoop(schs, physics, cfg)
    nmax = max(s.nstep_max(cfg, dt) for s in schs)
    ns = stepper.sens0.shape[1]
    sens = np.empty((B, nmax, ns))  # rows past a rollout's own steps stay unset: _score reads only its first steps[b]
    qpos = None
    last = stepper.sens0.copy()
    active = np.ones(B, bool)
    steps = np.zeros(B, int)
    z0 = last[:, lay["obj_pos"]][:, 2].copy()
    step = 0
    nstep_each = np.array([s.nstep_max(cfg, dt) for s in schs])
    last_ctrl = np.zeros((B, len(ACTUATORS)))
    while active.any() and step < nmax:
        ctrl = ctl.controls(step * dt, step, _measure(lay, last), active)  # one control period
        kk = ctrl.shape[1]
        idx = np.flatnonzero(active)
        s_chunk, q_chunk = stepper.step(idx, ctrl[idx], want_qpos)
        sens[idx, step:step + kk] = s_chunk
        if want_qpos:
            if qpos is None:
                qpos = np.empty((B, nmax, q_chunk.shape[2]))
            qpos[idx, step:step + kk] = q_chunk
        last[idx] = s_chunk[:, -1]
        last_ctrl[idx] = ctrl[idx, -1]
        step += kk
        steps[idx] = step
        bad = ~np.isfinite(s_chunk).all(axis=(1, 2))
        # decided: done, diverged, past its own horizon, or (early stop) not lifted at the end of the lift
        done = (ctl.phase[idx] >= len(PHASES)) | bad | (step >= nstep_each[idx])
        if cfg.early_stop:
            rise = s_chunk[:, -1, lay["obj_pos"]][:, 2] - z0[idx]
            done |= (ctl.phase[idx] >= PHASES.index("move")) & (rise < success.pickup_height)
        active[idx[done]] = False
    dist: list[np.ndarray | None] = [None] * B
    if success.disturbance:
        # The hand holds its final targets; the object's weight is applied along each world axis in turn.
        ok = (ctl.phase >= len(PHASES)) & np.isfinite(last).all(axis=1) & (last[:, lay["obj_pos"]][:, 2] - z0 >= success.pickup_height)
        idx = np.flatnonzero(ok)
        if idx.size:
            nd = max(int(round(success.disturbance_duration / dt)), 1)
            obj = m.body("object").id
            weight = 9.81 * np.array([float(m.body_subtreemass[obj])])  # the object's weight (N)
            rows = [last[idx][:, None, :]]
            for direction in DISTURBANCE_DIRECTIONS:
                xf = np.zeros((idx.size, m.nbody, 6))
                xf[:, obj, :3] = weight[0] * direction
                rows.append(stepper.disturb(idx, last_ctrl[idx], xf, nd))
            allrows = np.concatenate(rows, axis=1)  # (n, 1 + 6 nd, ns): the held pose first
            for j, b in enumerate(idx):
                dist[b] = allrows[j]
    return sens, qpos, ctl, steps, dist


def _score(m, sens: np.ndarray, qpos: np.ndarray | None, ctl: ClosedLoop, b: int, n: int, cfg: ControllerConfig,
           physics: PhysicsConfig, record_every: int, timings: dict, backend: str, start_coll: tuple,
           success: SuccessConfig, dist: np.ndarray | None) -> SimResult:
    """Success, failure kind, events, forces and trajectories of rollout ``b`` from its first ``n`` sensor rows."""
    lay = _layout(m)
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
        p_h = _quat_rotate_inv(hq[[i_lift, n - 1]], op[[i_lift, n - 1]] - hp[[i_lift, n - 1]])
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

    events = []

    def first(name: str, mask: np.ndarray, after: int = 0):
        idx = np.flatnonzero(mask[after:])
        if idx.size:
            events.append(ContactEvent(name, float(t[after + idx[0]])))
            return after + int(idx[0])
        return None

    first("surface_touch", np.linalg.norm(f, axis=1) >= cfg.force_threshold, i_settle)
    for group in ("scoop_object", "finger_r_object", "finger_l_object", "palm_object"):
        first(group, touch[group])
    i_scoop = phase_at("scoop")
    i_off = first("lift_off", ~touch["support"], max(i_scoop - 1, 0)) if i_scoop > 0 else None
    if i_off is not None:
        first("dropped", touch["support"], i_off)
    for j, name in enumerate(PHASES[1:], start=1):
        if 0 < st[j] <= n:
            events.append(ContactEvent(f"phase_{name}", float(st[j] * dt)))
    events.sort(key=lambda e: e.time)

    # the slide: push and how it ended
    c_start, c_end = ctl.slide_start_c[b], ctl.slide_end_c[b]
    n_w = ctl.up[b]  # not used for the push: the push is measured in the sliding plane
    del n_w
    push = float("nan")
    if np.isfinite(c_start).all() and np.isfinite(c_end).all():
        R_hs = _quat_rotate_inv(hq[0:1], (c_end - c_start)[None])[0]  # in H: the plane is H's xy
        push = float(np.hypot(R_hs[0], R_hs[1]))
    d_err = float(ctl.D_end[b] - ctl.D_star[b]) if np.isfinite(ctl.D_end[b]) else float("nan")
    # airborne before the lift (no contact with anything for 20 ms): thrown
    i_lift0 = phase_at("lift") if phase_at("lift") > 0 else n
    anyc = touch["support"] | hand  # every support surface is sensed: free = airborne
    free = ~anyc[:i_lift0]
    run = np.convolve(free.astype(int), np.ones(w, int), mode="valid") >= w if free.size >= w else np.zeros(0, bool)
    rose = (op[:i_lift0, 2] - c0[2]).max() if i_lift0 > 0 and finite else 0.0
    thrown = bool(run.any()) and rose > 0.01

    paper_ok = rules.paper(lift_at_end_of_lift, min_after_lift, full, held_at_end, success)
    if not finite:
        failure, reason = "diverged", "simulation diverged (non-finite state)"
    elif paper_ok:
        failure, reason = "", ""
    elif lift_at_end_of_lift >= success.pickup_height:
        failure = "dropped"
        reason = (f"the object fell during the transport or hold: its rise went down to {100 * min_after_lift:.1f} cm "
                  f"< {100 * success.pickup_height:.1f} cm" if min_after_lift < success.pickup_height else
                  "the object was not held at the end: no hand contact in the last control period")
    elif thrown:
        failure, reason = "thrown", (f"the object left the hand before the lift (thrown, or rolled off the scoop): free for "
                                     f"≥ 20 ms after rising {100 * rose:.1f} cm")
    elif not ctl.slide_reached[b] and np.isfinite(push) and (push > 0.02 or d_err > 0.02):
        failure = "pushed_off"
        reason = f"the scoop pushed the object: moved {100 * push:.1f} cm during the slide, d* not reached"
    else:
        touched = touch["scoop_object"].any()
        why = "the scoop never touched the object" if not touched else "the object was not lifted with the hand"
        failure, reason = "not_lifted", f"{why}: object rose {100 * lift_at_end_of_lift:.1f} cm < {100 * success.pickup_height:.1f} cm"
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



def simulate_batch(
    plans: Sequence[Any],
    scenes: SimScene | Sequence[SimScene],
    *,
    backend: str = "mujoco",
    key: Any = None,
    hand: HandParams | None = None,
    physics: PhysicsConfig | None = None,
    cfg: ControllerConfig | None = None,
    bounds: tuple[tuple[float, float], ...] | None = None,
    nthread: int | None = None,
    record_every: int = 10,
    return_qpos: bool = False,
    pose_noise: tuple[float, float] = (0.002, math.radians(2.0)),
    success: SuccessConfig | None = None,
) -> list[SimResult]:
    """Simulate many plans (one scene for all, or one per plan); plans sharing a scene are batched.

    Args:
      plans: B plans (``Plan``-like objects with ``x``, ``T_world_hand``, ``plane_normal``, or
        their JSON dicts), all validated first (``ValueError`` on NaN / out-of-bounds x).
      scenes: one ``SimScene`` or B of them.
      backend: ``"mujoco"`` (C MuJoCo, ``mujoco.rollout`` with threads; the CPU default) or
        ``"mjx"`` (``jit(vmap(scan))`` per control chunk, for GPUs; compiles once per model and
        batch shape).
      key: optional JAX PRNG key; if given, each rollout's object start pose is perturbed by
        normal noise of std ``pose_noise`` = (position m, yaw rad).
      hand, physics, cfg: hand dimensions, physics settings, controller settings.
      bounds: bounds of x (default ``controller.DEFAULT_BOUNDS``).
      nthread: C backend threads (default: the CPUs this process may run on). With several
        scenes, up to ``max(nthread, 2)`` scene groups run at once, each on ``nthread`` threads of
        its own (the outcomes are those of one group after the other).
      record_every: keep every k-th step in the returned trajectories.
      return_qpos: also return the recorded qpos (for ``render``).
      pose_noise: see ``key``.
      success: the success rules' thresholds and whether the disturbance phase runs (default
        ``SuccessConfig()``: it does not).

    Returns:
      B ``SimResult`` in the order of ``plans``.

    Example:
      >>> from scoopjax.sim import SimScene, simulate_batch, box_plan
      >>> scene = SimScene.box()
      >>> res = simulate_batch([box_plan(scene)], scene)
      >>> res[0].success, res[0].start_collisions
      (True, ())
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if record_every < 1:
        raise ValueError(f"record_every must be >= 1, got {record_every}")
    hand = HandParams() if hand is None else hand
    physics = PhysicsConfig() if physics is None else physics
    cfg = ControllerConfig() if cfg is None else cfg
    success = SuccessConfig() if success is None else success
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
    prepared = []
    for idx in groups.values():  # models are built here, one group after the other (the MJCF compiler is not threaded)
        scene = scenes[idx[0]]
        t0 = time.perf_counter()
        m = build_model(scene, hand, physics)
        lay = _layout(m)
        schs = [schedule(pa[i], scene, hand=hand, physics=physics, cfg=cfg) for i in idx]
        qpos0 = np.stack([_initial_qpos(m, sch, None if noise is None else noise[i]) for sch, i in zip(schs, idx)])
        coll = _start_collisions(m, qpos0) if backend != "mujoco" else None  # C: found by _CChunks' forward pass
        prepared.append((idx, m, lay, schs, qpos0, coll, time.perf_counter() - t0))

    def run_group(group: tuple, pool: Any = None) -> None:
        idx, m, lay, schs, qpos0, coll, build_s = group
        t0 = time.perf_counter()
        if backend == "mujoco":
            stepper = _CChunks(m, qpos0, nthread, pool)
            coll = stepper.start_collisions
            compile_s = 0.0
        else:
            k = max(int(round(cfg.control_period / physics.timestep)), 1)
            stepper = _MjxChunks(m, qpos0, k, physics.mjx_capsule_guard)
            compile_s = stepper.compile_s
            t0 = time.perf_counter()
        sens, qpos, ctl, steps, dist = _run(stepper, lay, schs, physics, cfg, return_qpos, success, m)
        timings = {"build_s": build_s, "compile_s": compile_s, "run_s": time.perf_counter() - t0, "batch": len(idx)}
        for b, i in enumerate(idx):
            out[i] = _score(m, sens[b], None if qpos is None else qpos[b], ctl, b, int(steps[b]), cfg, physics,
                            record_every, timings, backend, coll[b], success, dist[b])

    if backend == "mujoco" and len(prepared) > 1 and nthread > 1:
        _run_concurrently(prepared, run_group, nthread)
    else:
        for group in prepared:
            run_group(group)
    return out  # type: ignore[return-value]


def _run_concurrently(groups: list, run_group: Any, nthread: int) -> None:
    """Run the C backend's scene groups ``max(nthread, 2)`` at a time, each on a thread pool of its own.

    Every group still runs its own chunks (its own controller, horizon and ``mujoco.rollout``
    calls), exactly as when the groups run one after the other: only the wall time changes. One
    group's Python (controller, scoring) then runs while the others' physics runs, and when one
    group is left it still has ``nthread`` threads.
    """
    import queue
    from concurrent.futures import ThreadPoolExecutor

    from mujoco import rollout

    width = min(len(groups), max(nthread, 2))
    free: queue.SimpleQueue = queue.SimpleQueue()
    pools = [rollout.Rollout(nthread=nthread) for _ in range(width)]
    for p in pools:
        free.put(p)

    def one(group):
        pool = free.get()
        try:
            run_group(group, pool)
        finally:
            free.put(pool)

    try:
        with ThreadPoolExecutor(max_workers=width) as ex:
            for f in [ex.submit(one, g) for g in groups]:
                f.result()
    finally:
        for p in pools:
            p.close()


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
    import jax.numpy as jnp

    from scoopjax.model import hand as hand_mod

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
