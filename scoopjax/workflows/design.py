"""Hand-design co-optimisation (issue 17, the paper's future work): an outer evosax strategy over
design genes, with the batched planner inside.

The paper asks whether "a longer scoop (or shorter fingers)" would do better. This module holds
the outer loop: a :class:`DesignSpace` of genes (``HandParams`` fields and their ranges, SI), the
map from the unit cube to a batch of designs, and :func:`co_design`, which runs evosax's CMA-ES
over the genes and scores each generation's designs with one function call.

Two scores:

* :func:`sim_score` (the one issue 17 asks for): the expected *simulated* success of each design
  over a fixed set of trials, :class:`~scoopjax.workflows.scenario.Scenario` (object, pose, scene
  kind, view cloud → planner inputs and a ``sim.SimScene``). Every design × scenario is planned by
  one compiled planner program with the design as data (per-problem hands,
  :func:`~scoopjax.workflows.trials.plan_scenarios`), re-planned once where its own model finds no grasp (d
  bounded by the fingers), and executed in C MuJoCo with the MJCF built from the *same*
  ``HandParams`` values the planner used. Success is the simulator's headline rule, the paper's
  (``scoopjax.sim.success``: picked up, still held at the final position, never dropped); the
  records also carry the ``with_finger`` rule. A plan whose model finds no grasp is not executed
  and counts as a failure. :func:`simulated_success` returns the
  per-scenario outcomes behind the score.
* :func:`planner_score`: the mean planned fitness over a set of problems (every design × problem
  in one ``plan_batch`` call), a planning-only stand-in that rewards what the planning model
  rewards, not lifting.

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
from scoopjax.model.results import grasp_found
from scoopjax.sim import simulate_batch
from scoopjax.types import Array
from scoopjax.workflows.scenario import Scenario
from scoopjax.workflows.trials import plan_scenarios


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


# ----------------------------------------------------------------------------------------------
# The simulated score: plan every design × scenario with the design as data, execute in C MuJoCo
# ----------------------------------------------------------------------------------------------


def design_at(hands: HandParams, i: int) -> HandParams:
    """Design ``i`` of a batch (leaves (P,)) as a :class:`HandParams` of Python floats.

    The planner and the MJCF both take this one object, so the simulated hand is the planned one.

    Example:
      >>> h = DesignSpace.default().hands(jnp.full((3, 5), 0.5))
      >>> design_at(h, 2).scoop_length, design_at(h, 2).n_phalanges
      (0.14000000059604645, 4)
    """
    return jax.tree.map(lambda v: float(np.asarray(v).reshape(-1)[i]), hands)


def n_designs(hands: HandParams) -> int:
    """P, the number of designs in a batch (1 for a single hand of scalar leaves).

    Example:
      >>> n_designs(HandParams()), n_designs(DesignSpace.default().hands(jnp.zeros((4, 5))))
      (1, 4)
    """
    leaf = np.asarray(jax.tree_util.tree_leaves(hands)[0])
    return 1 if leaf.ndim == 0 else int(leaf.shape[0])


@dataclasses.dataclass(frozen=True)
class SimEvaluation:
    """Outcome of :func:`simulated_success`: P designs × S scenarios.

    Example:
      >>> e = SimEvaluation(np.array([[True, False], [False, False]]), np.array([["", "planner"], ["thrown"] * 2]), [])
      >>> e.rate.tolist()
      [0.5, 0.0]
    """

    success: np.ndarray
    """(P, S) bool: lifted, held, a finger on the object (the simulator's rule)."""
    failure: np.ndarray
    """(P, S) str: ``""`` on success, ``"planner"`` (no grasp in the model, not executed) or the
    simulator's failure kind."""
    records: list
    """P lists of S dicts (plan and outcome, mm and degrees in labelled fields)."""

    @property
    def rate(self) -> np.ndarray:
        """(P,) success rate over the scenarios.

        Example:
          >>> SimEvaluation(np.ones((1, 4), bool), np.full((1, 4), ""), []).rate.tolist()
          [1.0]
        """
        return self.success.mean(axis=1)


def simulated_success(hands: HandParams, scenarios: Sequence[Scenario], *, key: Array, objective: str = "fo2",
                      config=None, search=None, chunk: int = 4, replan: bool = True, sim_cfg=None,
                      nthread: int | None = None,
                      on_design: Callable[[int, list], None] | None = None) -> SimEvaluation:
    """Plan and execute every design × scenario; per-scenario success.

    Each design's S scenarios are planned (designs as data: one compiled program serves every
    design), re-planned once where the model finds no grasp (``replan``; d bounded by the fingers,
    :func:`~scoopjax.workflows.scenario.scenario_bounds`), and executed in C MuJoCo with the MJCF built from that design
    (``sim.simulate_batch(..., hand=design)``: the same ``HandParams`` values the planner used).
    Scenario s gets the same planning keys for every design (common random numbers: designs
    differ by their geometry, not by the GA's draws).

    Args:
      hands: P designs (leaves (P,)) or one (scalar leaves).
      scenarios: S scenarios.
      key: PRNG key; scenario s plans with ``fold_in(key, s)`` (its re-plan with
        ``fold_in(fold_in(key, s), 1)``).
      objective, config, search, chunk: the planner's (see
        :func:`~scoopjax.workflows.trials.plan_scenarios`).
      replan: re-plan once a plan whose model found no grasp.
      sim_cfg: the simulator's ``ControllerConfig`` (default).
      nthread: C MuJoCo threads.
      on_design: called with (design index, its S records) as each design finishes.

    Returns:
      A :class:`SimEvaluation`.

    Raises:
      ValueError: no scenarios.

    Example:
      >>> simulated_success(HandParams(), [], key=jax.random.key(0))
      Traceback (most recent call last):
      ...
      ValueError: scenarios is empty: give at least one Scenario
    """
    if not scenarios:
        raise ValueError("scenarios is empty: give at least one Scenario")
    S, P = len(scenarios), n_designs(hands)
    keys = [jax.random.fold_in(key, s) for s in range(S)]
    succ = np.zeros((P, S), bool)
    fail = np.full((P, S), "", dtype=object)
    records = []
    for i in range(P):
        h = design_at(hands, i)
        plans = plan_scenarios(keys, scenarios, [h] * S, objective=objective, config=config, search=search,
                               chunk=chunk)
        redo = [s for s, p in enumerate(plans) if not grasp_found(p)] if replan else []
        if redo:
            again = plan_scenarios([jax.random.fold_in(keys[s], 1) for s in redo], [scenarios[s] for s in redo],
                                   [h] * len(redo), objective=objective, config=config, search=search, chunk=chunk,
                                   replan=[True] * len(redo))
            for s, p in zip(redo, again, strict=True):
                plans[s] = dict(p, replanned=True)
        run = [s for s, p in enumerate(plans) if grasp_found(p)]  # no plan executed that cannot grasp
        res = simulate_batch([plans[s] for s in run], [scenarios[s].sim_scene for s in run], backend="mujoco",
                             hand=h, cfg=sim_cfg, nthread=nthread) if run else []
        sim = dict(zip(run, res, strict=True))
        recs = []
        for s, p in enumerate(plans):
            r = sim.get(s)
            ok = bool(r.success) if r is not None else False
            why = ("" if ok else r.failure) if r is not None else "planner"
            succ[i, s], fail[i, s] = ok, why
            rec = {"scenario": scenarios[s].label, "success": ok, "failure": why, "grasp_found": grasp_found(p),
                   "replanned": bool(p.get("replanned", False)), "fitness": float(p["fitness"]),
                   "d_mm": float(p["d_mm"]), "theta_r_deg": float(p["theta_r_deg"]),
                   "theta_l_deg": float(p["theta_l_deg"]), "alpha_deg": float(p["alpha_deg"]),
                   "x": [float(v) for v in p["x"]], "T_world_hand": np.asarray(p["T_world_hand"], float).tolist(),
                   "plane_normal": [float(v) for v in p["plane_normal"]]}
            if r is not None:
                mm = lambda v: float(1e3 * v) if np.isfinite(v) else None
                rec.update({"lift_mm": mm(r.lift), "push_mm": mm(r.push), "finger_at_lift": bool(r.finger_at_lift),
                            "with_finger": bool(r.with_finger),
                            "start_collisions": len(r.start_collisions), "reason": r.reason})
            recs.append(rec)
        records.append(recs)
        if on_design is not None:
            on_design(i, recs)
    return SimEvaluation(success=succ, failure=fail, records=records)


def sim_score(scenarios: Sequence[Scenario], *, key: Array, **kwargs) -> Callable[[HandParams], Array]:
    """The co-design score: ``score(hands) -> (P,)`` simulated success rates over ``scenarios``.

    Args:
      scenarios: the fixed scenario set (keep it apart from the set that checks the final
        candidates).
      key: PRNG key of the planner (the same for every call: a design's score is a function of
        the design alone).
      **kwargs: passed to :func:`simulated_success` (objective, config, search, chunk, replan,
        sim_cfg, nthread, on_design).

    Returns:
      ``score(hands) -> (P,)`` float64 success rates in [0, 1], for :func:`co_design`.

    Example:
      >>> score = sim_score([], key=jax.random.key(0))
      >>> score(HandParams())
      Traceback (most recent call last):
      ...
      ValueError: scenarios is empty: give at least one Scenario
    """
    scenarios = list(scenarios)

    def score(hands: HandParams) -> np.ndarray:
        return simulated_success(hands, scenarios, key=key, **kwargs).rate

    return score
