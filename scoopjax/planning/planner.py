"""Public jit boundaries: :func:`evaluate` (x → fitness and contacts), :func:`plan` and
:func:`plan_batch`, on a prepared :class:`~scoopjax.model.problem.Problem` or, as a one-line shortcut,
on a cloud and a plane normal.

Host-side validation happens before tracing (``Problem.build``, ``problem.settings``);
everything inside the jitted cores is pure JAX with static shapes. A second call with the same
point count and static config never recompiles. Refinement (``refine=``) and the robust fitness
(``objective="fo2_robust"``) are options of :func:`plan`, composed from ``scoopjax.planning.refine`` and
``scoopjax.planning.robust`` around the one search of ``scoopjax.planning.core``.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.problem import DEFAULT_HAND, Problem, as_problem, prepare, stack
from scoopjax.model.results import (
    Bounds,
    EvalResult,
    Plan,
    check_x,
    world_fields,
)
from scoopjax.planning import core, parallel
from scoopjax.planning import refine as refine_lib
from scoopjax.planning import robust as robust_lib
from scoopjax.planning.core import settings
from scoopjax.planning.search import SearchConfig
from scoopjax.types import Array

__all__ = ["evaluate", "plan", "plan_batch", "plan_core"]


@functools.partial(jax.jit, static_argnames=("objective",))
def _evaluate_jit(x, problem, hand, *, objective):
    def rows(X, problem, hand):
        ev = core.fitness_batch(problem, hand, objective)(X)
        return EvalResult(**jax.vmap(lambda e, xi: world_fields(e, problem.T_world_plane, xi, hand))(ev, X))

    return parallel.split_leading(rows, x.shape[0])(x, problem, hand)


_ON_DEVICES = "_scoopjax_on_devices"
"""Attribute under which :func:`_on_devices` keeps an object's copy on every device."""


def _on_devices(obj):
    """``obj`` (a frozen pytree dataclass) replicated on every device, made once per object and
    device set and kept on the object (not a field: pytrees, equality and copies ignore it), so
    repeated ``evaluate`` calls on one problem copy nothing."""
    devices = tuple(d.id for d in jax.devices())
    cached = vars(obj).get(_ON_DEVICES)
    if cached is not None and cached[0] == devices:
        return cached[1]
    copy = parallel.replicate(obj)
    object.__setattr__(obj, _ON_DEVICES, (devices, copy))
    return copy


def evaluate(
    x: Any,
    cloud: Any,
    plane_normal: Any = None,
    *,
    objective: str = "fo2",
    hand: HandParams | None = None,
    config: ModelConfig | None = None,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
) -> EvalResult:
    """Evaluate the grasp model at one decision vector or a batch of them.

    Args:
      x: (5,) or (P, 5) decision vectors [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      cloud: a prepared :class:`~scoopjax.model.problem.Problem` (the fast path: nothing is rebuilt),
        or (M, 3) object points in the world frame (m), prepared on every call.
      plane_normal: (3,) sliding-plane normal in the world, out of the surface toward the object
        (with a cloud only).
      objective: ``"fo1"`` (GII) or ``"fo2"`` (GII + A_scoop/A_tot).
      hand: hand dimensions (default ``HandParams()``).
      config, plane_offset, reference_axis, obstacles: with a cloud only, as in ``Problem.build``:
        static model configuration, plane offset c of n·p = c (m; default the lowest point),
        (3,) world axis fixing γ = 0, extra planes the fingers must not cross ((K, 4) rows [n, c]
        in the world, free side n·p ≥ c, or (normal, point) pairs).

    Returns:
      :class:`EvalResult` (leading axis P when ``x`` is a batch).

    Example:
      >>> import numpy as np
      >>> rng = np.random.default_rng(0)
      >>> v = rng.normal(size=(512, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball = 0.0375 * v + [0.0, 0.0, 0.0375]
      >>> problem = Problem.build(ball, [0, 0, 1])  # once; then evaluate as often as needed
      >>> r = evaluate([np.radians(-30), np.radians(30), 0.04, 0.0, 0.0], problem)  # d = 40 mm
      >>> bool(r.fitness > 0), r.contact_points.shape
      (True, (10, 3))
    """
    hand = DEFAULT_HAND if hand is None else hand
    objective, _ = core.obj_lib.parse_objective(objective)
    xs = check_x(x)
    single = xs.ndim == 1
    problem = as_problem(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis,
                          obstacles=obstacles, config=config)
    out = _evaluate_jit(jnp.atleast_2d(xs), _on_devices(problem), _on_devices(hand), objective=objective)
    if single:
        out = jax.tree_util.tree_map(lambda a: a[0], out)
    return out


