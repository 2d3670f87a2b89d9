"""What planning returns and what it searches over: the decision variables x, their bounds, and
the result types :class:`Plan` and :class:`EvalResult` (world frame, SI units).

A lower module shared by the planner (``scoopjax.planning.planner``, ``scoopjax.planning.refine``,
``scoopjax.planning.robust``) and host tools; it holds no search and no jit boundary. Host-side checks of
bounds and of x live here too (:func:`check_bounds`, :func:`check_x`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax.model import geometry
from scoopjax.model import objective as obj_lib
from scoopjax.model.hand import HandParams, T_plane_hand
from scoopjax.types import Array, batch_length, pytree_dataclass

VARIABLES = ("theta_r", "theta_l", "d", "gamma", "alpha")
"""Names of the decision variables, in order."""

X_UNITS = "rad, rad, m, rad, rad"
"""Units of x = [θR, θL, d, γ, α]."""

X_BOUNDS = (
    (-math.pi, 0.0),
    (0.0, math.pi),
    (0.0, 0.080),
    (-math.pi, math.pi),
    (-math.radians(20.0), math.radians(20.0)),
)
"""The default bounds of x = [θR, θL, d, γ, α] as five (lower, upper) pairs (rad, rad, m, rad, rad;
docs/model.md): θR ∈ [−180°, 0], θL ∈ [0, 180°], d ∈ [0, 80 mm], γ ∈ [−180°, 180°],
α ∈ [−20°, 20°]. The one home of these numbers: :meth:`Bounds.default` (the planner's, float32)
and the simulator's check of a plan's x are both built from it."""

@pytree_dataclass
class EvalResult:
    """What :func:`evaluate` returns (arrays gain a leading P for a batch of x).

    Example:
      >>> import jax, numpy as np
      >>> from scoopjax.model.config import ModelConfig
      >>> v = np.random.default_rng(0).normal(size=(64, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> xs = np.zeros((3, 5))
      >>> from scoopjax import evaluate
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

    def __len__(self) -> int:
        """Number of x evaluated (a batch: :func:`evaluate` of (P, 5)); a single x has no length.

        Example:
          >>> import jax, jax.numpy as jnp
          >>> r = EvalResult(*[jnp.zeros((4,) + s) for s in ((), (), (), (), (10, 3), (10, 3), (10,), (2, 4), (4, 4))])
          >>> len(r), float(r[2].fitness), r[1:3].fitness.shape
          (4, 0.0, (2,))
        """
        return batch_length(self.fitness, 0, "EvalResult")

    def __getitem__(self, i: Any) -> "EvalResult":
        """Result ``i`` (or a slice) of a batch of evaluations (example: :meth:`__len__`'s)."""
        batch_length(self.fitness, 0, "EvalResult")
        return jax.tree_util.tree_map(lambda v: v[i], self)

    def __iter__(self):
        """The results of a batch in order (a single result raises TypeError)."""
        return (self[i] for i in range(len(self)))

    def __bool__(self) -> bool:
        """Always True, as :meth:`Plan.__bool__`."""
        return True

    def to_dict(self) -> dict[str, Any] | list[dict[str, Any]]:
        """JSON-ready values (SI, plus labelled degree fields): fitness, gii, area_ratio, feasible,
        the existing contacts (``contact_points_m``, ``contact_kinds``), ``finger_q_deg`` and
        ``T_world_hand``; a list of such dicts for a batch.

        Example:
          >>> import jax.numpy as jnp
          >>> r = EvalResult(*[jnp.zeros(s) for s in ((), (), (), (), (10, 3), (10, 3), (10,), (2, 4), (4, 4))])
          >>> d = r.to_dict(); d["fitness"], d["feasible"], d["contact_kinds"], len(d["T_world_hand"])
          (0.0, False, [], 4)
        """
        a = jax.tree_util.tree_map(np.asarray, self)
        if a.fitness.ndim == 1:
            return [self[i].to_dict() for i in range(a.fitness.shape[0])]
        mask = a.contact_mask.astype(bool)
        return {
            "fitness": float(a.fitness),
            "gii": float(a.gii),
            "area_ratio": float(a.area_ratio),
            "feasible": bool(a.feasible),
            "contact_points_m": a.contact_points[mask].astype(float).tolist(),
            "contact_kinds": [contact_names(a.q.shape[-1])[i] for i in np.flatnonzero(mask)],
            "finger_q_deg": np.degrees(a.q).astype(float).tolist(),
            "T_world_hand": a.T_world_hand.astype(float).tolist(),
        }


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
      >>> from scoopjax.model.config import ModelConfig
      >>> pts = jnp.zeros((64, 3)).at[:, 2].set(jnp.linspace(0.0, 0.05, 64))
      >>> fp = obj_lib.Footprint(occupancy=jnp.ones((4, 4)), origin=jnp.array([-0.02, -0.02]),
      ...                        cell=jnp.asarray(0.01), closing_radius=jnp.asarray(0.0))
      >>> def fields(x):
      ...     ev = obj_lib.evaluate_one(x, pts, jnp.ones(64, bool), jnp.zeros(3), jnp.asarray(0.03), fp,
      ...                               HandParams(), ModelConfig(n_points=64))
      ...     return world_fields(ev, jnp.eye(4), x, HandParams())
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



def check_x(x: Any) -> np.ndarray:
    """Host-side check of decision vectors: shape (5,) or (P, 5), finite, SI units.

    Args:
      x: (5,) or (P, 5) decision vectors [θR, θL, d, γ, α] (rad, rad, m, rad, rad).

    Returns:
      ``x`` as a float32 NumPy array.

    Raises:
      ValueError: a wrong shape, NaN or inf, d above 1 m (millimetres given) or angles beyond 2π
        (degrees given).

    Example:
      >>> check_x([0.0, 0.0, 0.02, 0.0, 0.0]).dtype
      dtype('float32')
      >>> check_x([0.0, 0.0, 20.0, 0.0, 0.0])
      Traceback (most recent call last):
      ...
      ValueError: x[2] (d) is larger than 1 m: give d in metres, not millimetres
    """
    x = np.asarray(x, dtype=np.float32)
    if x.shape[-1:] != (5,) or x.ndim not in (1, 2):
        raise ValueError(f"x must have shape (5,) or (P, 5), got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("x contains NaN or inf")
    if np.abs(x[..., 2]).max(initial=0) > 1.0:
        raise ValueError("x[2] (d) is larger than 1 m: give d in metres, not millimetres")
    if np.abs(x[..., [0, 1, 3, 4]]).max(initial=0) > 2 * np.pi + 1e-3:
        raise ValueError("angles in x exceed 2π: give θR, θL, γ, α in radians, not degrees")
    return x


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
        """The defaults of docs/model.md (:data:`X_BOUNDS`): θR ∈ [−180°, 0], θL ∈ [0, 180°],
        d ∈ [0, 80 mm], γ ∈ [−180°, 180°], α ∈ [−20°, 20°].

        Returns:
          :class:`Bounds` in SI units (rad, rad, m, rad, rad), (5,) float32 each.

        Example:
          >>> import numpy as np
          >>> b = Bounds.default()
          >>> np.degrees(np.asarray(b.lower)).round(1).tolist(), round(float(b.upper[2]), 3)
          ([-180.0, 0.0, 0.0, -180.0, -20.0], 0.08)
        """
        return Bounds(
            # built in NumPy and put on the device: no compiled conversion program on the host path
            lower=jax.device_put(np.array([lo for lo, _ in X_BOUNDS], np.float32)),
            upper=jax.device_put(np.array([hi for _, hi in X_BOUNDS], np.float32)),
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


def grasp_rule(feasible: Any, fitness: Any, finger_contact: Any) -> Any:
    """The one rule of "the model found a grasp": the pose is feasible, the fitness is positive and
    at least one finger link touches the object (support and palm contacts alone hold nothing).

    Backend-neutral (JAX arrays, NumPy arrays or Python scalars, any matching shapes):
    :attr:`Plan.grasp_found` applies it to a plan's arrays, :func:`grasp_found` to a plan or its
    JSON record.

    Args:
      feasible: bool, the open hand reaches the pose.
      fitness: the plan's fitness (dimensionless).
      finger_contact: bool, at least one finger link is in contact.

    Returns:
      The verdict, of the inputs' kind and broadcast shape.

    Example:
      >>> bool(grasp_rule(True, 0.3, True)), bool(grasp_rule(True, 0.0, True)), bool(grasp_rule(True, 0.3, False))
      (True, False, False)
    """
    return (feasible & (fitness > 0)) & finger_contact


@functools.partial(jax.jit, static_argnames=("n_finger",))
def _grasp_found(feasible: Array, fitness: Array, contact_mask: Array, *, n_finger: int) -> Array:
    """:func:`grasp_rule` on a plan's arrays as one compiled program: a host call of the property
    dispatches one program instead of one per operation (inside a trace it is inlined)."""
    finger = jnp.any(contact_mask[..., :n_finger], axis=-1)
    return grasp_rule(jnp.asarray(feasible, bool), fitness, finger)


@pytree_dataclass
class Plan:
    """A pre-grasp plan: the best x found and what the model says about it (SI units).

    Made by :func:`plan` (arrays gain a leading B from :func:`plan_batch`).

    Example:
      >>> import jax, numpy as np
      >>> from scoopjax.model.config import ModelConfig
      >>> v = np.random.default_rng(0).normal(size=(64, 3))
      >>> ball = 0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0.0, 0.0, 0.03]
      >>> b, cfg = Bounds.default(), ModelConfig(n_points=64, area_grid=32)
      >>> from scoopjax import plan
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

    @staticmethod
    def zeros(n_phalanges: int = 4, n_history: int = 3) -> "Plan":
        """An all-zero plan (infeasible, no contacts) of the given sizes, for examples and tests.

        Args:
          n_phalanges: links per finger (the contact arrays hold 2·n + 2 slots).
          n_history: length of ``history``.

        Returns:
          A single :class:`Plan` of float32 zeros (``feasible`` and ``contact_mask`` False).

        Example:
          >>> Plan.zeros().contact_points.shape, Plan.zeros().grasp_found.item()
          ((10, 3), False)
        """
        C = 2 * n_phalanges + 2
        shapes = dict(x=(5,), contact_points=(C, 3), contact_normals=(C, 3), contact_mask=(C,), q=(2, n_phalanges),
                      T_world_hand=(4, 4), plane_normal=(3,), object_center=(3,), history=(n_history,))
        dtypes = dict(feasible=bool, contact_mask=bool)
        return Plan(**{f.name: jnp.zeros(shapes.get(f.name, ()), dtypes.get(f.name, jnp.float32))
                       for f in dataclasses.fields(Plan)})

    @property
    def grasp_found(self) -> Array:
        """() bool (or (B,) for a batch): the model found a grasp at x.

        True only when the pose is feasible, the fitness is positive and at least one finger link
        touches the object (support and palm contacts alone hold nothing). A plan where this is
        False must not be executed as a grasp; :attr:`no_grasp_reason` says why.

        Example:
          >>> import dataclasses, jax.numpy as jnp
          >>> p = Plan.zeros()
          >>> p = dataclasses.replace(p, feasible=jnp.array(True), fitness=jnp.array(0.3),
          ...                         contact_mask=jnp.zeros(10, bool).at[8].set(True))  # support only
          >>> bool(p.grasp_found), bool(dataclasses.replace(p, contact_mask=p.contact_mask.at[1].set(True)).grasp_found)
          (False, True)
        """
        return _grasp_found(self.feasible, self.fitness, self.contact_mask, n_finger=2 * self.q.shape[-1])

    @property
    def no_grasp_reason(self) -> str | list[str]:
        """Why the model found no grasp: ``""`` when :attr:`grasp_found`, else one of
        ``"infeasible"`` (the open hand would go through the object on its way to the pre-grasp
        pose), ``"no finger contact"`` (the closed fingers touch nothing) or ``"zero fitness"``.
        A list of reasons for a batch of plans.

        Example:
          >>> import dataclasses, jax.numpy as jnp
          >>> p = Plan.zeros()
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

    def __len__(self) -> int:
        """Number of plans in a batch (:func:`plan_batch`'s result); a single plan has no length.

        Example:
          >>> import jax, jax.numpy as jnp
          >>> len(jax.tree_util.tree_map(lambda v: jnp.stack([v, v, v]), Plan.zeros()))
          3
        """
        return batch_length(self.x, 1, "Plan")

    def __getitem__(self, i: Any) -> "Plan":
        """Plan ``i`` (or a slice) of a batch: ``plan_batch(...)[0]`` is the first problem's plan.

        Example:
          >>> import dataclasses, jax, jax.numpy as jnp
          >>> pb = jax.tree_util.tree_map(lambda v: jnp.stack([v, v + 1]), Plan.zeros())
          >>> float(pb[1].fitness), pb[1].x.shape, len(pb[:1])
          (1.0, (5,), 1)
        """
        batch_length(self.x, 1, "Plan")
        return _index(self, i)

    def __iter__(self):
        """The plans of a batch in order (a single plan raises TypeError)."""
        return (_index(self, i) for i in range(len(self)))

    def __bool__(self) -> bool:
        """Always True: a plan is an object, not a container (``if plan:`` asks nothing of its length)."""
        return True

    def to_dict(self) -> dict[str, Any] | list[dict[str, Any]]:
        """JSON-ready values: SI fields plus labelled degree and millimetre fields.

        Returns:
          A dict of Python floats, ints, bools, strings and lists: ``x`` (SI) with
          ``x_units``, ``theta_r_deg`` … ``alpha_deg`` and ``d_mm``, the scores, the existing
          contacts (``contact_points_m``, ``contact_kinds``), ``finger_q_deg``, the poses
          (``T_world_hand`` and ``hand_pose``: ``position_m``, ``quaternion_wxyz`` — a unit
          Hamilton quaternion (w, x, y, z) of H's rotation in the world — and the 4 × 4
          ``matrix``: H in the planning model at the end of the slide, d = d*, its scoop of no
          thickness on the plane; the poses to command a robot, the plate's thickness included,
          are the trajectory's ``poses``, ``scoopjax.workflows.trajectory``), the verdict (``grasp_found``, ``no_grasp_reason``) and the finite part of
          the history (``best_fitness_per_generation``, ``initial_best_fitness``,
          ``improvement_over_initial``). A list of such dicts for a batched plan.

        Example:
          >>> import dataclasses, jax.numpy as jnp, numpy as np
          >>> p = Plan.zeros()
          >>> p = dataclasses.replace(p, x=jnp.array([-np.pi / 4, np.pi / 4, 0.02, 0.0, 0.0]),
          ...                         contact_mask=jnp.zeros(10, bool).at[8].set(True), T_world_hand=jnp.eye(4))
          >>> d = p.to_dict()
          >>> round(d["theta_r_deg"], 1), round(d["d_mm"], 1), d["contact_kinds"], d["x_units"]
          (-45.0, 20.0, ['support'], 'rad, rad, m, rad, rad')
          >>> d["grasp_found"], d["no_grasp_reason"]  # support alone, and feasible is False here
          (False, 'infeasible')
          >>> d["hand_pose"]["quaternion_wxyz"], d["hand_pose"]["position_m"]  # H at the origin, unrotated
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
            "x_units": X_UNITS,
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
            "hand_pose": _pose_fields(a.T_world_hand),
            "plane_normal": a.plane_normal.astype(float).tolist(),
            "object_center_m": a.object_center.astype(float).tolist(),
            "generations": int(a.generations),
            "evaluations": int(a.evaluations),
            "best_fitness_per_generation": hist,
            "initial_best_fitness": hist[0] if hist else None,
            "improvement_over_initial": (hist[-1] - hist[0]) if hist else 0.0,
        }


def grasp_found(plan: "Plan | Mapping[str, Any]") -> bool:
    """Host-side verdict of one plan, or of its JSON record (:meth:`Plan.to_dict`), by :func:`grasp_rule`.

    A record carries ``grasp_found`` itself; one without it (an older record) is judged on its
    ``feasible``, ``fitness`` and ``contact_kinds``.

    Args:
      plan: a single :class:`Plan`, or a dict with the fields of :meth:`Plan.to_dict`.

    Returns:
      Whether the model found a grasp.

    Example:
      >>> grasp_found(Plan.zeros()), grasp_found({"feasible": True, "fitness": 0.4, "contact_kinds": ["finger_r1"]})
      (False, True)
      >>> grasp_found({"feasible": True, "fitness": 0.4, "contact_kinds": ["support"]})
      False
    """
    if isinstance(plan, Mapping):
        if "grasp_found" in plan:
            return bool(plan["grasp_found"])
        fingers = any(k.startswith("finger") for k in plan.get("contact_kinds", []))
        return bool(grasp_rule(bool(plan["feasible"]), float(plan["fitness"]), fingers))
    return bool(plan.grasp_found)


def _pose_fields(T: np.ndarray) -> dict[str, Any]:
    """The pre-grasp pose of H for a robot: position, quaternion (w, x, y, z) and 4 × 4, world frame."""
    from scoopjax.spatial import pose_dict  # host-side helper; no JAX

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

