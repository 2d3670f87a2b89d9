"""Gradient refinement of GA plans on the smooth surrogate (optax Adam), kept only if the EXACT
fitness improves.

From k start points (the GA's best x and k − 1 jittered copies of it in the unit cube of the
bounds, or any k given starts) :func:`refine_x` runs ``steps`` Adam steps on
``−surrogate_fitness(lo + u (hi − lo), τ_t)`` with u projected back onto [0, 1]^5 by clipping and a
geometric temperature schedule τ_t from ``tau_start`` to ``tau_end``. After every step the exact
fitness of every iterate is evaluated; the best exact point seen (starts included) is returned,
so the result is never worse than the start under the exact model.

The GA's final population is not exposed by ``search.optimize`` (its ``SearchResult`` keeps only
the best), so the k − 1 other starts are jittered copies of the best; a caller with a population
passes its top k to :func:`refine_x` directly.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from scoopjax.model import surrogate
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.problem import Problem, as_problem
from scoopjax.model.results import Bounds, Plan, world_fields
from scoopjax.planning import core
from scoopjax.planning.core import settings
from scoopjax.types import Array, pytree_dataclass, replace


@dataclasses.dataclass(frozen=True)
class RefineConfig:
    """Static settings of the refinement (hashable; equal instances never recompile).

    Raises:
      ValueError: ``steps`` or ``k`` below 1.

    Example:
      >>> rc = RefineConfig(steps=10)
      >>> rc.steps, rc.k, rc.n_near, hash(rc) == hash(RefineConfig(steps=10))
      (10, 5, 64, True)
      >>> RefineConfig(k=0)
      Traceback (most recent call last):
      ...
      ValueError: steps and k must be at least 1
    """

    steps: int = 40
    """Adam steps per start."""
    k: int = 5
    """Start points refined in parallel (vmapped)."""
    n_near: int | None = 64
    """Points per finger seen by the surrogate's soft contacts (None: all; see surrogate)."""

    def __post_init__(self) -> None:
        if self.steps < 1 or self.k < 1:
            raise ValueError("steps and k must be at least 1")


@pytree_dataclass
class RefineParams:
    """Traced hyper-parameters of the refinement (changing them never recompiles).

    Example:
      >>> import jax.numpy as jnp
      >>> f = lambda v: jnp.asarray(v, jnp.float32)
      >>> p = RefineParams(learning_rate=f(0.05), tau_start=f(4e-3), tau_end=f(1e-3),
      ...                  gii_tau_start=f(1e-3), gii_tau_end=f(1e-4), jitter=f(0.0))
      >>> round(float(p.learning_rate), 6), float(p.jitter)  # jitter 0: k copies of the GA's x
      (0.05, 0.0)
    """

    learning_rate: Array
    """() Adam step size in the unit cube of the bounds."""
    tau_start: Array
    """() first length temperature (m)."""
    tau_end: Array
    """() last length temperature (m)."""
    gii_tau_start: Array
    """() first rank-gate temperature (GII units)."""
    gii_tau_end: Array
    """() last rank-gate temperature (GII units)."""
    jitter: Array
    """() standard deviation of the extra starts around the first one (unit cube)."""

    @staticmethod
    def default() -> "RefineParams":
        """lr 0.01, τ 2 mm → 0.2 mm, rank gate 1e-3 → 1e-4, jitter 0.02.

        Returns:
          The default :class:`RefineParams` (float32 scalars).

        Example:
          >>> p = RefineParams.default()
          >>> round(float(p.tau_start), 6), round(float(p.tau_end), 6), round(float(p.jitter), 6)
          (0.002, 0.0002, 0.02)
        """
        f = lambda v: jnp.asarray(v, jnp.float32)
        return RefineParams(
            learning_rate=f(0.01), tau_start=f(2e-3), tau_end=f(2e-4),
            gii_tau_start=f(1e-3), gii_tau_end=f(1e-4), jitter=f(0.02),
        )