# --------------------------------------------------------------------------------------------
# Planning
# --------------------------------------------------------------------------------------------


def _solve(key, problem: Problem, lo, hi, hand, refine_params=None, perturbation=None, *, search, objective,
           robust=None, refine=None, split_population=True, top_k=0, top_k_tolerance=0.02):
    """The planner core on a prepared problem: the search on the nominal or robust fitness, the
    optional refinement, and the plan (or its top-k candidates)."""
    span = hi - lo
    fit_one = core.fitness_one(problem, hand, objective)
    if robust is None:
        key_search = key
        population = lambda X: core.fitness_batch(problem, hand, objective)(X).fitness
    else:  # the same streams as robust.robust_plan: scenarios, search, held-out scenarios
        k_s, key_search, _ = jax.random.split(key, 3)
        scen = robust_lib.sample_scenarios(k_s, problem.cloud, perturbation, robust.n_samples, problem.config)
        population = robust_lib.population_fitness(scen, problem, hand, objective, robust)
    archive = max(8 * top_k, search.population_size) if top_k else 0
    res, x = core.search(key_search, population, lo, hi, search=search, split_population=split_population,
                         archive=archive)
    n_eval = res.evaluations
    if refine is not None:
        # fold_in leaves the GA's own random stream, hence refine=None plans, unchanged.
        x = refine_lib.refine_in_core(
            jax.random.fold_in(key, 1), x, problem, lo, hi, hand, refine_params, objective=objective, rconfig=refine,
        ).x
        n_eval = n_eval + refine.k * (refine.steps + 1)
    best = core.make_plan(problem, x, fit_one(x), hand, res, n_eval)
    if not top_k:
        return best
    # Ranked distinct candidates: the plan itself first, then the archive's best points (fitness
    # descending) that differ from every one already taken by more than the tolerance (a fraction
    # of each variable's range) in at least one variable.
    u_best = jnp.where(span > 0, (x - lo) / jnp.where(span > 0, span, 1.0), 0.0)
    chosen = jnp.broadcast_to(u_best, (top_k, 5))

    def take(i, c):
        chosen, count = c
        u, f = res.archive_u[i], res.archive_fitness[i]
        far = jnp.max(jnp.abs(chosen - u), axis=1) > top_k_tolerance
        distinct = jnp.all(far | (jnp.arange(top_k) >= count))
        accept = jnp.isfinite(f) & distinct & (count < top_k)
        slot = jnp.minimum(count, top_k - 1)
        chosen = chosen.at[slot].set(jnp.where(accept, u, chosen[slot]))
        return chosen, count + accept.astype(count.dtype)

    chosen, count = jax.lax.fori_loop(0, archive, take, (chosen, jnp.asarray(1, jnp.int32)))
    xs = lo + chosen * span
    cands = jax.vmap(lambda xi: core.make_plan(problem, xi, fit_one(xi), hand, res, n_eval))(xs)
    cands = jax.tree_util.tree_map(lambda c, b: c.at[0].set(b), cands, best)  # slot 0 is the plan, bit for bit
    return cands, count


_STATIC = ("search", "objective", "robust", "refine", "split_population", "top_k", "top_k_tolerance")
_plan_jit = jax.jit(_solve, static_argnames=_STATIC)


