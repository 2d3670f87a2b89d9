"""Hand-design co-optimisation (issue 17, the paper's future work): an outer evosax strategy over
design genes, with the batched planner inside.

The paper asks whether "a longer scoop (or shorter fingers)" would do better. This module holds
the outer loop: a :class:`DesignSpace` of genes (``HandParams`` fields and their ranges, SI), the
map from the unit cube to a batch of designs, and :func:`co_design`, which runs evosax's CMA-ES
over the genes and scores each generation's designs with one function call. :func:`planner_score`
is the planner-only score (the mean planned fitness over a set of problems, every design × problem
in one ``plan_batch`` call with the designs as data).

**Not yet here**: the score the issue asks for is the expected *simulated* success over the
objects and the paper's three scene kinds (table, wall, box), with the final candidates checked in
physics. That needs the simulator of issue 14 and is passed in as ``score`` once it exists; the
planned fitness is only a stand-in (it rewards what the planning model rewards, not lifting).

Example:
  >>> space = DesignSpace.default()
  >>> [g.name for g in space.genes]
  ['scoop_length', 'scoop_half_width', 'phalanx_length', 'finger_base_y', 'finger_base_z']
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax.model.hand import HandParams
from scoopjax.types import Array


def _traced_fields() -> list[str]:
    """The traced (leaf) fields of HandParams; static ones (phalanx count, flexion limit) are not genes."""
    return [f.name for f in dataclasses.fields(HandParams) if not f.metadata.get("static", False)]


@dataclasses.dataclass(frozen=True)
class Gene:
    """One design gene: a traced ``HandParams`` field and its plausible range (SI).

    Example:
      >>> Gene("scoop_length", 0.08, 0.20).span
      0.12000000000000001
    """

    name: str
    """A traced float field of :class:`HandParams`."""
    low: float
    """Lower end of the range (m)."""
    high: float
    """Upper end of the range (m)."""

    @property
    def span(self) -> float:
        """``high - low`` (m).

        Example:
          >>> Gene("finger_base_y", 0.035, 0.060).span > 0
          True
        """
        return self.high - self.low


@dataclasses.dataclass(frozen=True)
class DesignSpace:
    """The genes searched and the hand the other fields come from.

    Raises:
      ValueError: a gene that is not a float ``HandParams`` field, or an empty or inverted range.

    Example:
      >>> DesignSpace((Gene("scoop_length", 0.2, 0.1),))
      Traceback (most recent call last):
      ...
      ValueError: gene scoop_length: the range must have low < high, got [0.2, 0.1]
    """

    genes: tuple[Gene, ...]
    """The genes, in the order of the unit-cube coordinates."""
    base: HandParams = HandParams()
    """Values of every field that is not a gene (and the static phalanx count, flexion limit)."""

    def __post_init__(self) -> None:
        floats = _traced_fields()
        for g in self.genes:
            if g.name not in floats:
                raise ValueError(f"gene {g.name}: not a traced float field of HandParams (one of {sorted(floats)})")
            if not g.low < g.high:
                raise ValueError(f"gene {g.name}: the range must have low < high, got [{g.low}, {g.high}]")

    @classmethod
    def default(cls) -> "DesignSpace":
        """Scoop 80–200 mm × 80–140 mm, phalanges 20–50 mm (4 of them), finger bases 35–60 mm
        apart from the centre line and 60–100 mm above the scoop (the ranges of the identification,
        ``benchmarks/identify_hand.py``).

        Example:
          >>> DesignSpace.default().genes[0]
          Gene(name='scoop_length', low=0.08, high=0.2)
        """
        return cls((Gene("scoop_length", 0.08, 0.20), Gene("scoop_half_width", 0.04, 0.07),
                    Gene("phalanx_length", 0.02, 0.05), Gene("finger_base_y", 0.035, 0.060),
                    Gene("finger_base_z", 0.060, 0.100)))

    def hands(self, U: Array) -> HandParams:
        """A batch of designs from unit-cube points.

        Args:
          U: (P, G) points in [0, 1]^G (clipped), one row per design.

        Returns:
          :class:`HandParams` whose traced leaves all have shape (P,) (float32): the genes mapped
          linearly onto their ranges, the other fields from ``base``.

        Example:
          >>> h = DesignSpace.default().hands(jnp.array([[0.0, 0, 0, 0, 0], [1.0, 1, 1, 1, 1]]))
          >>> [round(float(v), 3) for v in h.scoop_length], h.n_phalanges
          ([0.08, 0.2], 4)
        """
        U = jnp.clip(jnp.asarray(U, jnp.float32), 0.0, 1.0)
        P = U.shape[0]
        leaves = {name: jnp.full((P,), getattr(self.base, name), jnp.float32) for name in _traced_fields()}
        for j, g in enumerate(self.genes):
            leaves[g.name] = g.low + U[:, j] * g.span
        return dataclasses.replace(self.base, **leaves)


def planner_score(hands: HandParams, clouds: Sequence, plane_normal, *, key: Array, objective: str = "fo2",
                  **plan_kwargs) -> Array:
    """Mean planned fitness of each design over a set of clouds (a planning-only stand-in score).

    Every design × cloud pair is one problem of a single ``plan_batch`` call, with the design as
    data, so new design values of the same count do not recompile.

    Args:
      hands: P designs (leaves of shape (P,)), e.g. :meth:`DesignSpace.hands`.
      clouds: C object clouds (world, m).
      plane_normal: (3,) sliding-plane normal shared by all.
      key: PRNG key (one GA key per problem is split from it).
      objective: ``"fo1"`` or ``"fo2"``.
      **plan_kwargs: passed to ``scoopjax.plan_batch`` (config, search, bounds, …).

    Returns:
      (P,) mean fitness over the clouds.

    Example:
      >>> import jax, numpy as np
      >>> from scoopjax import ModelConfig, Bounds
      >>> v = np.random.default_rng(0).normal(size=(64, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball = 0.0375 * v + [0, 0, 0.0375]
      >>> h = DesignSpace.default().hands(jnp.full((2, 5), 0.5))
      >>> b, cfg = Bounds.default(), ModelConfig(n_points=64)  # eval_shape: shapes only, no compile
      >>> jax.eval_shape(lambda: planner_score(h, [ball], [0, 0, 1], key=jax.random.key(0), bounds=b,
      ...                                      config=cfg)).shape
      (2,)
    """
    from scoopjax.planning import planner

    P = jnp.shape(jax.tree_util.tree_leaves(hands)[0])[0]
    C = len(clouds)
    rep = jax.tree.map(lambda v: jnp.repeat(v, C), hands)  # design-major: (P * C,)
    keys = jax.random.split(key, P * C)
    plans = planner.plan_batch(list(clouds) * int(P), plane_normal, keys=keys, objective=objective, hand=rep,
                               **plan_kwargs)
    return jnp.mean(plans.fitness.reshape(P, C), axis=1)


@dataclasses.dataclass(frozen=True)
class CoDesignResult:
    """Outcome of :func:`co_design` (scores are maximised).

    Example:
      >>> r = CoDesignResult(np.zeros(2), 1.0, np.zeros((1, 3, 2)), np.ones((1, 3)))
      >>> r.history_best.tolist()
      [1.0]
    """

    best_unit: np.ndarray
    """(G,) best design in the unit cube."""
    best_score: float
    """Its score."""
    population_unit: np.ndarray
    """(generations, P, G) every design asked."""
    scores: np.ndarray
    """(generations, P) their scores."""

    @property
    def history_best(self) -> np.ndarray:
        """(generations,) best score so far after each generation.

        Example:
          >>> CoDesignResult(np.zeros(1), 2.0, np.zeros((2, 1, 1)), np.array([[1.0], [2.0]])).history_best.tolist()
          [1.0, 2.0]
        """
        return np.maximum.accumulate(self.scores.max(axis=1))


def co_design(key: Array, score: Callable[[HandParams], Array], space: DesignSpace, *, population: int = 8,
              generations: int = 5, start: Array | None = None, std_init: float = 0.2,
              on_generation: Callable[[int, np.ndarray, np.ndarray], None] | None = None) -> CoDesignResult:
    """CMA-ES (evosax) over the design genes, maximising ``score``.

    Args:
      key: PRNG key of the outer strategy.
      score: maps P designs (:class:`HandParams`, leaves (P,)) to (P,) scores (higher is better);
        e.g. ``lambda h: planner_score(h, clouds, n, key=k)``, or a simulated success rate.
      space: the genes and their ranges.
      population: designs per generation (P; fixed, so a jitted score compiles once).
      generations: generations of the outer strategy.
      start: (G,) unit-cube mean of the first generation (default the centre).
      std_init: initial CMA-ES step in unit-cube coordinates.
      on_generation: called with (generation, (P, G) unit designs, (P,) scores) after each one
        (for checkpoints and progress bars).

    Returns:
      A :class:`CoDesignResult`.

    Raises:
      ValueError: ``population`` below 4 or ``generations`` below 1.

    Example:
      >>> space = DesignSpace.default()
      >>> target = jnp.array([0.12, 0.05, 0.03, 0.05, 0.08])  # a toy score: closeness to a design
      >>> def toy(h):
      ...     v = jnp.stack([getattr(h, g.name) for g in space.genes], axis=1)
      ...     return -jnp.sum(((v - target) / jnp.array([g.span for g in space.genes])) ** 2, axis=1)
      >>> r = co_design(jax.random.key(0), toy, space, population=8, generations=15)
      >>> bool(r.history_best[-1] > r.history_best[0]), bool(r.best_score > -0.05)
      (True, True)
    """
    from evosax.algorithms import CMA_ES

    if population < 4:
        raise ValueError(f"population must be at least 4, got {population}")
    if generations < 1:
        raise ValueError(f"generations must be at least 1, got {generations}")
    G = len(space.genes)
    es = CMA_ES(population_size=population, solution=jnp.zeros(G))
    params = es.default_params.replace(std_init=std_init)
    mean = jnp.full((G,), 0.5, jnp.float32) if start is None else jnp.asarray(start, jnp.float32)
    key, k0 = jax.random.split(key)
    state = es.init(k0, mean, params)
    asked, scores = [], []
    for gen in range(generations):
        key, ka, kt = jax.random.split(key, 3)
        U, state = es.ask(ka, state, params)
        U = jnp.clip(U, 0.0, 1.0)
        s = np.asarray(score(space.hands(U)), float)
        if s.shape != (population,):
            raise ValueError(f"score must return ({population},) scores, got shape {s.shape}")
        state, _ = es.tell(kt, U, -jnp.asarray(s, jnp.float32), state, params)  # evosax minimises
        asked.append(np.asarray(U))
        scores.append(s)
        if on_generation is not None:
            on_generation(gen, asked[-1], s)
    A, S = np.stack(asked), np.stack(scores)
    i = np.unravel_index(np.argmax(S), S.shape)
    return CoDesignResult(best_unit=A[i], best_score=float(S[i]), population_unit=A, scores=S)
