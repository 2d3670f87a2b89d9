"""Public jit boundaries: :func:`evaluate` (x → fitness and contacts) and :func:`plan`.

Host-side validation happens here, before tracing; everything inside the jitted cores is pure JAX
with static shapes. A second call with the same point count and static config never recompiles.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax import cloud as cloud_lib
from scoopjax import geometry, objective as obj_lib, parallel, search as search_lib
from scoopjax.config import ModelConfig
from scoopjax.hand import HandParams, T_plane_hand
from scoopjax.search import SearchConfig
from scoopjax.types import Array, pytree_dataclass

DEFAULT_HAND = HandParams()
DEFAULT_CONFIG = ModelConfig()


@pytree_dataclass
class EvalResult:
    """What :func:`evaluate` returns (arrays gain a leading P for a batch of x).

    Example:
      >>> import jax, numpy as np
      >>> v = np.random.default_rng(0).normal(size=(64, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> xs = np.zeros((3, 5))
      >>> r = jax.eval_shape(lambda: evaluate(xs, ball, [0, 0, 1], config=ModelConfig(n_points=64)))
      >>> r.fitness.shape, r.contact_points.shape, r.T_world_hand.shape  # shapes only, nothing compiled
      ((3,), (3, 10, 3), (3, 4, 4))
    """

    fitness: Array
    """fo1 or fo2 (dimensionless; 0 for infeasible poses or grasps no finger touches)."""
    gii: Array
    """Grasp Isotropy Index (in the configured length unit; mm by default)."""
    area_ratio: Array
    """A_scoop / A_tot in [0, 1]."""
    feasible: Array
    """bool: the open hand reaches the pose without passing through the object."""
    contact_points: Array
    """(C, 3) contact positions in the world frame (m): finger links (right 1–4, left 1–4),
    support (scoop), palm; only those with ``contact_mask`` exist."""
    contact_normals: Array
    """(C, 3) contact normals in the world frame, pointing into the object."""
    contact_mask: Array
    """(C,) bool."""
    q: Array
    """(2, n) final flexion angles of the right and left finger (rad)."""
    T_world_hand: Array
    """(4, 4) pose of the hand frame H in the world (m)."""


def world_fields(ev: obj_lib.Evaluation, T_world_plane: Array, x: Array, hand: HandParams) -> dict[str, Array]:
    """The world-frame fields shared by :class:`EvalResult` and :class:`Plan` for one evaluation.

    Args:
      ev: the model's evaluation at ``x`` (contacts in the hand frame H).
      T_world_plane: (4, 4) pose of the plane frame P in the world (m).
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      hand: the hand.

    Returns:
      A dict with the fields of :class:`EvalResult`: contacts and normals in the world (m), the
      pose ``T_world_hand`` (4, 4), and the scalars and joint angles of ``ev``.

    Example:
      >>> import dataclasses, jax, jax.numpy as jnp
      >>> pts = jnp.zeros((64, 3)).at[:, 2].set(jnp.linspace(0.0, 0.05, 64))
      >>> fp = obj_lib.Footprint(occupancy=jnp.ones((4, 4)), origin=jnp.array([-0.02, -0.02]),
      ...                        cell=jnp.asarray(0.01), closing_radius=jnp.asarray(0.0))
      >>> def fields(x):
      ...     ev = obj_lib.evaluate_one(x, pts, jnp.ones(64, bool), jnp.zeros(3), jnp.asarray(0.03), fp,
      ...                               DEFAULT_HAND, ModelConfig(n_points=64))
      ...     return world_fields(ev, jnp.eye(4), x, DEFAULT_HAND)
      >>> f = jax.eval_shape(fields, jnp.zeros(5))  # shapes only, nothing compiled
      >>> sorted(f) == sorted(fld.name for fld in dataclasses.fields(EvalResult)), f["contact_points"].shape
      (True, (10, 3))
    """
    T = T_world_plane @ T_plane_hand(x, hand)
    c = ev.closure.contacts
    return dict(
        fitness=ev.fitness,
        gii=ev.gii,
        area_ratio=ev.area_ratio,
        feasible=ev.feasible,
        contact_points=geometry.transform(T, c.points_h),
        contact_normals=c.normals_h @ T[:3, :3].T,
        contact_mask=c.mask,
        q=ev.closure.q,
        T_world_hand=T,
    )


def prepare_problem(pts, n, off, ref, obs, config: ModelConfig, mask=None):
    """Traced set-up shared by every jitted core: the cloud in P, its footprint, obstacles in P.

    Args:
      pts: (M, 3) validated world cloud (m); n: (3,) unit plane normal in the world;
      off: () plane offset (m) or None (the lowest point along n);
      ref: (3,) world reference axis for γ = 0, or None; obs: (K, 4) world obstacle planes
      [n, c] (free where n·p ≥ c); config: static config (``n_points`` fixes N);
      mask: optional (M,) bool validity.

    Returns:
      ``(ObjectCloud, Footprint, (K, 4) obstacle planes in P)``, the cloud resampled to N points.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> v = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + np.float32([0, 0, 0.03])
      >>> cfg = ModelConfig(n_points=64, area_grid=32)
      >>> prep = lambda p: prepare_problem(p, jnp.array([0.0, 0.0, 1.0]), None, None, jnp.zeros((1, 4)), cfg)
      >>> oc, fp, obs = jax.eval_shape(prep, ball)  # shapes only, nothing compiled
      >>> oc.points_plane.shape, fp.occupancy.shape, obs.shape
      ((64, 3), (32, 32), (1, 4))
    """
    oc = cloud_lib.prepare(pts, n, n_points=config.n_points, plane_offset=off, reference_axis=ref, mask=mask)
    fp = obj_lib.footprint(oc.points_plane, oc.mask, config)
    return oc, fp, obj_lib.obstacles_to_plane(obs, oc.R_world_plane, oc.origin_world)


def _prepare_inputs(cloud, plane_normal, plane_offset, reference_axis, obstacles, config):
    pts, n = cloud_lib.validate(
        cloud, plane_normal, plane_offset=plane_offset, reference_axis=reference_axis
    )
    obs = cloud_lib.validate_obstacles(obstacles)
    off = None if plane_offset is None else np.float32(plane_offset)
    ref = None if reference_axis is None else np.asarray(reference_axis, np.float32)
    return pts, n, off, ref, obs


def _check_x(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    if x.shape[-1] != 5 or x.ndim not in (1, 2):
        raise ValueError(f"x must have shape (5,) or (P, 5), got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("x contains NaN or inf")
    if np.abs(x[..., 2]).max(initial=0) > 1.0:
        raise ValueError("x[2] (d) is larger than 1 m: give d in metres, not millimetres")
    if np.abs(x[..., [0, 1, 3, 4]]).max(initial=0) > 2 * np.pi + 1e-3:
        raise ValueError("angles in x exceed 2π: give θR, θL, γ, α in radians, not degrees")
    return x


@functools.partial(jax.jit, static_argnames=("config", "objective"))
def _evaluate_core(x, pts, n, off, ref, obs, hand, *, config, objective):
    oc, fp, obs_p = prepare_problem(pts, n, off, ref, obs, config)

    def rows(X):
        ev = obj_lib.evaluate_batch(X, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, hand, config,
                                    objective, obs_p)
        return EvalResult(**jax.vmap(lambda e, xi: world_fields(e, oc.T_world_plane, xi, hand))(ev, X))

    return parallel.split_leading(rows, x.shape[0])(x)


def evaluate(
    x: Any,
    cloud: Any,
    plane_normal: Any,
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
      cloud: (M, 3) object points in the world frame (m).
      plane_normal: (3,) sliding-plane normal in the world, out of the surface toward the object.
      objective: ``"fo1"`` (GII) or ``"fo2"`` (GII + A_scoop/A_tot).
      hand: hand dimensions (default ``HandParams()``).
      config: static model configuration (default ``ModelConfig()``).
      plane_offset: plane offset c of n·p = c (m); default: the lowest cloud point along n.
      reference_axis: (3,) world axis fixing γ = 0 (default: world x, or y if x ∥ n).
      obstacles: extra planes the fingers must not cross: (K, 4) rows [n, c] in the world (free
        side n·p ≥ c) or a list of (normal, point) pairs.

    Returns:
      :class:`EvalResult` (leading axis P when ``x`` is a batch).

    Example:
      >>> import numpy as np
      >>> rng = np.random.default_rng(0)
      >>> v = rng.normal(size=(512, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> ball = 0.0375 * v + [0.0, 0.0, 0.0375]
      >>> r = evaluate(np.radians([-30, 30, 0, 0, 0]), ball, [0, 0, 1])
      >>> bool(r.fitness > 0), r.contact_points.shape
      (True, (10, 3))
    """
    hand = DEFAULT_HAND if hand is None else hand
    config = DEFAULT_CONFIG if config is None else config
    if objective not in obj_lib.OBJECTIVES:
        raise ValueError(f"objective must be one of {obj_lib.OBJECTIVES}, got {objective!r}")
    xs = _check_x(x)
    single = xs.ndim == 1
    pts, n, off, ref, obs = _prepare_inputs(cloud, plane_normal, plane_offset, reference_axis, obstacles, config)
    out = _evaluate_core(
        jnp.atleast_2d(xs), pts, n, off, ref, obs, hand, config=config, objective=objective
    )
    if single:
        out = jax.tree_util.tree_map(lambda a: a[0], out)
    return out


# --------------------------------------------------------------------------------------------
# Planning
# --------------------------------------------------------------------------------------------


VARIABLES = ("theta_r", "theta_l", "d", "gamma", "alpha")
"""Names of the decision variables, in order."""


@pytree_dataclass
class Bounds:
    """Box bounds of x = [θR, θL, d, γ, α] (rad, rad, m, rad, rad); traced: changing them never
    recompiles.

    Example:
      >>> import jax.numpy as jnp
      >>> b = Bounds(lower=jnp.array([-3.0, 0.0, 0.0, -1.0, -0.3]), upper=jnp.array([0.0, 3.0, 0.05, 1.0, 0.3]))
      >>> round(float(b.upper[2]), 3), check_bounds(b) is b  # d ≤ 5 cm
      (0.05, True)
    """

    lower: Array
    """(5,) lower bounds."""
    upper: Array
    """(5,) upper bounds."""

    @staticmethod
    def default() -> "Bounds":
        """The defaults of SSG.md: θR ∈ [−180°, 0], θL ∈ [0, 180°], d ∈ [0, 80 mm],
        γ ∈ [−180°, 180°], α ∈ [−20°, 20°].

        Returns:
          :class:`Bounds` in SI units (rad, rad, m, rad, rad), (5,) float32 each.

        Example:
          >>> import numpy as np
          >>> b = Bounds.default()
          >>> np.degrees(np.asarray(b.lower)).round(1).tolist(), round(float(b.upper[2]), 3)
          ([-180.0, 0.0, 0.0, -180.0, -20.0], 0.08)
        """
        return Bounds(
            lower=jnp.array([-np.pi, 0.0, 0.0, -np.pi, -np.radians(20.0)], jnp.float32),
            upper=jnp.array([0.0, np.pi, 0.08, np.pi, np.radians(20.0)], jnp.float32),
        )

    def narrowed(self, **ranges: tuple[float, float]) -> "Bounds":
        """Copy with some variables' ranges replaced, e.g. ``narrowed(gamma=(-1.0, 2.6))`` (SI).

        Example:
          >>> b = Bounds.default().narrowed(d=(0.0, 0.03))
          >>> [round(float(v), 3) for v in (b.lower[2], b.upper[2])]
          [0.0, 0.03]
        """
        lo, hi = np.asarray(self.lower).copy(), np.asarray(self.upper).copy()
        for name, (a, b) in ranges.items():
            if name not in VARIABLES:
                raise ValueError(f"unknown variable {name!r}; expected one of {VARIABLES}")
            i = VARIABLES.index(name)
            lo[i], hi[i] = a, b
        return Bounds(lower=jnp.asarray(lo, jnp.float32), upper=jnp.asarray(hi, jnp.float32))


def check_bounds(bounds: Bounds) -> Bounds:
    """Host-side validation of bounds (finite, lower ≤ upper, SI units).

    Args:
      bounds: the bounds to check, (5,) lower and upper (rad, rad, m, rad, rad).

    Returns:
      ``bounds`` itself, unchanged.

    Raises:
      ValueError: wrong shapes, non-finite values, a lower bound above its upper bound, |d| above
        1 m (millimetres given), angles beyond 2π (degrees given) or a negative d.

    Example:
      >>> check_bounds(Bounds.default()) is not None
      True
      >>> check_bounds(Bounds.default().narrowed(d=(0.0, 80.0)))  # d in mm by mistake
      Traceback (most recent call last):
      ...
      ValueError: the d bound exceeds 1 m: give d in metres, not millimetres
    """
    lo, hi = np.asarray(bounds.lower, np.float64), np.asarray(bounds.upper, np.float64)
    if lo.shape != (5,) or hi.shape != (5,):
        raise ValueError("bounds must have 5 lower and 5 upper values")
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError("bounds must be finite")
    if (lo > hi).any():
        bad = [VARIABLES[i] for i in np.flatnonzero(lo > hi)]
        raise ValueError(f"lower bound above upper bound for {bad}")
    if max(abs(lo[2]), abs(hi[2])) > 1.0:
        raise ValueError("the d bound exceeds 1 m: give d in metres, not millimetres")
    if np.abs(np.r_[lo[[0, 1, 3, 4]], hi[[0, 1, 3, 4]]]).max() > 2 * np.pi + 1e-3:
        raise ValueError("angle bounds exceed 2π: give them in radians, not degrees")
    if lo[2] < 0:
        raise ValueError("d must be ≥ 0 (the object centre is on the scoop-tip side)")
    return bounds


@pytree_dataclass
class Plan:
    """A pre-grasp plan: the best x found and what the model says about it (SI units).

    Made by :func:`plan` (arrays gain a leading B from :func:`plan_batch`).

    Example:
      >>> import jax, numpy as np
      >>> v = np.random.default_rng(0).normal(size=(64, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> b, cfg = Bounds.default(), ModelConfig(n_points=64, area_grid=32)
      >>> p = jax.eval_shape(lambda: plan(ball, [0, 0, 1], bounds=b, config=cfg))  # shapes only
      >>> p.x.shape, p.contact_points.shape, p.history.shape  # history: 1 + max_generations
      ((5,), (10, 3), (11,))
    """

    x: Array
    """(5,) [θR, θL, d, γ, α] (rad, rad, m, rad, rad)."""
    fitness: Array
    """() fo1 or fo2 at x."""
    gii: Array
    """() Grasp Isotropy Index at x (length unit of the config; mm by default)."""
    area_ratio: Array
    """() A_scoop / A_tot at x."""
    feasible: Array
    """() bool."""
    contact_points: Array
    """(C, 3) contacts in the world (m): right links 1–4, left links 1–4, support, palm."""
    contact_normals: Array
    """(C, 3) contact normals in the world, into the object."""
    contact_mask: Array
    """(C,) bool."""
    q: Array
    """(2, n) closed finger flexion angles (rad)."""
    T_world_hand: Array
    """(4, 4) pre-grasp pose of the hand frame H in the world (m)."""
    plane_normal: Array
    """(3,) unit sliding-plane normal in the world."""
    object_center: Array
    """(3,) object centre (centroid) in the world (m)."""
    generations: Array
    """() generations run after the initial population."""
    evaluations: Array
    """() fitness evaluations."""
    history: Array
    """(max_generations + 1,) best fitness after each generation (NaN after the last)."""

    @property
    def grasp_found(self) -> Array:
        """() bool (or (B,) for a batch): the model found a grasp at x.

        True only when the pose is feasible, the fitness is positive and at least one finger link
        touches the object (support and palm contacts alone hold nothing). A plan where this is
        False must not be executed as a grasp; :attr:`no_grasp_reason` says why.

        Example:
          >>> import dataclasses, jax.numpy as jnp
          >>> shapes = dict(x=(5,), contact_points=(10, 3), contact_normals=(10, 3), contact_mask=(10,),
          ...               q=(2, 4), T_world_hand=(4, 4), plane_normal=(3,), object_center=(3,), history=(3,))
          >>> p = Plan(**{f.name: jnp.zeros(shapes.get(f.name, ())) for f in dataclasses.fields(Plan)})
          >>> p = dataclasses.replace(p, feasible=jnp.array(True), fitness=jnp.array(0.3),
          ...                         contact_mask=jnp.zeros(10, bool).at[8].set(True))  # support only
          >>> bool(p.grasp_found), bool(dataclasses.replace(p, contact_mask=p.contact_mask.at[1].set(True)).grasp_found)
          (False, True)
        """
        n_finger = 2 * self.q.shape[-1]
        finger = jnp.any(self.contact_mask[..., :n_finger], axis=-1)
        return jnp.logical_and(jnp.logical_and(self.feasible, self.fitness > 0), finger)

    @property
    def no_grasp_reason(self) -> str | list[str]:
        """Why the model found no grasp: ``""`` when :attr:`grasp_found`, else one of
        ``"infeasible"`` (the open hand would go through the object on its way to the pre-grasp
        pose), ``"no finger contact"`` (the closed fingers touch nothing) or ``"zero fitness"``.
        A list of reasons for a batch of plans.

        Example:
          >>> import dataclasses, jax.numpy as jnp
          >>> shapes = dict(x=(5,), contact_points=(10, 3), contact_normals=(10, 3), contact_mask=(10,),
          ...               q=(2, 4), T_world_hand=(4, 4), plane_normal=(3,), object_center=(3,), history=(3,))
          >>> p = Plan(**{f.name: jnp.zeros(shapes.get(f.name, ())) for f in dataclasses.fields(Plan)})
          >>> p = dataclasses.replace(p, feasible=jnp.array(True), fitness=jnp.array(0.3),
          ...                         contact_mask=jnp.zeros(10, bool).at[8].set(True))  # support only
          >>> p.no_grasp_reason, dataclasses.replace(p, feasible=jnp.array(False)).no_grasp_reason
          ('no finger contact', 'infeasible')
          >>> batch = jax.tree_util.tree_map(lambda v: jnp.stack([v, v]), p)
          >>> batch.no_grasp_reason, batch.grasp_found.shape
          (['no finger contact', 'no finger contact'], (2,))
        """
        a = jax.tree_util.tree_map(np.asarray, self)
        if a.x.ndim == 2:
            return [_index(self, i).no_grasp_reason for i in range(a.x.shape[0])]
        n_finger = 2 * a.q.shape[-1]
        if not bool(a.feasible):
            return "infeasible"
        if not a.contact_mask[:n_finger].any():
            return "no finger contact"
        if not float(a.fitness) > 0:
            return "zero fitness"
        return ""

    def to_dict(self) -> dict[str, Any] | list[dict[str, Any]]:
        """JSON-ready values: SI fields plus labelled degree and millimetre fields.

        Returns:
          A dict of Python floats, ints, bools, strings and lists: ``x`` (SI) with
          ``x_units``, ``theta_r_deg`` … ``alpha_deg`` and ``d_mm``, the scores, the existing
          contacts (``contact_points_m``, ``contact_kinds``), ``finger_q_deg``, the poses
          (``T_world_hand`` and ``pregrasp_pose``: ``position_m``, ``quaternion_wxyz`` — a unit
          Hamilton quaternion (w, x, y, z) of H's rotation in the world — and the 4 × 4
          ``matrix``), the verdict (``grasp_found``, ``no_grasp_reason``) and the finite part of
          the history (``best_fitness_per_generation``, ``initial_best_fitness``,
          ``improvement_over_initial``). A list of such dicts for a batched plan.

        Example:
          >>> import dataclasses, jax.numpy as jnp, numpy as np
          >>> shapes = dict(x=(5,), contact_points=(10, 3), contact_normals=(10, 3), contact_mask=(10,),
          ...               q=(2, 4), T_world_hand=(4, 4), plane_normal=(3,), object_center=(3,), history=(3,))
          >>> p = Plan(**{f.name: jnp.zeros(shapes.get(f.name, ())) for f in dataclasses.fields(Plan)})
          >>> p = dataclasses.replace(p, x=jnp.array([-np.pi / 4, np.pi / 4, 0.02, 0.0, 0.0]),
          ...                         contact_mask=jnp.zeros(10, bool).at[8].set(True), T_world_hand=jnp.eye(4))
          >>> d = p.to_dict()
          >>> round(d["theta_r_deg"], 1), round(d["d_mm"], 1), d["contact_kinds"], d["x_units"]
          (-45.0, 20.0, ['support'], 'rad, rad, m, rad, rad')
          >>> d["grasp_found"], d["no_grasp_reason"]  # support alone, and feasible is False here
          (False, 'infeasible')
          >>> d["pregrasp_pose"]["quaternion_wxyz"], d["pregrasp_pose"]["position_m"]  # H at the origin, unrotated
          ([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
          >>> [round(r["d_mm"], 1) for r in jax.tree_util.tree_map(lambda v: jnp.stack([v, v]), p).to_dict()]  # a batch
          [20.0, 20.0]
        """
        a = jax.tree_util.tree_map(np.asarray, self)
        if a.x.ndim == 2:  # a plan_batch result: one dict per problem
            return [_index(self, i).to_dict() for i in range(a.x.shape[0])]
        x = a.x.astype(float)
        hist = [float(v) for v in a.history if np.isfinite(v)]
        mask = a.contact_mask.astype(bool)
        return {
            "x": x.tolist(),
            "x_units": "rad, rad, m, rad, rad",
            "theta_r_deg": float(np.degrees(x[0])),
            "theta_l_deg": float(np.degrees(x[1])),
            "d_mm": float(x[2] * 1e3),
            "gamma_deg": float(np.degrees(x[3])),
            "alpha_deg": float(np.degrees(x[4])),
            "fitness": float(a.fitness),
            "gii": float(a.gii),
            "area_ratio": float(a.area_ratio),
            "feasible": bool(a.feasible),
            "grasp_found": bool(self.grasp_found),
            "no_grasp_reason": self.no_grasp_reason,
            "contact_points_m": a.contact_points[mask].astype(float).tolist(),
            "contact_kinds": [contact_names(a.q.shape[-1])[i] for i in np.flatnonzero(mask)],
            "finger_q_deg": np.degrees(a.q).astype(float).tolist(),
            "T_world_hand": a.T_world_hand.astype(float).tolist(),
            "pregrasp_pose": _pose_fields(a.T_world_hand),
            "plane_normal": a.plane_normal.astype(float).tolist(),
            "object_center_m": a.object_center.astype(float).tolist(),
            "generations": int(a.generations),
            "evaluations": int(a.evaluations),
            "best_fitness_per_generation": hist,
            "initial_best_fitness": hist[0] if hist else None,
            "improvement_over_initial": (hist[-1] - hist[0]) if hist else 0.0,
        }


def _pose_fields(T: np.ndarray) -> dict[str, Any]:
    """The pre-grasp pose of H for a robot: position, quaternion (w, x, y, z) and 4 × 4, world frame."""
    from scoopjax.trajectory import pose_dict  # host-side helper; no JAX

    d = pose_dict(T)
    return {"frame": "world", "position_m": d["position_m"], "quaternion_wxyz": d["quaternion_wxyz"],
            "matrix": d["T_world_hand"]}


def _index(plan: "Plan", i: int) -> "Plan":
    """Problem ``i`` of a batched :class:`Plan` (host-side)."""
    return jax.tree_util.tree_map(lambda v: v[i], plan)


def contact_names(n_phalanges: int) -> list[str]:
    """Names of the contact slots: right links, left links (proximal first), support, palm.

    Args:
      n_phalanges: links per finger (``HandParams.n_phalanges``).

    Returns:
      2·n + 2 names, in the order of the contact arrays of :class:`Plan` and :class:`EvalResult`.

    Example:
      >>> contact_names(2)
      ['finger_r1', 'finger_r2', 'finger_l1', 'finger_l2', 'support', 'palm']
    """
    return [f"finger_{side}{j + 1}" for side in "rl" for j in range(n_phalanges)] + ["support", "palm"]


def _plan_core(key, pts, mask, n, off, ref, obs, lo, hi, hand, refine_params=None, *, config, search, objective,
               refine=None, split_population=True, top_k=0, top_k_tolerance=0.02):
    oc, fp, obs_p = prepare_problem(pts, n, off, ref, obs, config, mask)
    span = hi - lo

    def fit_one(x):
        return obj_lib.evaluate_one(
            x, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, hand, config, objective, obs_p
        )

    def fitness_fn(u):
        f = lambda U: obj_lib.evaluate_batch(
            lo + U * span, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, hand, config, objective, obs_p
        ).fitness
        # The population's rows are independent: split them over the devices (one generation's
        # fitness is one call either way).
        return parallel.split_leading(f, u.shape[0])(u) if split_population else f(u)

    archive = max(8 * top_k, search.population_size) if top_k else 0
    res = search_lib.optimize(key, fitness_fn, 5, search, archive_size=archive)
    x = lo + res.best_u * span
    n_eval = res.evaluations
    if refine is not None:
        from scoopjax import refine as refine_lib  # refine builds on this module

        # fold_in leaves the GA's own random stream, hence refine=None plans, unchanged.
        x = refine_lib.refine_in_core(
            jax.random.fold_in(key, 1), x, oc, fp, obs_p, lo, hi, hand, refine_params,
            config=config, objective=objective, rconfig=refine,
        ).x
        n_eval = n_eval + refine.k * (refine.steps + 1)
    ev = fit_one(x)
    center = geometry.transform(oc.T_world_plane, oc.center_plane[None])[0]
    best = Plan(
        x=x,
        **world_fields(ev, oc.T_world_plane, x, hand),
        plane_normal=n,
        object_center=center,
        generations=res.generations,
        evaluations=n_eval,
        history=res.history,
    )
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
    evs = jax.vmap(fit_one)(xs)
    fields = jax.vmap(lambda e, xi: world_fields(e, oc.T_world_plane, xi, hand))(evs, xs)
    bk = lambda v: jnp.broadcast_to(v, (top_k,) + jnp.shape(v))
    cands = Plan(x=xs, **fields, plane_normal=bk(n), object_center=bk(center), generations=bk(res.generations),
                 evaluations=bk(n_eval), history=bk(res.history))
    cands = jax.tree_util.tree_map(lambda c, b: c.at[0].set(b), cands, best)  # slot 0 is the plan, bit for bit
    return cands, count


_STATIC = ("config", "search", "objective")
_plan_jit = jax.jit(_plan_core, static_argnames=_STATIC + ("refine", "split_population", "top_k", "top_k_tolerance"))


def _plan_batch_core(keys, pts, mask, n, off, ref, obs, lo, hi, hand, *, config, search, objective, batch_size,
                     hand_batched=False):
    # The problems are split over the devices; on each, lax.map runs them one after the other, or
    # vmaps chunks of ``batch_size`` problems, all inside this one compiled call. With
    # ``hand_batched`` the hand's leaves carry a leading axis B too (one design per problem) and
    # are mapped with the problems.
    B = keys.shape[0]
    local = B // parallel.device_count() if B % parallel.device_count() == 0 else B
    chunk = min(batch_size, local)
    if chunk > 1:  # vmapped problems: evaluate_batch's switches would run every branch
        config = dataclasses.replace(config, slab_tiers=(), area_tiers=())

    def one(args):
        k, p, m, nn = args[:4]
        h = args[4] if hand_batched else hand
        return _plan_core(k, p, m, nn, off, ref, obs, lo, hi, h, config=config, search=search, objective=objective,
                          split_population=False)

    if chunk > 1:
        run = lambda args: jax.lax.map(one, args, batch_size=chunk)
    else:  # no batch_size: lax.map would vmap chunks of one, and batch the switches all the same
        run = lambda args: jax.lax.map(one, args)
    return parallel.split_leading(run, B)((keys, pts, mask, n) + ((hand,) if hand_batched else ()))


_plan_batch_jit = jax.jit(_plan_batch_core, static_argnames=_STATIC + ("batch_size", "hand_batched"))


def _resolve_settings(objective, hand, config, search, bounds):
    """Defaults for the optional settings, validated on the host."""
    if objective not in obj_lib.OBJECTIVES:
        raise ValueError(f"objective must be one of {obj_lib.OBJECTIVES}, got {objective!r}")
    hand = DEFAULT_HAND if hand is None else hand
    config = DEFAULT_CONFIG if config is None else config
    search = SearchConfig() if search is None else search
    bounds = check_bounds(Bounds.default() if bounds is None else bounds)
    return hand, config, search, bounds


def _default_key(key):
    return jax.random.key(0) if key is None else key


def plan(
    cloud: Any,
    plane_normal: Any,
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
    top_k: int | None = None,
    top_k_tolerance: float = 0.02,
) -> Plan:
    """Plan the SSG's pre-grasp configuration for an object cloud and a sliding plane.

    Runs the paper's genetic algorithm (or another evosax algorithm, ``search.algorithm``) on
    fo1 or fo2 inside one compiled call; the same key gives the same plan, bit for bit, and a
    second call with the same point count and static configs does not recompile.

    Args:
      cloud: (M, 3) object points in the world frame (m).
      plane_normal: (3,) normal of the surface the scoop slides on (table, wall, another object's
        face…), pointing out of it toward the object.
      key: PRNG key (default ``jax.random.key(0)``).
      objective: ``"fo2"`` (GII + A_scoop/A_tot, the paper's) or ``"fo1"`` (GII).
      hand: hand dimensions (default ``HandParams()``).
      bounds: bounds of x (default ``Bounds.default()``; narrow γ to the arm's reach, d near a
        second wall).
      config: static model configuration.
      search: static search configuration (population 50, ≤ 10 generations by default).
      plane_offset: offset c of the plane n·p = c (m); default the lowest cloud point along n.
      reference_axis: (3,) world axis that fixes γ = 0 (e.g. toward the robot base).
      obstacles: extra planes the fingers must not cross ((K, 4) rows [n, c], free n·p ≥ c, or
        (normal, point) pairs), e.g. a wall next to the object or a box's walls.
      refine: opt-in gradient refinement of the GA's best x on the smooth surrogate
        (``scoopjax.refine``): ``True`` for ``RefineConfig()``, or a ``RefineConfig``. The result
        is kept only where the exact fitness improved; it compiles once more per config.
      top_k: K ≥ 1 to get up to K ranked, distinct candidates instead of one plan: a batched
        :class:`Plan` (leading axis K' ≤ K, fewer when the search saw fewer distinct points)
        whose first entry is the plan ``top_k=None`` returns, bit for bit, followed by the best
        other points the search evaluated, fitness descending. Compiles once more per K.
      top_k_tolerance: two candidates are distinct when at least one variable differs by more
        than this fraction of its bound range (static; default 2 %).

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
    hand, config, search, bounds = _resolve_settings(objective, hand, config, search, bounds)
    pts, n, off, ref, obs = _prepare_inputs(cloud, plane_normal, plane_offset, reference_axis, obstacles, config)
    # Resample on the host, with the same indices ``cloud.prepare`` would use inside: the compiled
    # program then depends on ``config.n_points`` only, not on the file's point count.
    idx, mask = cloud_lib.resample_indices(len(pts), config.n_points)
    pts = pts[idx]
    if top_k is not None and not (isinstance(top_k, (int, np.integer)) and not isinstance(top_k, bool) and top_k >= 1):
        raise ValueError(f"top_k must be a positive integer or None, got {top_k!r}")
    if not (0.0 <= float(top_k_tolerance) < 1.0):
        raise ValueError(f"top_k_tolerance must be in [0, 1) (a fraction of each bound range), got {top_k_tolerance!r}")
    rconfig, rparams = None, None
    if refine is not None and refine is not False:
        from scoopjax import refine as refine_lib

        rconfig = refine_lib.RefineConfig() if refine is True else refine
        if not isinstance(rconfig, refine_lib.RefineConfig):
            raise ValueError(f"refine must be None, True or a RefineConfig, got {refine!r}")
        rparams = refine_lib.RefineParams.default()
    if rconfig is None and top_k is None:  # the command line's trace-free path (scoopjax.cache)
        out = _plan_aot(_default_key(key), pts, mask, n, off, ref, obs, bounds, hand, config, search, objective)
        if out is not None:
            return out
    extra = {} if top_k is None else dict(top_k=int(top_k), top_k_tolerance=float(top_k_tolerance))
    out = _plan_jit(
        _default_key(key), pts, mask, n, off, ref, obs, bounds.lower, bounds.upper, hand, rparams,
        config=config, search=search, objective=objective, refine=rconfig, **extra,
    )
    if top_k is None:
        return out
    cands, count = out
    return jax.tree_util.tree_map(lambda v: v[: int(count)], cands)


def _plan_aot(key, pts, mask, n, off, ref, obs, bounds, hand, config, search, objective):
    """:func:`plan`'s core through ``scoopjax.cache.aot_call`` (None when the cache is off)."""
    from scoopjax import cache

    if cache._AOT_DIR is None:
        return None
    impl = jax.random.key_impl(key)

    def core(kd, pts, mask, n, off, ref, obs, lo, hi, hand):
        return _plan_core(jax.random.wrap_key_data(kd, impl=impl), pts, mask, n, off, ref, obs, lo, hi, hand,
                          config=config, search=search, objective=objective)

    treedef = jax.tree_util.tree_structure(Plan(**{f.name: 0 for f in dataclasses.fields(Plan)}))
    args = (jax.random.key_data(key), pts, mask, n, off, ref, obs, bounds.lower, bounds.upper, hand)
    return cache.aot_call("plan", core, args, repr((str(impl), config, search, objective)), treedef)


def plan_batch(
    clouds: Any,
    plane_normals: Any,
    *,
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
      clouds: a sequence of B clouds ((M_b, 3) each, m, world frame); each is resampled on the host
        to ``config.n_points`` points (strided, or padded with a mask).
      plane_normals: (3,) for all, or (B, 3).
      keys: (B,) PRNG keys (default ``jax.random.split(jax.random.key(0), B)``): pass the same
        cloud B times with different keys to get B seeds.
      objective, hand, bounds, config, search, reference_axis, obstacles: as in :func:`plan`
        (shared by all problems; plane offsets are the lowest point of each cloud). ``hand`` may
        also be a batch of B designs, one per problem: a :class:`HandParams` whose traced leaves
        all have shape (B,) (e.g. ``jax.tree.map(lambda *v: jnp.stack(v), *designs)``; the
        static phalanx count and flexion limit are shared). Other design values of the same
        shapes reuse the compiled program.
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
    hand, config, search, bounds = _resolve_settings(objective, hand, config, search, bounds)
    clouds = list(clouds)
    if not clouds:
        raise ValueError("plan_batch needs at least one cloud")
    B = len(clouds)
    normals = np.asarray(plane_normals, np.float32)
    normals = np.broadcast_to(normals, (B, 3)) if normals.ndim == 1 else normals
    if normals.shape != (B, 3):
        raise ValueError(f"plane_normals must be (3,) or ({B}, 3), got {normals.shape}")
    P, M, N = [], [], []
    for i, (c, nrm) in enumerate(zip(clouds, normals)):
        try:
            pts, n = cloud_lib.validate(c, nrm, reference_axis=reference_axis)
        except ValueError as e:
            raise ValueError(f"cloud {i}: {e}") from None
        idx, m = cloud_lib.resample_indices(len(pts), config.n_points)
        P.append(pts[idx])
        M.append(m)
        N.append(n)
    obs = cloud_lib.validate_obstacles(obstacles)
    ref = None if reference_axis is None else np.asarray(reference_axis, np.float32)
    keys = jax.random.split(jax.random.key(0), B) if keys is None else keys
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
    P, M, N = P + [P[-1]] * pad, M + [M[-1]] * pad, N + [N[-1]] * pad
    keys = jnp.concatenate([keys, jnp.repeat(keys[-1:], pad, axis=0)]) if pad else keys
    if hand_batched:
        hand = jax.tree.map(lambda v: jnp.asarray(v, jnp.float32), hand)
        if pad:
            hand = jax.tree.map(lambda v: jnp.concatenate([v, jnp.repeat(v[-1:], pad)]), hand)
    out = _plan_batch_jit(
        keys, np.stack(P), np.stack(M), np.stack(N), None, ref, obs, bounds.lower, bounds.upper, hand,
        config=config, search=search, objective=objective, batch_size=min(batch_size, B),
        **({"hand_batched": True} if hand_batched else {}),
    )
    return jax.tree.map(lambda a: a[:B], out) if pad else out