def plan_core(key, pts, mask, n, off, ref, obs, lo, hi, hand, refine_params=None, *, config, search, objective,
              refine=None, split_population=True, top_k=0, top_k_tolerance=0.02):
    """The traceable planner on validated host inputs, with the problem's preparation inside.

    For callers that vmap or export the whole planner (the experiments' batches, the co-design's
    designs × problems, the stored CLI program): :func:`scoopjax.model.problem.prepare` of the
    inputs, then the same search and plan assembly as :func:`plan`.

    Args:
      key: PRNG key of the search.
      pts, mask, n, off, ref, obs: the outputs of :func:`scoopjax.model.problem.host_inputs`
        (points (N, 3) world, m; mask (N,); plane normal (3,); plane offset (m); reference axis
        (3,); obstacle rows (K, 4)).
      lo, hi: (5,) bounds of x (rad, rad, m, rad, rad).
      hand: :class:`~scoopjax.model.hand.HandParams` (traced: designs may be data).
      refine_params: the refinement's traced parameters (with ``refine`` only).
      config, search, objective, refine, split_population, top_k, top_k_tolerance: static
        settings, as in :func:`plan`.

    Returns:
      The :class:`~scoopjax.model.results.Plan` (or the top-k candidates with ``top_k``).

    Example:
      >>> import jax, numpy as np
      >>> from scoopjax.model.config import ModelConfig
      >>> from scoopjax.model.hand import HandParams
      >>> from scoopjax.model.problem import host_inputs
      >>> from scoopjax.model.results import Bounds
      >>> from scoopjax.planning.search import SearchConfig
      >>> cfg, b = ModelConfig(n_points=64), Bounds.default()
      >>> args = host_inputs(np.random.default_rng(0).normal(size=(100, 3)) * 0.02 + [0, 0, 0.03], [0, 0, 1], config=cfg)
      >>> run = lambda k: plan_core(k, *args, b.lower, b.upper, HandParams(), config=cfg, search=SearchConfig(),
      ...                           objective="fo2")
      >>> jax.eval_shape(run, jax.random.key(0)).x.shape  # shapes only, nothing compiled
      (5,)
    """
    problem = prepare(pts, mask, n, off, ref, obs, config=config)
    return _solve(key, problem, lo, hi, hand, refine_params, search=search, objective=objective, refine=refine,
                  split_population=split_population, top_k=top_k, top_k_tolerance=top_k_tolerance)


def _plan_batch_core(keys, problems, lo, hi, hand, *, search, objective, batch_size, hand_batched=False):
    # The problems are split over the devices; on each, lax.map runs them one after the other, or
    # vmaps chunks of ``batch_size`` problems, all inside this one compiled call. With
    # ``hand_batched`` the hand's leaves carry a leading axis B too (one design per problem) and
    # are mapped with the problems.
    B = keys.shape[0]
    local = B // parallel.device_count() if B % parallel.device_count() == 0 else B
    chunk = min(batch_size, local)
    if chunk > 1:  # vmapped problems: evaluate_batch's switches would run every branch
        problems = dataclasses.replace(problems, config=dataclasses.replace(problems.config, slab_tiers=(),
                                                                            area_tiers=()))

    def one(args):
        k, pr = args[:2]
        h = args[2] if hand_batched else hand
        return _solve(k, pr, lo, hi, h, search=search, objective=objective, split_population=False)

    if chunk > 1:
        run = lambda args: jax.lax.map(one, args, batch_size=chunk)
    else:  # no batch_size: lax.map would vmap chunks of one, and batch the switches all the same
        run = lambda args: jax.lax.map(one, args)
    return parallel.split_leading(run, B)((keys, problems) + ((hand,) if hand_batched else ()))


_plan_batch_jit = jax.jit(_plan_batch_core, static_argnames=("search", "objective", "batch_size", "hand_batched"))


def _default_key(key):
    return jax.random.key(0) if key is None else key


def _refine_option(refine):
    """The static :class:`~scoopjax.planning.refine.RefineConfig` of ``plan(refine=...)`` (None: off)."""
    if refine is None or refine is False:
        return None
    rconfig = refine_lib.RefineConfig() if refine is True else refine
    if not isinstance(rconfig, refine_lib.RefineConfig):
        raise ValueError(f"refine must be None, True or a RefineConfig, got {refine!r}")
    return rconfig


