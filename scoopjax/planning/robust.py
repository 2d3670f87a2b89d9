"""Robust fitness: fo1/fo2 of one x over K sampled perturbations of the object and the sensing,
vmapped as one batch; and a GA that maximises it (objective ``"fo2_robust"``).

A *scenario* is the object cloud in the nominal plane frame P after, in this order:

1. **sensor noise**: isotropic Gaussian noise on every point (σ ``sigma_noise``, m);
2. **plane-normal tilt**: a rotation by an angle ~ N(0, ``sigma_tilt``) about a random horizontal
   axis through P's origin, then a vertical shift so the lowest valid point keeps its height
   (the plane offset rule: the scoop still lies on the lowest point);
3. **object pose**: a yaw ~ N(0, ``sigma_yaw``) about the vertical through the object centre and a
   translation ~ N(0, ``sigma_xy``) per plane axis;
4. **dropout**: each point is lost with probability ``dropout``;
5. **partial view**: with probability ``partial_prob``, the points beyond a random vertical
   half-space cut ``(p − c)·u > partial_offset · radius`` (u a random horizontal direction) are lost.

The plan's x stays fixed in P (it was computed from the nominal cloud), so a pose error moves the
object relative to the hand. Each scenario's grasp-matrix centre moves with the object and with
the centroid change that dropout and cuts cause; its footprint is re-rasterised. With zero
perturbations every scenario reproduces the nominal cloud and the robust fitness equals the
nominal one. Scenarios are drawn once per plan (common random numbers), so the GA sees one
deterministic robust objective.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax.model import cloud as cloud_lib
from scoopjax.model import geometry
from scoopjax.model import objective as obj_lib
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.problem import DEFAULT_HAND, Problem, as_problem
from scoopjax.model.results import Bounds, Plan, check_x
from scoopjax.planning import core
from scoopjax.planning.core import settings
from scoopjax.planning.search import SearchConfig
from scoopjax.types import Array, pytree_dataclass

MIN_KEPT = 32
"""A scenario that would keep fewer valid points than this keeps the nominal mask instead."""


@pytree_dataclass
class Perturbation:
    """Magnitudes of the sampled perturbations (traced; SI units). See the module doc.

    Example:
      >>> import jax.numpy as jnp
      >>> z = jnp.zeros(())
      >>> p = Perturbation(sigma_xy=z + 0.01, sigma_yaw=z, sigma_noise=z, dropout=z + 0.5,
      ...                  partial_prob=z, partial_offset=z, sigma_tilt=z)  # pose and dropout only
      >>> round(float(p.sigma_xy), 6), float(p.dropout)
      (0.01, 0.5)
    """

    sigma_xy: Array
    """() std of the object translation per plane axis (m)."""
    sigma_yaw: Array
    """() std of the object yaw about the plane normal (rad)."""
    sigma_noise: Array
    """() std of the isotropic point noise (m)."""
    dropout: Array
    """() probability that a point is lost."""
    partial_prob: Array
    """() probability of a partial view (half-space cut)."""
    partial_offset: Array
    """() cut offset from the centre, in units of the object radius (0: half the object lost)."""
    sigma_tilt: Array
    """() std of the plane-normal tilt (rad)."""

    @staticmethod
    def default() -> "Perturbation":
        """5 mm, 5°, 1 mm noise, 10 % dropout, 30 % partial views cut at 0.3 r, 2° tilt.

        Returns:
          The default :class:`Perturbation` (float32 scalars, SI units).

        Example:
          >>> import numpy as np
          >>> p = Perturbation.default()
          >>> round(float(p.sigma_xy), 6), round(float(np.degrees(p.sigma_yaw)), 3)
          (0.005, 5.0)
        """
        f = lambda v: jnp.asarray(v, jnp.float32)
        return Perturbation(
            sigma_xy=f(0.005), sigma_yaw=f(np.radians(5.0)), sigma_noise=f(0.001), dropout=f(0.1),
            partial_prob=f(0.3), partial_offset=f(0.3), sigma_tilt=f(np.radians(2.0)),
        )

    @staticmethod
    def zero() -> "Perturbation":
        """No perturbation at all (every scenario is the nominal cloud).

        Returns:
          A :class:`Perturbation` whose seven fields are float32 zeros.

        Example:
          >>> import jax
          >>> [float(v) for v in jax.tree_util.tree_leaves(Perturbation.zero())]
          [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        """
        z = jnp.zeros((), jnp.float32)
        return Perturbation(z, z, z, z, z, z, z)


@dataclasses.dataclass(frozen=True)
class RobustConfig:
    """Static settings of the robust objective (hashable).

    Raises:
      ValueError: ``n_samples`` below 1, an unknown ``statistic`` or ``quantile`` outside [0, 1].

    Example:
      >>> rc = RobustConfig(n_samples=4, statistic="quantile")
      >>> rc.n_samples, rc.statistic, rc.quantile
      (4, 'quantile', 0.1)
      >>> RobustConfig(statistic="median")
      Traceback (most recent call last):
      ...
      ValueError: statistic must be 'mean' or 'quantile'
    """

    n_samples: int = 16
    """K, scenarios per plan."""
    statistic: Literal["mean", "quantile"] = "mean"
    """What the GA maximises: the mean over scenarios or their lower ``quantile``."""
    quantile: float = 0.1
    """Level of the lower quantile reported (and maximised with ``statistic="quantile"``)."""

    def __post_init__(self) -> None:
        if self.n_samples < 1:
            raise ValueError("n_samples must be at least 1")
        if self.statistic not in ("mean", "quantile"):
            raise ValueError("statistic must be 'mean' or 'quantile'")
        if not (0.0 <= self.quantile <= 1.0):
            raise ValueError("quantile must be in [0, 1]")


@pytree_dataclass
class Scenarios:
    """K perturbed copies of an object cloud in the nominal plane frame P.

    Built by :func:`sample_scenarios`.

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.objective import Footprint
      >>> K, N, G = 2, 32, 16
      >>> fps = Footprint(occupancy=jnp.ones((K, G, G)), origin=jnp.full((K, 2), -0.02),
      ...                 cell=jnp.full(K, 2.5e-3), closing_radius=jnp.full(K, 5e-3))
      >>> sc = Scenarios(points_plane=jnp.zeros((K, N, 3)), mask=jnp.ones((K, N), bool),
      ...                center_plane=jnp.zeros((K, 3)), radius=jnp.full(K, 0.03), footprint=fps)
      >>> sc.points_plane.shape, sc.footprint.occupancy.shape
      ((2, 32, 3), (2, 16, 16))
    """

    points_plane: Array
    """(K, N, 3) points in P (m)."""
    mask: Array
    """(K, N) bool validity."""
    center_plane: Array
    """(K, 3) object centre in P (m)."""
    radius: Array
    """(K,) object radius (m)."""
    footprint: obj_lib.Footprint
    """Footprints with a leading K axis."""


@pytree_dataclass
class RobustStats:
    """Fitness of one x over the scenarios.

    Example:
      >>> import jax.numpy as jnp
      >>> f = jnp.array([0.0, 0.25, 0.5, 0.25])  # fitness on K = 4 scenarios
      >>> st = RobustStats(nominal=jnp.asarray(0.3), mean=f.mean(), quantile=jnp.quantile(f, 0.1),
      ...                  std=f.std(), success=jnp.mean(f > 0))
      >>> float(st.mean), float(st.success)
      (0.25, 0.75)
    """

    nominal: Array
    """() fitness on the nominal cloud."""
    mean: Array
    """() mean over the K scenarios."""
    quantile: Array
    """() lower quantile (level ``RobustConfig.quantile``) over the scenarios."""
    std: Array
    """() standard deviation over the scenarios (the spread)."""
    success: Array
    """() fraction of scenarios with a non-zero fitness (feasible and a finger touches)."""


def _one_scenario(key, oc: cloud_lib.ObjectCloud, pert: Perturbation):
    p, m, c = oc.points_plane, oc.mask, oc.center_plane
    k = jax.random.split(key, 9)
    p = p + pert.sigma_noise * jax.random.normal(k[0], p.shape, p.dtype)
    # Tilt about a random horizontal axis through P's origin, then re-level the lowest point.
    phi = jax.random.uniform(k[1], (), p.dtype, 0.0, 2 * jnp.pi)
    ang = pert.sigma_tilt * jax.random.normal(k[2], (), p.dtype)
    axis = jnp.stack([jnp.cos(phi), jnp.sin(phi), 0.0])
    K_ = jnp.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    R_t = jnp.eye(3) + jnp.sin(ang) * K_ + (1 - jnp.cos(ang)) * (K_ @ K_)
    z_low = jnp.min(jnp.where(m, p[:, 2], jnp.inf))
    p = p @ R_t.T
    c = R_t @ c
    shift = jnp.min(jnp.where(m, p[:, 2], jnp.inf)) - z_low
    p = p.at[:, 2].add(-shift)
    c = c.at[2].add(-shift)
    # Object pose on the plane: yaw about the vertical through the centre, then translation.
    yaw = pert.sigma_yaw * jax.random.normal(k[3], (), p.dtype)
    t = pert.sigma_xy * jax.random.normal(k[4], (2,), p.dtype)
    R_y = geometry.rot_z(yaw)
    p = (p - c) @ R_y.T + c
    shift_xy = jnp.concatenate([t, jnp.zeros(1)])
    p, c = p + shift_xy, c + shift_xy
    # Dropout and partial view (masks only).
    keep = jax.random.uniform(k[5], m.shape) >= pert.dropout
    psi = jax.random.uniform(k[6], (), p.dtype, 0.0, 2 * jnp.pi)
    u = jnp.stack([jnp.cos(psi), jnp.sin(psi)])
    cut = ((p[:, :2] - c[:2]) @ u) > pert.partial_offset * oc.radius
    apply_cut = jax.random.uniform(k[7], ()) < pert.partial_prob
    m_new = m & keep & ~(apply_cut & cut)
    m_new = jnp.where(m_new.sum() >= MIN_KEPT, m_new, m)
    # Centre: moved rigidly, plus the centroid change caused by the lost points.
    w0, w1 = m.astype(p.dtype), m_new.astype(p.dtype)
    cen0 = (p * w0[:, None]).sum(0) / jnp.maximum(w0.sum(), 1.0)
    cen1 = (p * w1[:, None]).sum(0) / jnp.maximum(w1.sum(), 1.0)
    c = c + (cen1 - cen0)
    p = jnp.where(m_new[:, None], p, c)
    return p, m_new, c


def sample_scenarios(
    key: Array, oc: cloud_lib.ObjectCloud, pert: Perturbation, n_samples: int, config: ModelConfig
) -> Scenarios:
    """K perturbed scenarios of a prepared cloud (see the module doc), footprints included.

    Args:
      key: PRNG key.
      oc: the nominal cloud in P (``cloud.prepare``).
      pert: the :class:`Perturbation`.
      n_samples: K (static).
      config: static model configuration (footprint raster).

    Returns:
      :class:`Scenarios` with a leading K axis.

    Example:
      Traced with ``jax.eval_shape``, not compiled (``robust_evaluate`` shows a real run):

      >>> import jax, jax.numpy as jnp, numpy as np
      >>> g = np.linspace(-0.02, 0.02, 4)  # a 40 mm cube of 64 points
      >>> cube = np.stack(np.meshgrid(g, g, g + 0.02), -1).reshape(-1, 3)
      >>> oc = jax.jit(cloud_lib.prepare, static_argnames="n_points")(cube, jnp.array([0.0, 0.0, 1.0]),
      ...                                                              n_points=64)
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> sc = jax.eval_shape(lambda key: sample_scenarios(key, oc, Perturbation.default(), 3, cfg),
      ...                     jax.random.key(0))
      >>> sc.points_plane.shape, sc.mask.shape, sc.footprint.occupancy.shape
      ((3, 64, 3), (3, 64), (3, 32, 32))
    """
    keys = jax.random.split(key, n_samples)
    p, m, c = jax.vmap(_one_scenario, in_axes=(0, None, None))(keys, oc, pert)
    fps = jax.vmap(lambda pi, mi: obj_lib.footprint(pi, mi, config))(p, m)
    radius = jnp.broadcast_to(oc.radius, (n_samples,))
    return Scenarios(points_plane=p, mask=m, center_plane=c, radius=radius, footprint=fps)


def scenario_fitness(
    x: Array,
    scen: Scenarios,
    hand: HandParams,
    config: ModelConfig,
    objective: str = "fo2",
    obstacles: Array | None = None,
) -> Array:
    """(K,) exact fitness of one x (5,) (rad, m) on every scenario (vmapped).

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad), fixed in P.
      scen: the :class:`Scenarios` (leading K axis).
      hand: the hand.
      config: static model configuration.
      objective: ``"fo1"`` or ``"fo2"`` (static).
      obstacles: optional (K_obs, 4) obstacle planes in P.

    Returns:
      (K,) exact fitness on each scenario (``objective.evaluate_one``).

    Example:
      Traced with ``jax.eval_shape``, not compiled (``robust_evaluate`` shows a real run):

      >>> import jax, jax.numpy as jnp
      >>> from scoopjax.model.objective import Footprint
      >>> fps = Footprint(occupancy=jnp.ones((3, 32, 32)), origin=jnp.full((3, 2), -0.02),
      ...                 cell=jnp.full(3, 1.25e-3), closing_radius=jnp.full(3, 2.5e-3))
      >>> sc = Scenarios(jnp.zeros((3, 64, 3)), jnp.ones((3, 64), bool), jnp.zeros((3, 3)),
      ...                jnp.full(3, 0.03), fps)
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> jax.eval_shape(lambda x: scenario_fitness(x, sc, HandParams(), cfg), jnp.zeros(5)).shape
      (3,)
    """

    def one(p, m, c, r, fp):
        return obj_lib.evaluate_one(x, p, m, c, r, fp, hand, config, objective, obstacles).fitness

    return jax.vmap(one)(scen.points_plane, scen.mask, scen.center_plane, scen.radius, scen.footprint)


def _population_scenario_fitness(X, scen: Scenarios, hand, config, objective, obstacles) -> Array:
    """(P, K) exact fitness of a population X (P, 5) on every scenario: one scenario at a time
    (``lax.map``), each with ``objective.evaluate_batch`` over the whole population, so its
    shortcuts see one cloud at a time (under a vmap over scenarios they would run every branch)."""

    def one(s):
        p, m, c, r, fp = s
        return obj_lib.evaluate_batch(X, p, m, c, r, fp, hand, config, objective, obstacles).fitness

    return jax.lax.map(one, (scen.points_plane, scen.mask, scen.center_plane, scen.radius, scen.footprint)).T


def population_fitness(scen: Scenarios, problem: Problem, hand: HandParams, objective: str,
                       rconfig: RobustConfig):
    """X (P, 5) → (P,) robust fitness: the mean (or lower quantile) over the scenarios.

    Args:
      scen: the :class:`Scenarios` (drawn once per plan: common random numbers).
      problem: the nominal problem (its obstacles and config).
      hand: the hand; objective: ``"fo1"`` or ``"fo2"`` (static).
      rconfig: :class:`RobustConfig` (the statistic and its quantile).

    Returns:
      A function of the population X (P, 5) (rad, m) for ``planning_core.search``.

    Example:
      Traced with ``jax.eval_shape``, not compiled (``robust_evaluate`` shows a real run):

      >>> import scoopjax
      >>> v = np.random.default_rng(0).normal(size=(100, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> def run(X):
      ...     pr = scoopjax.Problem.build(ball, [0, 0, 1], config=cfg)
      ...     scen = sample_scenarios(jax.random.key(0), pr.cloud, Perturbation.default(), 3, cfg)
      ...     return population_fitness(scen, pr, DEFAULT_HAND, "fo2", RobustConfig(n_samples=3))(X)
      >>> jax.eval_shape(run, jnp.zeros((4, 5))).shape
      (4,)
    """

    def fitness(X):
        F = _population_scenario_fitness(X, scen, hand, problem.config, objective, problem.obstacles_plane)  # (P, K)
        return jnp.mean(F, axis=1) if rconfig.statistic == "mean" else jnp.quantile(F, rconfig.quantile, axis=1)

    return fitness


def _stats(f: Array, nominal: Array, q: float) -> RobustStats:
    return RobustStats(
        nominal=nominal,
        mean=jnp.mean(f),
        quantile=jnp.quantile(f, q),
        std=jnp.std(f),
        success=jnp.mean((f > 0).astype(jnp.float32)),
    )


@pytree_dataclass
class RobustPlan:
    """A plan and its robustness report.

    Built by :func:`robust_plan`.

    Example:
      >>> import jax.numpy as jnp
      >>> z = jnp.zeros(())
      >>> st = RobustStats(nominal=z + 0.5, mean=z + 0.25, quantile=z, std=z + 0.25, success=z + 0.5)
      >>> rp = RobustPlan(plan=None, stats=st, stats_heldout=st)  # plan: a scoopjax.Plan in practice
      >>> float(rp.stats.mean), float(rp.stats_heldout.success)
      (0.25, 0.5)
    """

    plan: Plan
    """The plan (its ``fitness`` is the NOMINAL exact fitness at x)."""
    stats: RobustStats
    """Fitness over the scenarios the search optimised on."""
    stats_heldout: RobustStats
    """Fitness over fresh scenarios drawn with another key (an unbiased estimate)."""


def _robust_plan_core(key, problem, lo, hi, hand, pert, *, search, objective, robust, rconfig):
    k_s, k_ga, k_h = jax.random.split(key, 3)
    config = problem.config
    scen = sample_scenarios(k_s, problem.cloud, pert, rconfig.n_samples, config)
    held = sample_scenarios(k_h, problem.cloud, pert, rconfig.n_samples, config)
    if robust:
        population = population_fitness(scen, problem, hand, objective, rconfig)
    else:
        population = lambda X: core.fitness_batch(problem, hand, objective)(X).fitness
    res, x = core.search(k_ga, population, lo, hi, search=search)
    ev = core.fitness_one(problem, hand, objective)(x)
    p = core.make_plan(problem, x, ev, hand, res, res.evaluations)
    obs_p = problem.obstacles_plane
    st = _stats(scenario_fitness(x, scen, hand, config, objective, obs_p), ev.fitness, rconfig.quantile)
    sh = _stats(scenario_fitness(x, held, hand, config, objective, obs_p), ev.fitness, rconfig.quantile)
    return RobustPlan(plan=p, stats=st, stats_heldout=sh)


_robust_plan_jit = jax.jit(_robust_plan_core, static_argnames=("search", "objective", "robust", "rconfig"))


def _robust_eval_core(key, x, problem, hand, pert, *, objective, rconfig):
    config, obs_p = problem.config, problem.obstacles_plane
    scen = sample_scenarios(key, problem.cloud, pert, rconfig.n_samples, config)
    fit_one = core.fitness_one(problem, hand, objective)

    def one(xi):
        return _stats(scenario_fitness(xi, scen, hand, config, objective, obs_p), fit_one(xi).fitness,
                      rconfig.quantile)

    return jax.vmap(one)(x)


_robust_eval_jit = jax.jit(_robust_eval_core, static_argnames=("objective", "rconfig"))


def robust_evaluate(
    key: Array,
    x: Any,
    cloud: Any,
    plane_normal: Any = None,
    *,
    perturbation: Perturbation | None = None,
    n_samples: int = 16,
    quantile: float = 0.1,
    objective: str = "fo2",
    hand: HandParams | None = None,
    config: ModelConfig | None = None,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
) -> RobustStats:
    """Nominal and robust fitness (mean, lower quantile, spread, success) of x over K scenarios.

    Args:
      key: PRNG key of the scenarios (the same key gives the same scenarios).
      x: (5,) or (P, 5) decision vectors (rad, rad, m, rad, rad).
      cloud: a prepared ``scoopjax.Problem``, or (M, 3) object points in the world (m);
        plane_normal: (3,) toward the object (with a cloud only).
      perturbation: :class:`Perturbation` (default :meth:`Perturbation.default`).
      n_samples: K (static); quantile: lower-quantile level (static).
      objective: ``"fo1"`` or ``"fo2"`` (a ``_robust`` suffix is accepted and ignored).
      hand, config, plane_offset, reference_axis, obstacles: as in ``scoopjax.evaluate``.

    Returns:
      :class:`RobustStats` (leading axis P for a batch of x).

    Example:
      >>> import jax, numpy as np, scoopjax
      >>> v = np.random.default_rng(0).normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> s = robust_evaluate(jax.random.key(0), np.radians([-30, 30, 0, 0, 0]), 0.0375 * v + [0, 0, 0.0375],
      ...                     [0, 0, 1], n_samples=4, config=scoopjax.ModelConfig(n_points=256))
      >>> bool(s.mean <= 1.0), bool(s.std >= 0)
      (True, True)
    """
    base, _ = obj_lib.parse_objective(objective, allow_robust=True)
    hand = DEFAULT_HAND if hand is None else hand
    pert = Perturbation.default() if perturbation is None else perturbation
    xs = check_x(x)
    single = xs.ndim == 1
    rconfig = RobustConfig(n_samples=n_samples, quantile=quantile)
    problem = as_problem(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis,
                         obstacles=obstacles, config=config)
    out = _robust_eval_jit(key, jnp.atleast_2d(xs), problem, hand, pert, objective=base, rconfig=rconfig)
    return jax.tree_util.tree_map(lambda a: a[0], out) if single else out


def robust_plan(
    cloud: Any,
    plane_normal: Any = None,
    *,
    key: Array | None = None,
    objective: str = "fo2_robust",
    perturbation: Perturbation | None = None,
    robust: RobustConfig | None = None,
    hand: HandParams | None = None,
    bounds: Bounds | None = None,
    config: ModelConfig | None = None,
    search: SearchConfig | None = None,
    plane_offset: float | None = None,
    reference_axis: Any = None,
    obstacles: Any = None,
) -> RobustPlan:
    """Plan with the GA on the robust fitness (``"fo2_robust"``/``"fo1_robust"``) or the nominal one.

    Every generation evaluates P × K exact fitnesses in one vmapped batch (K = ``robust.n_samples``
    scenarios drawn once from ``key``). With a nominal objective the search is the plain GA and
    only the report is robust, which makes nominal-vs-robust comparisons like for like.

    Args:
      cloud: a prepared ``scoopjax.Problem``, or (M, 3) object points in the world (m);
        plane_normal: (3,) toward the object (with a cloud only).
      key: PRNG key (default ``jax.random.key(0)``) for scenarios, GA and held-out scenarios.
      objective: ``"fo2_robust"``, ``"fo1_robust"``, ``"fo2"`` or ``"fo1"`` (static).
      perturbation: :class:`Perturbation` (default :meth:`Perturbation.default`).
      robust: :class:`RobustConfig` (K = 16, mean, 10 % quantile by default).
      hand, bounds, config, search, plane_offset, reference_axis, obstacles: as in ``scoopjax.plan``.

    Returns:
      :class:`RobustPlan`: the plan (nominal fitness), stats on the optimised scenarios and on
      held-out ones.

    Example:
      >>> import numpy as np, scoopjax
      >>> v = np.random.default_rng(0).normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> rp = robust_plan(0.0375 * v + [0, 0, 0.0375], [0, 0, 1], robust=RobustConfig(n_samples=2),
      ...                  config=scoopjax.ModelConfig(n_points=256), search=scoopjax.SearchConfig(max_generations=3))
      >>> rp.plan.x.shape
      (5,)
    """
    s = settings(objective, hand, config, search, bounds, allow_robust=True)
    pert = Perturbation.default() if perturbation is None else perturbation
    rconfig = RobustConfig() if robust is None else robust
    key = jax.random.key(0) if key is None else key
    problem = as_problem(cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis,
                         obstacles=obstacles, config=config)
    return _robust_plan_jit(key, problem, s.bounds.lower, s.bounds.upper, s.hand, pert, search=s.search,
                            objective=s.objective, robust=s.robust, rconfig=rconfig)
