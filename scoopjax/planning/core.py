"""The traced pieces every planner entry point composes: the fitness of a prepared
:class:`~scoopjax.model.problem.Problem`, the GA search over the unit box, and the :class:`Plan` it
becomes.

``scoopjax.plan``, ``scoopjax.plan_batch`` and ``scoopjax.planning.robust.robust_plan`` differ only in
the population fitness they hand to :func:`search` and in what they report; none re-implements
the search or the assembly of a plan. :func:`settings` is the one place where their optional
settings get their defaults and are checked.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

from scoopjax.model import objective as obj_lib
from scoopjax.model import surrogate
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.problem import DEFAULT_CONFIG, DEFAULT_HAND, Problem
from scoopjax.model.results import Bounds, Plan, check_bounds, world_fields
from scoopjax.planning import parallel
from scoopjax.planning import search as search_lib
from scoopjax.planning.search import SearchConfig, SearchResult
from scoopjax.types import Array


def fitness_one(problem: Problem, hand: HandParams, objective: str) -> Callable[[Array], obj_lib.Evaluation]:
    """x (5,) → the exact model's :class:`~scoopjax.model.objective.Evaluation` on ``problem``.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> box = np.random.default_rng(0).uniform(-0.03, 0.03, (100, 3)) + [0, 0, 0.03]
      >>> pr = Problem.build(box, [0, 0, 1], config=ModelConfig(n_points=64, area_grid=32))
      >>> ev = jax.eval_shape(fitness_one(pr, DEFAULT_HAND, "fo2"), jnp.zeros(5))  # shapes only
      >>> ev.fitness.shape, ev.closure.q.shape
      ((), (2, 4))
    """
    oc = problem.cloud
    return lambda x: obj_lib.evaluate_one(x, oc.points_plane, oc.mask, oc.center_plane, oc.radius, problem.footprint,
                                          hand, problem.config, objective, problem.obstacles_plane)


def fitness_batch(problem: Problem, hand: HandParams, objective: str) -> Callable[[Array], obj_lib.Evaluation]:
    """X (P, 5) → the exact model's evaluations on ``problem`` (``objective.evaluate_batch``).

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> v = np.random.default_rng(0).normal(size=(100, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> ev = jax.eval_shape(lambda: fitness_batch(Problem.build(ball, [0, 0, 1], config=cfg), DEFAULT_HAND,
      ...                                           "fo1")(jnp.zeros((3, 5))))  # shapes only
      >>> ev.fitness.shape
      (3,)
    """
    oc = problem.cloud
    return lambda X: obj_lib.evaluate_batch(X, oc.points_plane, oc.mask, oc.center_plane, oc.radius,
                                            problem.footprint, hand, problem.config, objective,
                                            problem.obstacles_plane)


def fitness_soft(problem: Problem, hand: HandParams, objective: str,
                 n_near: int | None = 64) -> Callable[[Array, Array], Array]:
    """(x (5,), τ) → the smooth surrogate's fitness on ``problem`` (``surrogate.surrogate_one``).

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> from scoopjax.model import surrogate
      >>> box = np.random.default_rng(0).uniform(-0.03, 0.03, (100, 3)) + [0, 0, 0.03]
      >>> pr = Problem.build(box, [0, 0, 1], config=ModelConfig(n_points=64, area_grid=32))
      >>> f = fitness_soft(pr, DEFAULT_HAND, "fo2", n_near=16)
      >>> jax.eval_shape(f, jnp.zeros(5), surrogate.temperature()).shape  # shapes only
      ()
    """
    oc = problem.cloud
    args = (oc.points_plane, oc.mask, oc.center_plane, oc.radius, problem.footprint, hand, problem.config)
    return lambda x, tau: surrogate.surrogate_one(x, *args, tau, objective, problem.obstacles_plane,
                                                  n_near=n_near).fitness


def search(key: Array, population_fitness: Callable[[Array], Array], lo: Array, hi: Array, *,
           search: SearchConfig, split_population: bool = True, archive: int = 0) -> tuple[SearchResult, Array]:
    """Maximise a population fitness over the box [lo, hi] with the configured algorithm.

    Args:
      key: PRNG key of the search.
      population_fitness: X (P, 5) → (P,) fitness, X in SI units.
      lo, hi: (5,) bounds of x (rad, rad, m, rad, rad).
      search: static search configuration.
      split_population: split each generation's rows over the JAX devices.
      archive: size of the archive of best points (0: none; see ``search.optimize``).

    Returns:
      ``(result, x)``: the :class:`~scoopjax.planning.search.SearchResult` and the best x (5,) in SI units.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> lo, hi = jnp.zeros(5), jnp.ones(5)
      >>> res, x = search(jax.random.key(0), lambda X: -jnp.sum((X - 0.5) ** 2, axis=1), lo, hi,
      ...                 search=SearchConfig(population_size=8, max_generations=3), split_population=False)
      >>> x.shape, bool(jnp.all((x >= lo) & (x <= hi)))
      ((5,), True)
    """
    span = hi - lo

    def fitness_fn(u):
        f = lambda U: population_fitness(lo + U * span)
        # The population's rows are independent: split them over the devices (one generation's
        # fitness is one call either way).
        return parallel.split_leading(f, u.shape[0])(u) if split_population else f(u)

    res = search_lib.optimize(key, fitness_fn, 5, search, archive_size=archive)
    return res, lo + res.best_u * span


def make_plan(problem: Problem, x: Array, ev: obj_lib.Evaluation, hand: HandParams, res: SearchResult,
              evaluations: Array) -> Plan:
    """The :class:`Plan` at x: the model's evaluation ``ev`` in the world and the search's record.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> v = np.random.default_rng(0).normal(size=(100, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> def one():
      ...     pr = Problem.build(ball, [0, 0, 1], config=cfg)
      ...     res, x = search(jax.random.key(0), lambda X: fitness_batch(pr, DEFAULT_HAND, "fo2")(X).fitness,
      ...                     jnp.zeros(5), jnp.full(5, 0.1), search=SearchConfig(population_size=8))
      ...     return make_plan(pr, x, fitness_one(pr, DEFAULT_HAND, "fo2")(x), DEFAULT_HAND, res, res.evaluations)
      >>> p = jax.eval_shape(one)  # shapes only
      >>> p.x.shape, p.T_world_hand.shape
      ((5,), (4, 4))
    """
    return Plan(
        x=x,
        **world_fields(ev, problem.T_world_plane, x, hand),
        plane_normal=problem.plane_normal,
        object_center=problem.object_center,
        generations=res.generations,
        evaluations=evaluations,
        history=res.history,
    )


class Settings(NamedTuple):
    """The optional settings of a planning call, validated and defaulted (:func:`settings`).

    Example:
      >>> settings().search.population_size, settings("fo1").objective
      (50, 'fo1')
    """

    objective: str
    """``"fo1"`` or ``"fo2"`` (the base objective; a robust one is flagged by ``robust``)."""
    robust: bool
    """The objective asked for the robust fitness (``"fo1_robust"`` / ``"fo2_robust"``)."""
    hand: HandParams
    """The hand."""
    config: ModelConfig
    """The static model configuration."""
    search: SearchConfig
    """The static search configuration."""
    bounds: Bounds
    """The checked bounds of x."""


def settings(objective: str = "fo2", hand: HandParams | None = None, config: ModelConfig | None = None,
             search: SearchConfig | None = None, bounds: Bounds | None = None, *,
             allow_robust: bool = False) -> Settings:
    """Defaults for the optional settings of ``plan``, ``plan_batch``, ``robust_plan``, ``refine``.

    Args:
      objective: ``"fo1"``, ``"fo2"`` or, with ``allow_robust``, ``"fo1_robust"``/``"fo2_robust"``.
      hand, config, search, bounds: None for ``HandParams()``, ``ModelConfig()``,
        ``SearchConfig()``, ``Bounds.default()``.
      allow_robust: accept the robust objectives.

    Returns:
      The :class:`Settings`, with the bounds checked (``results.check_bounds``).

    Raises:
      ValueError: an unknown objective or bad bounds.

    Example:
      >>> s = settings("fo2_robust", allow_robust=True)
      >>> s.objective, s.robust, s.config.n_points
      ('fo2', True, 1024)
    """
    base, robust = obj_lib.parse_objective(objective, allow_robust=allow_robust)
    return Settings(
        objective=base,
        robust=robust,
        hand=DEFAULT_HAND if hand is None else hand,
        config=DEFAULT_CONFIG if config is None else config,
        search=SearchConfig() if search is None else search,
        bounds=check_bounds(Bounds.default() if bounds is None else bounds),
    )