def plan(
    cloud: Any,
    plane_normal: Any = None,
    *,
    key: Array | None = None,
    objective: str = "fo2",
    hand: HandParams | None = None,
    bounds: Bounds | None = None,
    config: ModelConfig | None = None,
    search: SearchConfig | None = None,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
    refine: Any = None,
    robust: Any = None,
    perturbation: Any = None,
    top_k: int | None = None,
    top_k_tolerance: float = 0.02,
    split_population: bool = True,
) -> Plan:
    """Plan the SSG's pre-grasp configuration for a problem: an object cloud and a sliding plane.

    Runs the paper's genetic algorithm (or another evosax algorithm, ``search.algorithm``) on
    fo1 or fo2 inside one compiled call; the same key gives the same plan, bit for bit, and a
    second call with the same point count and static configs does not recompile.

    Args:
      cloud: a prepared :class:`~scoopjax.model.problem.Problem`, or (M, 3) object points in the world
        frame (m), the one-line shortcut for ``plan(Problem.build(cloud, plane_normal, ...))``.
      plane_normal: (3,) normal of the surface the scoop slides on (table, wall, another object's
        face…), pointing out of it toward the object (with a cloud only).
      key: PRNG key (default ``jax.random.key(0)``).
      objective: ``"fo2"`` (GII + A_scoop/A_tot, the paper's) or ``"fo1"`` (GII); ``"fo2_robust"``
        or ``"fo1_robust"`` maximise the mean (or lower quantile) over sampled perturbations
        instead (``scoopjax.planning.robust``; the same x as ``robust.robust_plan``, whose report it skips).
      hand: hand dimensions (default ``HandParams()``).
      bounds: bounds of x (default ``Bounds.default()``; narrow γ to the arm's reach, d near a
        second wall).
      config, plane_offset, reference_axis, obstacles: with a cloud only, as in
        ``Problem.build``: static model configuration; offset c of the plane n·p = c (m, default
        the lowest cloud point along n); (3,) world axis fixing γ = 0 (e.g. toward the robot
        base); extra planes the fingers must not cross ((K, 4) rows [n, c], free n·p ≥ c, or
        (normal, point) pairs), e.g. a wall next to the object or a box's walls.
      search: static search configuration (population 50, ≤ 10 generations by default).
      refine: opt-in gradient refinement of the search's best x on the smooth surrogate
        (``scoopjax.planning.refine``): ``True`` for ``RefineConfig()``, or a ``RefineConfig``. The result
        is kept only where the exact fitness improved; it compiles once more per config.
      robust, perturbation: with a robust objective, the ``robust.RobustConfig`` (default
        ``RobustConfig()``) and ``robust.Perturbation`` (default ``Perturbation.default()``).
      top_k: K ≥ 1 to get up to K ranked, distinct candidates instead of one plan: a batched
        :class:`Plan` (leading axis K' ≤ K, fewer when the search saw fewer distinct points)
        whose first entry is the plan ``top_k=None`` returns, bit for bit, followed by the best
        other points the search evaluated, fitness descending. Compiles once more per K.
      top_k_tolerance: two candidates are distinct when at least one variable differs by more
        than this fraction of its bound range (static; default 2 %).
      split_population: split each generation over the JAX devices (a no-op on one device);
        False gives results that do not depend on the device count.

    Returns:
      The :class:`Plan` (or the (K',) batch of candidates with ``top_k``). Check
      :attr:`Plan.grasp_found` before executing it.

    Example:
      >>> import numpy as np
      >>> rng = np.random.default_rng(0)
      >>> v = rng.normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> p = plan(0.0375 * v + [0, 0, 0.0375], [0, 0, 1], config=ModelConfig(n_points=256))
      >>> bool(p.fitness > 0.2), p.x.shape, bool(p.grasp_found)
      (True, (5,), True)
    """
    s = settings(objective, hand, config, search, bounds, allow_robust=True)
    if top_k is not None and not (isinstance(top_k, (int, np.integer)) and not isinstance(top_k, bool) and top_k >= 1):
        raise ValueError(f"top_k must be a positive integer or None, got {top_k!r}")
    if not (0.0 <= float(top_k_tolerance) < 1.0):
        raise ValueError(f"top_k_tolerance must be in [0, 1) (a fraction of each bound range), got {top_k_tolerance!r}")
    rconfig = _refine_option(refine)
    rparams = None if rconfig is None else refine_lib.RefineParams.default()
    robust_cfg, pert = None, None
    if s.robust:
        robust_cfg = robust_lib.RobustConfig() if robust is None else robust
        if not isinstance(robust_cfg, robust_lib.RobustConfig):
            raise ValueError(f"robust must be None or a scoopjax.planning.robust.RobustConfig, got {robust!r}")
        pert = robust_lib.Perturbation.default() if perturbation is None else perturbation
    elif robust is not None or perturbation is not None:
        raise ValueError(f"robust and perturbation need a robust objective ('fo2_robust' or 'fo1_robust'), "
                         f"got objective={objective!r}")
    key = _default_key(key)
    plain = rconfig is None and top_k is None and robust_cfg is None and split_population
    if plain and not isinstance(cloud, Problem):  # the command line's trace-free path (scoopjax.cache)
        out = _plan_aot(key, cloud, plane_normal, plane_offset, reference_axis, obstacles, s)
        if out is not None:
            return out
    problem = as_problem(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis,
                          obstacles=obstacles, config=config)
    extra = {} if top_k is None else dict(top_k=int(top_k), top_k_tolerance=float(top_k_tolerance))
    if robust_cfg is not None:
        extra["robust"] = robust_cfg
    if not split_population:
        extra["split_population"] = False
    out = _plan_jit(key, problem, s.bounds.lower, s.bounds.upper, s.hand, rparams, pert,
                    search=s.search, objective=s.objective, refine=rconfig, **extra)
    if top_k is None:
        return out
    cands, count = out
    return jax.tree_util.tree_map(lambda v: v[: int(count)], cands)


