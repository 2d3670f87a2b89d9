"""The paper's genetic algorithm as an evosax algorithm, and the compiled generation loop.

The paper solved Eq. (2) with MATLAB's ``ga`` (population 50, tournament selection, scattered
crossover, adaptive feasible mutation, stop when the average relative change of the best fitness
falls below δ = 0.05). :class:`scoopjax.planning.paper_ga.PaperGA` re-implements those operators on evosax's
population-based interface (``init / ask / tell``, minimisation), so evosax's own CMA_ES,
DifferentialEvolution, PSO and SimpleGA run through the same driver, :func:`optimize`.

Every algorithm works in the unit cube ``u ∈ [0, 1]^D``; the caller maps ``u`` to its bounds. The
paper GA keeps every child inside the cube by construction; for evosax's algorithms the driver
clips proposals to the cube before they are evaluated and told.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from scoopjax.types import Array, pytree_dataclass

ALGORITHMS = ("ga", "cma_es", "de", "pso", "simple_ga")
"""Names accepted by :class:`SearchConfig.algorithm`."""


@dataclasses.dataclass(frozen=True)
class SearchConfig:
    """Static settings of the search (hashable; changing one recompiles, equal ones do not).

    The first six fields apply to every algorithm (population, generations and the stall test of
    :func:`optimize`); the ones after ``tolerance`` are the paper GA's own operators
    (:class:`~scoopjax.planning.paper_ga.PaperGA`: elitism, tournament selection, scattered
    crossover, adaptive feasible mutation; docs/ga.md) and are ignored by evosax's algorithms.
    The defaults are MATLAB ``ga``'s, which the paper used.

    Raises:
      ValueError: an unknown ``algorithm``, ``population_size`` below 4, ``stall_window`` outside
        [1, max_generations], ``min_generations`` above ``max_generations``, a negative
        ``tolerance``, or a GA operator setting outside its range (named in the message).

    Example:
      >>> cfg = SearchConfig(population_size=16)
      >>> cfg.algorithm, cfg.max_generations, cfg == SearchConfig(population_size=16)
      ('ga', 10, True)
      >>> SearchConfig(algorithm="nelder_mead")
      Traceback (most recent call last):
      ...
      ValueError: algorithm must be one of ('ga', 'cma_es', 'de', 'pso', 'simple_ga'), got 'nelder_mead'
      >>> SearchConfig(tournament_size=2, mutation_scale=0.25).tournament_size  # the GA's own operators
      2
      >>> SearchConfig(crossover_fraction=1.5)
      Traceback (most recent call last):
      ...
      ValueError: crossover_fraction must be in [0, 1] (the fraction of non-elite children made by crossover), got 1.5
    """

    algorithm: str = "ga"
    """``"ga"`` (the paper's), ``"cma_es"``, ``"de"``, ``"pso"`` or ``"simple_ga"`` (evosax)."""
    population_size: int = 50
    """Individuals per generation (the paper: 50)."""
    max_generations: int = 10
    """Hard cap on generations after the initial population (the paper: ≤ 10 observed)."""
    min_generations: int = 3
    """Generations always run before the stall test may stop the search."""
    stall_window: int = 3
    """W of the stall test (see :func:`optimize`)."""
    tolerance: float = 0.05
    """δ of the stall test (the paper: 0.05): the search stops when the best fitness changed by less
    than this, relative and per generation, over the last ``stall_window`` generations."""
    elite_count: int | None = None
    """GA: best individuals copied unchanged into the next generation (None: MATLAB's default,
    5 % of ``population_size`` rounded up, i.e. 3 of 50)."""
    tournament_size: int = 4
    """GA: individuals drawn (with replacement) per parent tournament (MATLAB's default 4)."""
    crossover_fraction: float = 0.8
    """GA: fraction of the non-elite children made by scattered crossover; the rest are mutants
    (MATLAB's default 0.8)."""
    mutation_scale: float = 0.5
    """GA: initial step scale of the adaptive feasible mutation, in unit-cube lengths (a mutant
    moves up to this far along a random direction, shortened to stay in the bounds)."""
    mutation_grow: float = 2.0
    """GA: factor on the step scale after a generation that improved the best fitness (≥ 1)."""
    mutation_shrink: float = 0.5
    """GA: factor on the step scale after a generation that did not (in (0, 1])."""
    mutation_min: float = 1e-4
    """GA: smallest step scale (unit-cube lengths; the largest is 1)."""

    @classmethod
    def thorough(cls, algorithm: str = "ga") -> "SearchConfig":
        """A 4× larger search than the paper's: population 200, all 10 generations (no stall stop).

        ``benchmarks/results/search_quality.md`` measures it on Table I's 55 fo2 problems against a
        strong optimum (the best of 2 × 20 000 evaluations per cloud): the default (the paper's GA,
        ≤ 550 evaluations, most runs stopped by the stall test at generation 3) reaches 0.889 of it
        with today's hand (0.911 with ``HandParams.identified()``), this one 0.977 (0.982), for
        about 4× the planning time.

        Args:
          algorithm: one of :data:`ALGORITHMS`.

        Returns:
          The configuration.

        Example:
          >>> c = SearchConfig.thorough()
          >>> c.population_size, c.max_generations, c.min_generations, c == SearchConfig.thorough()
          (200, 10, 10, True)
        """
        return cls(algorithm=algorithm, population_size=200, max_generations=10, min_generations=10)

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {self.algorithm!r}")
        if self.population_size < 4:
            raise ValueError("population_size must be at least 4")
        if not (1 <= self.stall_window <= self.max_generations):
            raise ValueError("stall_window must be in [1, max_generations]")
        if self.min_generations > self.max_generations:
            raise ValueError("min_generations must not exceed max_generations")
        if self.tolerance < 0:
            raise ValueError("tolerance must be non-negative")
        if self.elite_count is not None and not (0 <= self.elite_count < self.population_size):
            raise ValueError(f"elite_count must be in [0, population_size) or None, got {self.elite_count!r}")
        if self.tournament_size < 1:
            raise ValueError(f"tournament_size must be at least 1, got {self.tournament_size!r}")
        if not 0.0 <= self.crossover_fraction <= 1.0:
            raise ValueError(f"crossover_fraction must be in [0, 1] (the fraction of non-elite children made by "
                             f"crossover), got {self.crossover_fraction!r}")
        if not (0.0 < self.mutation_min <= self.mutation_scale <= 1.0):
            raise ValueError(f"mutation scales must satisfy 0 < mutation_min <= mutation_scale <= 1 (unit-cube "
                             f"lengths), got {self.mutation_min!r} and {self.mutation_scale!r}")
        if not (self.mutation_grow >= 1.0 and 0.0 < self.mutation_shrink <= 1.0):
            raise ValueError(f"mutation_grow must be >= 1 and mutation_shrink in (0, 1], got {self.mutation_grow!r} "
                             f"and {self.mutation_shrink!r}")


@functools.lru_cache(maxsize=32)
def make_algorithm(config: SearchConfig, num_dims: int):
    """The evosax algorithm object for ``config`` (cached: a new object would recompile).

    Args:
      config: static search settings (``algorithm`` and ``population_size`` are used).
      num_dims: D, the dimension of the unit cube searched.

    Returns:
      :class:`PaperGA` for ``"ga"`` (with the config's GA operator settings), else evosax's
      CMA_ES, DifferentialEvolution, PSO or SimpleGA; the same object for equal arguments.

    Example:
      >>> cfg = SearchConfig(population_size=8)
      >>> algo = make_algorithm(cfg, 5)
      >>> type(algo).__name__, algo.population_size, algo is make_algorithm(SearchConfig(population_size=8), 5)
      ('PaperGA', 8, True)
    """
    from evosax.algorithms import CMA_ES, PSO, DifferentialEvolution, SimpleGA  # evosax loads here, not on import

    from scoopjax.planning.paper_ga import PaperGA

    sol = jnp.zeros(num_dims, jnp.float32)
    P = config.population_size
    if config.algorithm == "ga":
        return PaperGA(P, sol, elite_count=config.elite_count, tournament_size=config.tournament_size,
                       crossover_fraction=config.crossover_fraction, mutation_scale=config.mutation_scale,
                       mutation_grow=config.mutation_grow, mutation_shrink=config.mutation_shrink,
                       mutation_min=config.mutation_min)
    if config.algorithm == "cma_es":
        return CMA_ES(P, sol)
    if config.algorithm == "de":
        return DifferentialEvolution(P, sol)
    if config.algorithm == "pso":
        return PSO(P, sol)
    return SimpleGA(P, sol)


def default_params(config: SearchConfig, num_dims: int):
    """Traced hyper-parameters for ``config``'s algorithm, scaled to the unit cube.

    evosax's defaults, except CMA-ES's initial standard deviation (0.3 of the cube's side).

    Args:
      config: static search settings.
      num_dims: D, the dimension of the unit cube searched.

    Returns:
      The algorithm's ``Params`` pytree (:class:`GAParams` for ``"ga"``).

    Example:
      >>> round(float(default_params(SearchConfig(algorithm="cma_es", population_size=8), 5).std_init), 3)
      0.3
      >>> type(default_params(SearchConfig(population_size=8), 5)).__name__
      'GAParams'
    """
    algo = make_algorithm(config, num_dims)
    params = algo.default_params
    if config.algorithm == "cma_es":
        params = params.replace(std_init=jnp.asarray(0.3))
    return params


@pytree_dataclass
class SearchResult:
    """Outcome of :func:`optimize` (fitness is *maximised* here).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> f = lambda u: -jnp.sum((u - 0.3) ** 2, axis=1)
      >>> cfg = SearchConfig(population_size=8, max_generations=4)
      >>> r = jax.eval_shape(lambda k: optimize(k, f, 2, cfg), jax.random.key(0))  # shapes only
      >>> r.best_u.shape, r.history.shape
      ((2,), (5,))
    """

    best_u: Array
    """(D,) best point found, in the unit cube."""
    best_fitness: Array
    """() its fitness."""
    generations: Array
    """() generations run after the initial population."""
    evaluations: Array
    """() fitness evaluations spent."""
    history: Array
    """(max_generations + 1,) best fitness so far after each generation (index 0: the initial
    population); NaN after the last generation run."""
    archive_u: Array | None = None
    """(A, D) the A best points evaluated over the whole run, best first (unit cube), or None
    when ``optimize`` was called without ``archive_size``."""
    archive_fitness: Array | None = None
    """(A,) their fitness, descending (−inf in slots never filled), or None."""


def stall_change(history: Array, g: Array, window: int) -> Array:
    """MATLAB's stall measure |f(g−W) − f(g)| / (W · max(1, |f(g)|)) on the best-so-far history.

    Args:
      history: (G + 1,) best fitness so far after each generation (NaN-free where read).
      g: () index of the current generation; indices below 0 are clamped to 0.
      window: W, generations looked back (static).

    Returns:
      () the average relative change per generation (dimensionless, ≥ 0).

    Example:
      >>> import jax.numpy as jnp
      >>> h = jnp.array([0.1, 0.5, 0.52, 0.53, 0.0])
      >>> round(float(stall_change(h, 3, 2)), 4)  # |0.5 − 0.53| / (2 · 1)
      0.015
    """
    fg = history[g]
    fw = history[jnp.maximum(g - window, 0)]
    return jnp.abs(fw - fg) / (window * jnp.maximum(1.0, jnp.abs(fg)))


def optimize(
    key: Array,
    fitness_fn: Callable[[Array], Array],
    num_dims: int,
    config: SearchConfig,
    params: Any = None,
    archive_size: int = 0,
) -> SearchResult:
    """Maximise ``fitness_fn`` over [0, 1]^D inside one compiled ``lax.while_loop``.

    Generation 0 is a uniform random population. Each generation asks the algorithm for a
    population, evaluates it with ONE call of ``fitness_fn`` (vmapped by the caller), and tells
    it the negated fitness. The loop stops after ``max_generations`` or, from ``min_generations``
    on, when the stall change ``|f(g−W) − f(g)| / (W · max(1, |f(g)|))`` of the best-so-far
    fitness falls below ``tolerance`` (δ).

    Args:
      key: PRNG key.
      fitness_fn: (P, D) unit-cube points → (P,) fitness to maximise (NaN-free).
      num_dims: D.
      config: static search settings.
      params: the algorithm's traced hyper-parameters (default :func:`default_params`).
      archive_size: A (static): also keep the A best points evaluated over the whole run
        (``archive_u``, ``archive_fitness``; duplicates included), for ranked candidates. 0 (the
        default) keeps none and traces exactly the loop without an archive.

    Returns:
      :class:`SearchResult`.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> f = lambda u: -jnp.sum((u - 0.3) ** 2, axis=1)
      >>> r = optimize(jax.random.key(0), f, 2, SearchConfig(population_size=16))
      >>> bool(r.best_fitness > -0.05)
      True
      >>> a = optimize(jax.random.key(0), f, 2, SearchConfig(population_size=16), archive_size=4)
      >>> a.archive_u.shape, bool(a.archive_fitness[0] == a.best_fitness), bool(a.best_u.tolist() == r.best_u.tolist())
      ((4, 2), True, True)
    """
    from evosax.algorithms.distribution_based.base import DistributionBasedAlgorithm

    algo = make_algorithm(config, num_dims)
    params = default_params(config, num_dims) if params is None else params
    P, G = config.population_size, config.max_generations
    k_init, k_alg, k_loop = jax.random.split(key, 3)
    pop0 = jax.random.uniform(k_init, (P, num_dims), jnp.float32)
    f0 = fitness_fn(pop0)
    if isinstance(algo, DistributionBasedAlgorithm):
        state = algo.init(k_alg, pop0[jnp.argmax(f0)], params)
    else:
        state = algo.init(k_alg, pop0, -f0, params)
    best_i = jnp.argmax(f0)
    hist = jnp.full((G + 1,), jnp.nan, jnp.float32).at[0].set(f0[best_i])

    def cond(c):
        g, hist = c[0], c[5]
        stalled = (g >= config.min_generations) & (
            stall_change(jnp.nan_to_num(hist), g, config.stall_window) < config.tolerance
        )
        return (g < G) & ~stalled

    def body(c):
        g, key, state, best_u, best_f, hist, n_eval = c[:7]
        key, k_ask, k_tell = jax.random.split(key, 3)
        pop, state = algo.ask(k_ask, state, params)
        pop = jnp.clip(pop, 0.0, 1.0)
        f = fitness_fn(pop)
        state, _ = algo.tell(k_tell, pop, -f, state, params)
        i = jnp.argmax(f)
        better = f[i] > best_f
        best_u = jnp.where(better, pop[i], best_u)
        best_f = jnp.where(better, f[i], best_f)
        hist = hist.at[g + 1].set(best_f)
        out = (g + 1, key, state, best_u, best_f, hist, n_eval + P)
        if archive_size:  # static: without an archive the loop is traced exactly as before
            out = out + _merge_archive(c[7], c[8], pop, f, archive_size)
        return out

    init = (jnp.asarray(0), k_loop, state, pop0[best_i], f0[best_i], hist, jnp.asarray(P))
    if archive_size:
        empty_u = jnp.zeros((0, num_dims), jnp.float32)
        init = init + _merge_archive(empty_u, jnp.zeros((0,), jnp.float32), pop0, f0, archive_size)
    c = jax.lax.while_loop(cond, body, init)
    g, _, _, best_u, best_f, hist, n_eval = c[:7]
    arch = dict(archive_u=c[7], archive_fitness=c[8]) if archive_size else {}
    return SearchResult(best_u=best_u, best_fitness=best_f, generations=g, evaluations=n_eval, history=hist, **arch)


def _merge_archive(arch_u: Array, arch_f: Array, pop: Array, f: Array, size: int) -> tuple[Array, Array]:
    """The ``size`` best of an archive and a new population, best first (−inf pads short inputs)."""
    u = jnp.concatenate([arch_u, pop], axis=0)
    fit = jnp.concatenate([arch_f, f], axis=0)
    if u.shape[0] < size:
        pad = size - u.shape[0]
        u = jnp.concatenate([u, jnp.zeros((pad, u.shape[1]), u.dtype)], axis=0)
        fit = jnp.concatenate([fit, jnp.full((pad,), -jnp.inf, fit.dtype)], axis=0)
    top, idx = jax.lax.top_k(fit, size)
    return u[idx], top