@pytree_dataclass
class RefineResult:
    """Outcome of :func:`refine_x`.

    Example:
      >>> import jax.numpy as jnp
      >>> r = RefineResult(x=jnp.zeros(5), fitness=jnp.asarray(0.5), fitness_start=jnp.asarray(0.25),
      ...                  improved=jnp.asarray(True), history=jnp.array([0.25, 0.5]))
      >>> float(r.fitness - r.fitness_start), bool(r.improved), r.history.shape
      (0.25, True, (2,))
    """

    x: Array
    """(5,) best x under the exact fitness (the first start if nothing improved) (rad, m)."""
    fitness: Array
    """() its exact fitness."""
    fitness_start: Array
    """() exact fitness of the first start (the GA's plan)."""
    improved: Array
    """() bool: the exact fitness strictly improved."""
    history: Array
    """(steps + 1,) best exact fitness over all starts after each step (index 0: the starts)."""


def refine_x(
    key: Array,
    x_starts: Array,
    lo: Array,
    hi: Array,
    soft_fitness: Any,
    exact_fitness: Any,
    params: RefineParams,
    *,
    steps: int,
) -> RefineResult:
    """Refine k start points with Adam on a surrogate, keeping the best exact point seen.

    Args:
      key: PRNG key (used for nothing but kept for signature uniformity; the loop is deterministic).
      x_starts: (k, 5) start points in the bounds (rad, m); row 0 is the reference (the GA's plan).
      lo, hi: (5,) bounds.
      soft_fitness: ``(x (5,), Temperature) → ()`` smooth fitness to maximise.
      exact_fitness: ``(X (k, 5)) → (k,)`` exact fitness.
      params: :class:`RefineParams`.
      steps: static number of Adam steps.

    Returns:
      :class:`RefineResult`, never worse than ``x_starts[0]`` under ``exact_fitness``.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> soft = lambda x, t: -jnp.sum((x - 0.3) ** 2)
      >>> ex = lambda X: -jnp.sum((X - 0.3) ** 2, axis=1)
      >>> prm = replace(RefineParams.default(), learning_rate=jnp.asarray(0.05))
      >>> r = refine_x(jax.random.key(0), jnp.zeros((2, 5)), jnp.zeros(5), jnp.ones(5), soft, ex,
      ...              prm, steps=20)
      >>> bool(r.improved)
      True
    """
    del key
    span = hi - lo
    safe = jnp.where(span > 0, span, 1.0)
    u0 = jnp.clip((x_starts - lo) / safe, 0.0, 1.0)
    to_x = lambda u: lo + u * span
    opt = optax.adam(params.learning_rate)
    frac = jnp.arange(steps, dtype=jnp.float32) / max(steps - 1, 1)
    taus = surrogate.Temperature(
        length=params.tau_start * (params.tau_end / params.tau_start) ** frac,
        gii=params.gii_tau_start * (params.gii_tau_end / params.gii_tau_start) ** frac,
    )
    loss = lambda u, tau: -soft_fitness(to_x(u), tau)
    grad_all = jax.vmap(jax.grad(loss), in_axes=(0, None))

    f_start = exact_fitness(x_starts)
    f0 = f_start[0]

    def body(carry, tau):
        u, state, best_u, best_f = carry
        g = jnp.nan_to_num(grad_all(u, tau), nan=0.0, posinf=0.0, neginf=0.0)
        upd, state = opt.update(g, state, u)
        u = jnp.clip(optax.apply_updates(u, upd), 0.0, 1.0)
        f = exact_fitness(to_x(u))
        better = f > best_f
        best_u = jnp.where(better[:, None], u, best_u)
        best_f = jnp.where(better, f, best_f)
        return (u, state, best_u, best_f), jnp.max(best_f)

    init = (u0, opt.init(u0), u0, f_start)
    (_, _, best_u, best_f), hist = jax.lax.scan(body, init, taus)
    i = jnp.argmax(best_f)
    improved = best_f[i] > f0
    x = jnp.where(improved, to_x(best_u[i]), x_starts[0])
    fit = jnp.where(improved, best_f[i], f0)
    history = jnp.concatenate([jnp.max(f_start)[None], hist])
    return RefineResult(x=x, fitness=fit, fitness_start=f0, improved=improved, history=history)