def _plan_aot(key, cloud, plane_normal, plane_offset, reference_axis, obstacles, s):
    """:func:`plan`'s core through ``scoopjax.cache.aot_call`` (None when the cache is off), with
    the problem's preparation inside the stored program."""
    from scoopjax import cache
    from scoopjax.model.problem import host_inputs

    if not cache.aot_enabled():
        return None
    pts, mask, n, off, ref, obs = host_inputs(cloud, plane_normal, plane_offset=plane_offset,
                                              reference_axis=reference_axis, obstacles=obstacles, config=s.config)
    impl = jax.random.key_impl(key)
    config, search, objective = s.config, s.search, s.objective

    def fn(kd, pts, mask, n, off, ref, obs, lo, hi, hand):
        return plan_core(jax.random.wrap_key_data(kd, impl=impl), pts, mask, n, off, ref, obs, lo, hi, hand,
                          config=config, search=search, objective=objective)

    treedef = jax.tree_util.tree_structure(Plan(**{f.name: 0 for f in dataclasses.fields(Plan)}))
    args = (jax.random.key_data(key), pts, mask, n, off, ref, obs, s.bounds.lower, s.bounds.upper, s.hand)
    return cache.aot_call("plan", fn, args, repr((str(impl), config, search, objective)), treedef)


