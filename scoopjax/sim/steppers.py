"""The two backends' chunk steppers: C MuJoCo (``mujoco.rollout``, threads) and MJX (jit/vmap/scan).

A stepper advances a batch of rollouts by one control period (``step``) or by the disturbance
phase's constant inputs (``disturb``) and returns the sensor rows; the closed loop that decides the
next chunk is ``scoopjax.sim.rollout``'s. The C stepper rolls out only the rollouts still running
and carries their full physics state between chunks; MJX keeps its compiled batch shape and
ignores finished rows. Per-model data (MjData, compiled MJX programs) are cached by model,
:data:`MODEL_CACHE_SIZE` models at most.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

import mujoco
import numpy as np

MODEL_CACHE_SIZE = 32
"""Models whose per-model data (sensor layouts, MjData, MJX programs) are kept; the oldest beyond
it are dropped (a long-running process that verifies many scenes would otherwise keep every model)."""


def remember(cache: dict, key: Any, value: Any) -> Any:
    """Insert ``value`` under ``key``, dropping the oldest entries beyond :data:`MODEL_CACHE_SIZE`.

    Returns:
      ``value``.

    Example:
      >>> c = {}
      >>> [remember(c, i, i * i) for i in range(MODEL_CACHE_SIZE + 2)][-1], len(c), min(c)
      (1089, 32, 2)
    """
    cache[key] = value
    while len(cache) > MODEL_CACHE_SIZE:
        cache.pop(next(iter(cache)), None)
    return value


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


def start_collisions(m: mujoco.MjModel, qpos0: np.ndarray) -> list[tuple[str, ...]]:
    """Per rollout, the penetrating geom pairs at the initial state that involve a hand geom.

    Args:
      m: the scene's model.
      qpos0: (B, nq) initial joint positions.

    Returns:
      B sorted tuples of ``"geom1/geom2"`` names (empty for a valid start).

    Example:
      >>> from scoopjax.sim import SimScene, build_model
      >>> m = build_model(SimScene.box())
      >>> q = m.qpos0.copy(); q[2] = -0.05  # the wrist's normal joint: the palm 5 cm into the table
      >>> [("table/palm" in pairs) for pairs in start_collisions(m, np.stack([m.qpos0, q]))]
      [False, True]
    """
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
                entry = remember(_DATAS, key, (m, [mujoco.MjData(m) for _ in range(max(nthread, 1))]))
            self.datas = entry[1]
        else:
            self.datas = [mujoco.MjData(m) for _ in range(max(nthread, 1))]
        self.nthread = nthread
        d = self.datas[0]
        B = qpos0.shape[0]
        self.state = np.empty((B, mujoco.mj_stateSize(m, self.spec)))
        self.sens0 = np.empty((B, m.nsensordata))
        hand_bodies = _hand_bodies(m)
        self.start_collisions = []  # the same forward pass as start_collisions, done once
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
    remember(_MJX_CACHE, key, (m, (f_init, f_chunk)))  # keep m alive so id(m) stays unique while cached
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
    remember(_MJX_CACHE, key, (m, f))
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



def chunk_stepper(backend: str, m: mujoco.MjModel, qpos0: np.ndarray, *, nthread: int = 1, pool: Any = None,
                  k: int = 10, guard: bool = True) -> Any:
    """The chunk stepper of ``backend`` for rollouts of ``m`` starting at ``qpos0``.

    Args:
      backend: ``"mujoco"`` (C MuJoCo) or ``"mjx"``.
      m: the scene's model.
      qpos0: (B, nq) initial joint positions.
      nthread: C backend threads.
      pool: C backend only: a ``mujoco.rollout.Rollout`` whose threads (and MjData of its own) to use.
      k: MJX only: steps per chunk (one control period), the compiled length.
      guard: MJX only: ``PhysicsConfig.mjx_capsule_guard`` (``scoopjax.sim.mjx_collision``).

    Returns:
      A stepper with ``sens0`` ((B, nsensordata) sensors of the initial state), ``step(idx, ctrl,
      want_qpos)`` and ``disturb(idx, ctrl, xfrc, nstep)``; the C one has ``start_collisions``
      (as :func:`start_collisions`), the MJX one ``compile_s`` (0 when its programs were cached).

    Example:
      >>> from scoopjax.sim import SimScene, build_model
      >>> m = build_model(SimScene.box())
      >>> st = chunk_stepper("mujoco", m, m.qpos0[None])
      >>> sens, qpos = st.step(np.array([0]), np.zeros((1, 10, m.nu)), True)
      >>> sens.shape == (1, 10, m.nsensordata), qpos.shape == (1, 10, m.nq)
      (True, True)
    """
    if backend == "mujoco":
        return _CChunks(m, qpos0, nthread, pool)
    if backend == "mjx":
        return _MjxChunks(m, qpos0, k, guard)
    raise ValueError(f"backend must be 'mujoco' or 'mjx', got {backend!r}")