def jitter_starts(key: Array, x0: Array, lo: Array, hi: Array, k: int, sigma: Array) -> Array:
    """(k, 5) starts: ``x0`` then k − 1 Gaussian jitters of it (σ in unit-cube lengths), clipped.

    Args:
      key: PRNG key of the jitter.
      x0: (5,) the reference start (rad, m), returned unchanged as row 0.
      lo, hi: (5,) bounds (rad, m); the jittered rows are clipped to them.
      k: number of starts (static).
      sigma: () standard deviation of the jitter, as a fraction of ``hi − lo``.

    Returns:
      (k, 5) start points (rad, m).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> x0 = jnp.array([0.0, 0.0, 0.0, 0.5, 1.0])
      >>> X = jitter_starts(jax.random.key(0), x0, jnp.zeros(5), jnp.ones(5), 3, jnp.asarray(0.1))
      >>> X.shape, X[0].tolist(), bool(jnp.all((X >= 0) & (X <= 1)))
      ((3, 5), [0.0, 0.0, 0.0, 0.5, 1.0], True)
    """
    span = hi - lo
    u0 = jnp.clip((x0 - lo) / jnp.where(span > 0, span, 1.0), 0.0, 1.0)
    noise = sigma * jax.random.normal(key, (k, x0.shape[0]), jnp.float32)
    u = jnp.clip(u0[None] + noise.at[0].set(0.0), 0.0, 1.0)
    return (lo + u * span).at[0].set(x0)


def refine_in_core(
    key: Array,
    x0: Array,
    problem: Problem,
    lo: Array,
    hi: Array,
    hand: HandParams,
    params: RefineParams,
    *,
    objective: str,
    rconfig: RefineConfig,
) -> RefineResult:
    """Refinement from inside a jitted planner core (``scoopjax.plan(..., refine=...)``).

    Args:
      key: PRNG key for the jittered starts.
      x0: (5,) the GA's best x (rad, m).
      problem: the prepared :class:`~scoopjax.model.problem.Problem` (cloud, footprint, obstacles in P).
      lo, hi: (5,) bounds; hand: the hand; params: :class:`RefineParams`.
      objective, rconfig: ``"fo1"``/``"fo2"``, :class:`RefineConfig` (static).

    Returns:
      :class:`RefineResult` (``x`` is ``x0`` unless the exact fitness improved).

    Example:
      Traced with ``jax.eval_shape``, not compiled (``refine`` shows a real run):

      >>> import jax, jax.numpy as jnp
      >>> from scoopjax.model import cloud as cloud_lib
      >>> from scoopjax.model.objective import Footprint
      >>> oc = cloud_lib.ObjectCloud(jnp.zeros((64, 3)), jnp.ones(64, bool), jnp.eye(3), jnp.zeros(3),
      ...                            jnp.zeros(3), jnp.asarray(0.03))
      >>> fp = Footprint(occupancy=jnp.ones((32, 32)), origin=jnp.array([-0.02, -0.02]),
      ...                cell=jnp.asarray(1e-3), closing_radius=jnp.asarray(2e-3))
      >>> problem = Problem(cloud=oc, footprint=fp, obstacles_plane=jnp.zeros((0, 4)),
      ...                   plane_normal=jnp.array([0.0, 0.0, 1.0]), config=ModelConfig(n_points=64, area_grid=32))
      >>> run = lambda key, x0: refine_in_core(
      ...     key, x0, problem, jnp.zeros(5), jnp.ones(5), HandParams(), RefineParams.default(),
      ...     objective="fo2", rconfig=RefineConfig(steps=3, k=2))
      >>> r = jax.eval_shape(run, jax.random.key(0), jnp.zeros(5))
      >>> r.x.shape, r.history.shape  # history: the starts, then one entry per step
      ((5,), (4,))
    """
    soft = core.fitness_soft(problem, hand, objective, rconfig.n_near)
    exact = lambda X: core.fitness_batch(problem, hand, objective)(X).fitness
    starts = jitter_starts(key, x0, lo, hi, rconfig.k, params.jitter)
    return refine_x(key, starts, lo, hi, soft, exact, params, steps=rconfig.steps)