def plan_batch(
    clouds: Any,
    plane_normals: Any = None,
    *,
    key: Array | None = None,
    keys: Array | None = None,
    objective: str = "fo2",
    hand: HandParams | None = None,
    bounds: Bounds | None = None,
    config: ModelConfig | None = None,
    search: SearchConfig | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
    batch_size: int | None = None,
) -> Plan:
    """Plan many problems in one compiled call (datasets, seeds, benchmarks).

    Args:
      clouds: a sequence of B prepared :class:`~scoopjax.model.problem.Problem` (same config, point and
        obstacle counts), or of B clouds ((M_b, 3) each, m, world frame), each prepared with
        ``Problem.build`` (resampled to ``config.n_points`` points; plane offsets are the lowest
        point of each cloud).
      plane_normals: with clouds only: (3,) for all, or (B, 3).
      key: one PRNG key for the batch, as :func:`plan`'s: problem i gets
        ``jax.random.split(key, B)[i]`` (default ``jax.random.key(0)``).
      keys: instead of ``key``, (B,) PRNG keys, one per problem: pass the same problem B times
        with different keys to get B seeds.
      objective, hand, bounds, search: as in :func:`plan` (shared by all problems). ``hand`` may
        also be a batch of B designs, one per problem: a :class:`HandParams` whose traced leaves
        all have shape (B,) (e.g. ``jax.tree.map(lambda *v: jnp.stack(v), *designs)``; the
        static phalanx count and flexion limit are shared). Other design values of the same
        shapes reuse the compiled program.
      config, reference_axis, obstacles: with clouds only, as in ``Problem.build`` (shared).
      batch_size: problems vmapped together; chunks run one after the other inside the compiled
        call (``jax.lax.map``). Default: 1 on CPU, where a wide vmap is memory-bound (55 plans:
        8 s with 1, 11 s all at once on the 2-core CI machine), all of them on accelerators.

    Returns:
      A :class:`Plan` whose arrays have a leading axis B.

    Example:
      >>> import numpy as np
      >>> rng = np.random.default_rng(0)
      >>> v = rng.normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball = 0.0375 * v + [0, 0, 0.0375]
      >>> import jax  # eval_shape: shapes only, without the ~10 s compile (bounds made outside)
      >>> b, cfg = Bounds.default(), ModelConfig(n_points=256)
      >>> ps = jax.eval_shape(lambda: plan_batch([ball, ball], [0, 0, 1], bounds=b, config=cfg))
      >>> ps.x.shape, ps.contact_points.shape
      ((2, 5), (2, 10, 3))
    """
    s = settings(objective, hand, config, search, bounds)
    hand = s.hand
    clouds = list(clouds)
    if not clouds:
        raise ValueError("plan_batch needs at least one cloud")
    B = len(clouds)
    if all(isinstance(c, Problem) for c in clouds):
        given = [k for k, v in (("plane_normals", plane_normals), ("config", config),
                                ("reference_axis", reference_axis), ("obstacles", obstacles)) if v is not None]
        if given:
            raise ValueError(f"plan_batch got Problems, which hold their planes, obstacles and config: leave out "
                             f"{', '.join(given)}")
        problems = clouds
    else:
        if plane_normals is None:
            raise ValueError("give plane_normals with clouds (or pass scoopjax.Problem objects)")
        normals = np.asarray(plane_normals, np.float32)
        normals = np.broadcast_to(normals, (B, 3)) if normals.ndim == 1 else normals
        if normals.shape != (B, 3):
            raise ValueError(f"plane_normals must be (3,) or ({B}, 3), got {normals.shape}")
        problems = []
        for i, (c, nrm) in enumerate(zip(clouds, normals, strict=True)):
            if isinstance(c, Problem):
                raise ValueError(f"cloud {i} is a Problem among clouds: pass all clouds or all Problems")
            try:
                problems.append(Problem.build(c, nrm, reference_axis=reference_axis, obstacles=obstacles,
                                              config=s.config))
            except ValueError as e:
                raise ValueError(f"cloud {i}: {e}") from None
    if key is not None and keys is not None:
        raise ValueError("give plan_batch either key (one for the batch) or keys (one per problem), not both")
    keys = jax.random.split(jax.random.key(0) if key is None else key, B) if keys is None else keys
    hand_shapes = {jnp.shape(v) for v in jax.tree_util.tree_leaves(hand)}
    hand_batched = hand_shapes != {()}
    if hand_batched and hand_shapes != {(B,)}:
        raise ValueError(f"hand: every traced HandParams leaf must be a scalar (one design for all) or have shape "
                         f"({B},) (one design per cloud), got shapes {sorted(hand_shapes)}")
    if batch_size is None:
        batch_size = 1 if jax.default_backend() == "cpu" else B
    if not (isinstance(batch_size, int) and batch_size >= 1):
        raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    # Pad to a multiple of the device count with copies of the last problem, dropped afterwards.
    pad = (-B) % parallel.device_count()
    stacked = stack(problems + [problems[-1]] * pad)
    keys = jnp.concatenate([keys, jnp.repeat(keys[-1:], pad, axis=0)]) if pad else keys
    if hand_batched:
        hand = jax.tree.map(lambda v: jnp.asarray(v, jnp.float32), hand)
        if pad:
            hand = jax.tree.map(lambda v: jnp.concatenate([v, jnp.repeat(v[-1:], pad)]), hand)
    out = _plan_batch_jit(
        keys, stacked, s.bounds.lower, s.bounds.upper, hand, search=s.search, objective=s.objective,
        batch_size=min(batch_size, B), **({"hand_batched": True} if hand_batched else {}),
    )
    return jax.tree.map(lambda a: a[:B], out) if pad else out
