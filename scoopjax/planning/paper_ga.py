"""The paper's genetic algorithm (MATLAB ``ga``'s operators) on evosax's population-based interface.

Kept apart from :mod:`scoopjax.planning.search` so that code which only needs the search *settings*
(:class:`scoopjax.planning.search.SearchConfig`, e.g. the command line on a compile-cache hit) does not
import evosax (≈ 1 s on the 2-core machine). :func:`scoopjax.planning.search.make_algorithm` loads it.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from evosax.algorithms.population_based.base import Params as PBParams
from evosax.algorithms.population_based.base import PopulationBasedAlgorithm
from evosax.algorithms.population_based.base import State as PBState
from flax import struct

from scoopjax.types import Array


@struct.dataclass
class GAState(PBState):
    """State of :class:`PaperGA` (fitness is minimised, as everywhere in evosax).

    A flax pytree dataclass: evosax's population-based state (``population`` (P, D),
    ``fitness`` (P,), ``best_solution``, ``best_fitness``, ``generation_counter``) plus the two
    fields below; ``replace`` returns an updated copy (it is never mutated).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> ga = PaperGA(population_size=8, solution=jnp.zeros(2))
      >>> key = jax.random.key(0)
      >>> pop = jax.random.uniform(key, (8, 2))
      >>> state = ga.init(key, pop, jnp.sum(pop**2, 1), ga.default_params)
      >>> state.population.shape, float(state.step_scale)
      ((8, 2), 0.5)
      >>> float(state.replace(step_scale=jnp.asarray(0.25)).step_scale), float(state.step_scale)
      (0.25, 0.5)
    """

    step_scale: jax.Array
    """() current adaptive-mutation step scale (unit-cube lengths)."""
    prev_best: jax.Array
    """() best fitness before the last generation (to tell success from failure)."""


@struct.dataclass
class GAParams(PBParams):
    """Traced hyper-parameters of :class:`PaperGA` (changing them never recompiles).

    Example:
      >>> import jax.numpy as jnp
      >>> params = PaperGA(population_size=8, solution=jnp.zeros(2)).default_params
      >>> round(float(params.crossover_fraction), 3), float(params.step_init)
      (0.8, 0.5)
      >>> float(params.replace(step_init=jnp.asarray(0.25)).step_init)  # a copy; params unchanged
      0.25
    """

    crossover_fraction: jax.Array
    """Fraction of the non-elite children made by crossover (MATLAB default 0.8)."""
    step_init: jax.Array
    """Initial mutation step scale in the unit cube."""
    step_grow: jax.Array
    """Step scale factor after a generation that improved the best fitness."""
    step_shrink: jax.Array
    """Step scale factor after a generation that did not."""
    step_min: jax.Array
    """Smallest step scale."""


class PaperGA(PopulationBasedAlgorithm):
    """MATLAB ``ga``'s operators on the evosax interface (minimises; search space [0, 1]^D).

    Per generation: ``elite_count`` best individuals are copied; of the other children a fraction
    ``crossover_fraction`` come from **scattered crossover** (a random binary mask picks each gene
    from one of two parents), the rest from **adaptive feasible mutation** (a random unit
    direction and a step of random length up to the current scale, shortened so the child stays in
    the cube); every parent is the winner of a **tournament** of ``tournament_size`` individuals
    drawn with replacement. The step scale grows by ``step_grow`` after a generation that improved
    the best fitness and shrinks by ``step_shrink`` after one that did not.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> ga, key = PaperGA(population_size=8, solution=jnp.zeros(2)), jax.random.key(0)
      >>> pop = jax.random.uniform(key, (8, 2))
      >>> x, state = ga.ask(key, ga.init(key, pop, jnp.sum(pop**2, 1), ga.default_params), ga.default_params)
      >>> x.shape, bool(jnp.all((x >= 0) & (x <= 1)))
      ((8, 2), True)
    """

    def __init__(
        self,
        population_size: int,
        solution: Any,
        elite_count: int | None = None,
        tournament_size: int = 4,
        crossover_fraction: float = 0.8,
        mutation_scale: float = 0.5,
        mutation_grow: float = 2.0,
        mutation_shrink: float = 0.5,
        mutation_min: float = 1e-4,
        **kwargs: Any,
    ):
        super().__init__(population_size, solution, **kwargs)
        self.elite_count = (
            max(1, -(-5 * population_size // 100)) if elite_count is None else elite_count
        )
        if not (0 <= self.elite_count < population_size):
            raise ValueError("elite_count must be in [0, population_size)")
        self.tournament_size = tournament_size
        # The defaults of the traced GAParams (``SearchConfig``'s GA fields; see there for units).
        self._defaults = tuple(float(v) for v in (crossover_fraction, mutation_scale, mutation_grow, mutation_shrink,
                                                   mutation_min))

    @property
    def _default_params(self) -> GAParams:
        crossover, scale, grow, shrink, smallest = self._defaults
        return GAParams(
            crossover_fraction=jnp.asarray(crossover),
            step_init=jnp.asarray(scale),
            step_grow=jnp.asarray(grow),
            step_shrink=jnp.asarray(shrink),
            step_min=jnp.asarray(smallest),
        )

    def _init(self, key: jax.Array, params: GAParams) -> GAState:
        return GAState(
            population=jnp.full((self.population_size, self.num_dims), jnp.nan),
            fitness=jnp.full((self.population_size,), jnp.inf),
            best_solution=jnp.full((self.num_dims,), jnp.nan),
            best_fitness=jnp.inf,
            generation_counter=0,
            step_scale=jnp.asarray(params.step_init, jnp.float32),
            prev_best=jnp.asarray(jnp.inf, jnp.float32),
        )

    def _tournament(self, key: jax.Array, fitness: Array, n: int) -> Array:
        cand = jax.random.randint(key, (n, self.tournament_size), 0, self.population_size)
        return jnp.take_along_axis(cand, jnp.argmin(fitness[cand], axis=1)[:, None], 1)[:, 0]

    def _ask(self, key: jax.Array, state: GAState, params: GAParams):
        P, D, E = self.population_size, self.num_dims, self.elite_count
        n_kids = P - E
        fit = jnp.where(jnp.isnan(state.fitness), jnp.inf, state.fitness)
        order = jnp.argsort(fit)
        elites = state.population[order[:E]]
        k1, k2, k3, k4, k5, k6 = jax.random.split(key, 6)
        pa = state.population[self._tournament(k1, fit, n_kids)]
        pb = state.population[self._tournament(k2, fit, n_kids)]
        # Scattered crossover.
        mask = jax.random.bernoulli(k3, 0.5, (n_kids, D))
        cross = jnp.where(mask, pa, pb)
        # Adaptive feasible mutation: random direction, step ≤ scale, stays inside [0, 1]^D.
        pm = state.population[self._tournament(k4, fit, n_kids)]
        dirs = jax.random.normal(k5, (n_kids, D))
        dirs = dirs / jnp.maximum(jnp.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
        room = jnp.where(dirs > 0, (1.0 - pm) / jnp.where(dirs > 0, dirs, 1.0), jnp.inf)
        room = jnp.minimum(room, jnp.where(dirs < 0, -pm / jnp.where(dirs < 0, dirs, -1.0), jnp.inf))
        t_max = jnp.min(room, axis=1)
        length = state.step_scale * jax.random.uniform(k6, (n_kids,))
        mutant = jnp.clip(pm + jnp.minimum(length, t_max)[:, None] * dirs, 0.0, 1.0)
        n_cross = jnp.round(params.crossover_fraction * n_kids)
        kids = jnp.where((jnp.arange(n_kids) < n_cross)[:, None], cross, mutant)
        return jnp.concatenate([elites, kids], axis=0), state

    def _tell(self, key, population, fitness, state: GAState, params: GAParams) -> GAState:
        gen_best = jnp.min(jnp.where(jnp.isnan(fitness), jnp.inf, fitness))
        improved = gen_best < state.prev_best
        scale = jnp.where(improved, state.step_scale * params.step_grow, state.step_scale * params.step_shrink)
        scale = jnp.clip(scale, params.step_min, 1.0)
        return state.replace(
            population=population,
            fitness=fitness,
            step_scale=scale,
            prev_best=jnp.minimum(state.prev_best, gen_best),
        )