def _refine_core(key, problem, lo, hi, hand, x0, plan, params, *, objective, rconfig):
    res = refine_in_core(key, x0, problem, lo, hi, hand, params, objective=objective, rconfig=rconfig)
    ev = core.fitness_one(problem, hand, objective)(res.x)
    extra = rconfig.k * (rconfig.steps + 1)
    new = replace(
        plan, x=res.x, evaluations=plan.evaluations + extra, **world_fields(ev, problem.T_world_plane, res.x, hand)
    )
    return new, res


_refine_jit = jax.jit(_refine_core, static_argnames=("objective", "rconfig"))


def refine(
    key: Array,
    plan: Plan,
    cloud: Any,
    plane_normal: Any = None,
    *,
    steps: int = 40,
    k: int = 5,
    objective: str = "fo2",
    hand: HandParams | None = None,
    bounds: Bounds | None = None,
    config: ModelConfig | None = None,
    params: RefineParams | None = None,
    n_near: int | None = 64,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
) -> tuple[Plan, RefineResult]:
    """Refine a GA plan with Adam on the smooth surrogate; keep it only if the exact fitness rises.

    Pass the same cloud, normal, objective, hand, bounds, config and obstacles as to ``plan``.
    One compiled call; a second call with equal shapes and static settings does not recompile.

    Args:
      key: PRNG key (jittered starts).
      plan: a :class:`~scoopjax.model.results.Plan` from ``scoopjax.plan`` (single, not batched).
      cloud: the ``scoopjax.Problem`` the plan was made for, or (M, 3) object points in the world
        frame (m).
      plane_normal: (3,) sliding-plane normal in the world, toward the object (with a cloud only).
      steps, k: Adam steps and start points (static).
      objective: ``"fo1"`` or ``"fo2"``.
      hand, bounds, config: as in ``plan`` (defaults ``HandParams()``, ``Bounds.default()``,
        ``ModelConfig()``).
      params: :class:`RefineParams` (default :meth:`RefineParams.default`).
      n_near: points per finger in the surrogate (static; None for all).
      plane_offset, reference_axis, obstacles: as in ``plan``.

    Returns:
      ``(plan, result)``: the refined :class:`Plan` (equal to the input unless ``result.improved``;
      ``evaluations`` counts the k·(steps + 1) exact evaluations added) and the
      :class:`RefineResult`.

    Example:
      >>> import jax, numpy as np, scoopjax
      >>> v = np.random.default_rng(0).normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball, cfg = 0.0375 * v + [0, 0, 0.0375], scoopjax.ModelConfig(n_points=256)
      >>> p = scoopjax.plan(ball, [0, 0, 1], config=cfg)
      >>> p2, r = refine(jax.random.key(1), p, ball, [0, 0, 1], steps=5, k=2, config=cfg)
      >>> bool(p2.fitness >= p.fitness)
      True
    """
    st = settings(objective, hand, config, None, bounds)
    params = RefineParams.default() if params is None else params
    if np.asarray(plan.x).shape != (5,):
        raise ValueError(f"refine takes a single plan (x of shape (5,)), got {np.asarray(plan.x).shape}")
    problem = as_problem(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis,
                         obstacles=obstacles, config=config)
    rconfig = RefineConfig(steps=steps, k=k, n_near=n_near)
    return _refine_jit(key, problem, st.bounds.lower, st.bounds.upper, st.hand, jnp.asarray(plan.x, jnp.float32), plan,
                       params, objective=st.objective, rconfig=rconfig)
