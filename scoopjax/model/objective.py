"""x → fitness: the scoop-area term, GII of the closed grasp, fo1 and fo2 (pure JAX).

``fo1 = GII`` and ``fo2 = GII + A_scoop / A_tot``, both 0 when GII is 0: the pose is infeasible,
no finger touches the object, or G is rank-deficient (``docs/model.md``, point 5). A_scoop is the part
of the object's orthogonal projection on the sliding plane that lies inside the scoop
rectangle; the projection (the *footprint*) does not depend on x, so it is rasterised once per cloud by :func:`footprint` and
only the rectangle moves with d and γ.
"""

from __future__ import annotations

import math
from typing import Literal

import jax
import jax.numpy as jnp

from scoopjax.model import contact, distances, quality
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.types import Array, pytree_dataclass

Objective = Literal["fo1", "fo2"]
OBJECTIVES = ("fo1", "fo2")
"""The model's objectives: fo1 = GII, fo2 = GII + A_scoop/A_tot."""
ROBUST_OBJECTIVES = ("fo1_robust", "fo2_robust")
"""The same objectives averaged over sampled perturbations (``scoopjax.planning.robust``)."""


def parse_objective(objective: str, *, allow_robust: bool = False) -> tuple[str, bool]:
    """The one check of an objective name: its base objective and whether it is the robust one.

    Args:
      objective: ``"fo1"``, ``"fo2"`` or, with ``allow_robust``, ``"fo1_robust"``/``"fo2_robust"``.
      allow_robust: accept the robust names.

    Returns:
      ``(base, robust)``: ``"fo1"`` or ``"fo2"``, and True for a robust name.

    Raises:
      ValueError: any other name (the message lists the accepted ones).

    Example:
      >>> parse_objective("fo2_robust", allow_robust=True), parse_objective("fo1")
      (('fo2', True), ('fo1', False))
      >>> parse_objective("fo3")
      Traceback (most recent call last):
      ...
      ValueError: objective must be one of ('fo1', 'fo2'), got 'fo3'
    """
    names = OBJECTIVES + (ROBUST_OBJECTIVES if allow_robust else ())
    if not isinstance(objective, str) or objective not in names:
        raise ValueError(f"objective must be one of {names}, got {objective!r}")
    return (objective[:3], True) if objective in ROBUST_OBJECTIVES else (objective, False)


@pytree_dataclass
class Footprint:
    """Raster of the object's projection on the sliding plane, in the plane frame P.

    Made by :func:`footprint`; built by hand below: a fully covered 4 × 4 raster of 1 cm cells.

    Example:
      >>> import jax.numpy as jnp
      >>> fp = Footprint(occupancy=jnp.ones((4, 4)), origin=jnp.array([-0.02, -0.02]),
      ...                cell=jnp.asarray(0.01), closing_radius=jnp.asarray(0.0))
      >>> fp.occupancy.shape, round(float(fp.area), 6)  # m²
      ((4, 4), 0.0016)
    """

    occupancy: Array
    """(G, G) float32 in [0, 1]: the fraction of cell (i, j), centred at x = x0 + (i + ½)·cell,
    y = y0 + (j + ½)·cell, that the footprint covers (estimated from S × S sub-cell centres)."""
    origin: Array
    """(2,) lower corner (x0, y0) of the raster in P (m)."""
    cell: Array
    """() cell size (m)."""
    closing_radius: Array
    """() radius of the morphological closing disc (m): twice the 99th percentile of the projected
    points' nearest-neighbour distances."""
    cells: Array | None = None
    """Optional (G², 3) the covered cells first, in raster order, as rows (x, y, occupancy) with
    the cell centre in P (m); zero rows after them. Made by :func:`footprint`; lets
    :func:`evaluate_batch` sum the area term over the covered cells only."""
    n_covered: Array | None = None
    """Optional () int32: how many rows of ``cells`` are covered cells."""

    @property
    def area(self) -> Array:
        """() total footprint area (m²): the covered fractions of the cells times the cell area.

        Example:
          >>> import jax.numpy as jnp
          >>> half = jnp.zeros((4, 4)).at[:2].set(1.0)  # the cells of the lower half in x
          >>> fp = Footprint(occupancy=half, origin=jnp.zeros(2), cell=jnp.asarray(0.01),
          ...                closing_radius=jnp.asarray(0.0))
          >>> round(float(fp.area) * 1e4, 2)  # cm²
          8.0
        """
        return self.occupancy.sum() * self.cell**2


def _distance_cells(xy: Array, valid: Array, origin: Array, cell: Array, G: int, K: int) -> Array:
    """(G, G) distance from each cell centre to the nearest valid point, in cells, clamped to K.

    Exact (the points are not snapped to cells) wherever it is below K: each point updates the
    (2K + 1)² cells around its own, and a cell outside every window is more than K cells from
    every point, so the clamped value is a lower bound there.
    """
    f = (xy - origin) / cell  # points in cell units; the centre of cell i is at i + ½
    base = jnp.floor(f).astype(jnp.int32)  # (N, 2)
    off = jnp.arange(-K, K + 1, dtype=jnp.int32)
    oi, oj = jnp.meshgrid(off, off, indexing="ij")
    ci = base[:, 0:1] + oi.reshape(1, -1)  # (N, W)
    cj = base[:, 1:2] + oj.reshape(1, -1)
    dx = ci.astype(jnp.float32) + 0.5 - f[:, 0:1]
    dy = cj.astype(jnp.float32) + 0.5 - f[:, 1:2]
    ok = valid[:, None] & (ci >= 0) & (ci < G) & (cj >= 0) & (cj < G)
    flat = jnp.where(ok, ci * G + cj, G * G)  # misses go to a dropped slot
    d2 = jnp.full((G * G + 1,), float(K * K), jnp.float32).at[flat.reshape(-1)].min((dx * dx + dy * dy).reshape(-1))
    return jnp.sqrt(d2[: G * G]).reshape(G, G)


def _max_plus_parabola(F: Array, K: int, axis: int, shift: float, fill: float) -> Array:
    """max over s ∈ [−K, K] of F[· + s] − (s − shift)² along ``axis`` (cells beyond: ``fill``)."""
    pad = [(0, 0), (0, 0)]
    pad[axis] = (K, K)
    Fp = jnp.pad(F, pad, constant_values=fill)
    n = F.shape[axis]
    out = jnp.full(F.shape, -jnp.inf, F.dtype)
    for s in range(-K, K + 1):
        out = jnp.maximum(out, jax.lax.slice_in_dim(Fp, K + s, K + s + n, axis=axis) - float((s - shift) ** 2))
    return out


def _closing(D: Array, rc: Array, K: int, S: int) -> Array:
    """(G, G) fraction of each cell's S × S sub-centres inside the closing by a disc of rc cells.

    A point c is outside the closing iff some disc of radius rc holds c and no object point. A
    cell centre q with D(q) ≥ rc is the centre of such a point-free disc, and since D is
    1-Lipschitz so is every point within D(q) − rc of q on the way to c: c is outside when
    |q − c| < D(q) for some such q. Witnesses q on the cell lattice miss a boundary by at most
    ~(½ cell)² / (2 rc), a few hundredths of a cell. ``max_q D(q)² − |q − c|² > 0`` is separable
    (a parabola max-plus per axis), also for points c offset from the lattice by a sub-cell phase.

    Args:
      D: (G, G) distance from each cell centre to the nearest point, in cells (see
        :func:`_distance_cells`).
      rc: () closing radius in cells.
      K: static reach of the witnesses in cells (≥ rc + 1).
      S: static sub-centres per cell side.
    """
    F = jnp.where(D >= rc, D * D, -jnp.inf)
    fill = float(K * K)  # beyond the raster: far from every point
    phases = [(m + 0.5) / S - 0.5 for m in range(S)]  # sub-centre offsets from the cell centre
    inside = jnp.zeros(D.shape, jnp.float32)
    for pi in phases:
        A = _max_plus_parabola(F, K, 0, pi, fill)
        for pj in phases:
            inside = inside + (_max_plus_parabola(A, K, 1, pj, fill) <= 0.0)
    return inside / (S * S)


def footprint(points_plane: Array, mask: Array, config: ModelConfig) -> Footprint:
    """Rasterise the object's projection on the plane (closing of the projected points).

    Each cell centre is classified exactly (the points are not snapped to cells): it is outside
    the closing when a disc of radius R with no projected point in it covers it (see
    :func:`_closing`), so the raster's area is unbiased, unlike counting the cells points fall in.

    Args:
      points_plane: (N, 3) object points in P (m).
      mask: (N,) validity.
      config: static configuration (raster size, smallest cell, kernel radius).

    Returns:
      The :class:`Footprint`: a morphological closing of the projected points by a disc of the
      closing radius R, so concave outlines are kept, unlike a convex hull.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> g = jnp.linspace(-0.02, 0.02, 11)
      >>> xy = jnp.stack(jnp.meshgrid(g, g), -1).reshape(-1, 2)  # a 4 cm × 4 cm grid of points
      >>> pts = jnp.concatenate([xy, jnp.zeros((121, 1))], axis=1)
      >>> cfg = ModelConfig(area_grid=64)
      >>> fp = jax.jit(footprint, static_argnums=2)(pts, jnp.ones(121, bool), cfg)
      >>> fp.occupancy.shape, round(float(fp.area) * 1e4, 1)  # cm², the square is 16
      ((64, 64), 15.8)
    """
    xy = points_plane[:, :2]
    big = jnp.float32(1e6)
    d2 = jnp.sum((xy[:, None, :] - xy[None, :, :]) ** 2, -1)
    pair_ok = mask[:, None] & mask[None, :] & ~jnp.eye(xy.shape[0], dtype=bool)
    nn = jnp.sqrt(jnp.min(jnp.where(pair_ok, d2, big), axis=1))
    nn_valid = mask & (nn < big)
    nn = jnp.where(nn_valid, nn, jnp.nan)
    p99 = jnp.nanpercentile(nn, 99.0)
    R = jnp.where(jnp.isfinite(p99), 2.0 * p99, 0.0)
    half = jnp.max(jnp.where(mask, jnp.max(jnp.abs(xy), axis=1), 0.0)) + 2.0 * R
    G, k = config.area_grid, config.area_kernel_radius
    cell = jnp.maximum(jnp.maximum(config.area_cell_min, 2.0 * half / (G - 2)), R / k)
    origin = -0.5 * G * cell * jnp.ones(2)
    K = k + 2  # witnesses are needed up to rc + 1 cells (rc ≤ k)
    D = _distance_cells(xy, mask, origin, cell, G, K)
    occ = _closing(D, R / cell, K, config.area_subsamples)
    cells, n_covered = _covered_cells(occ, origin, cell)
    return Footprint(occupancy=occ, origin=origin, cell=cell, closing_radius=R, cells=cells, n_covered=n_covered)


def _covered_cells(occ: Array, origin: Array, cell: Array) -> tuple[Array, Array]:
    """(G², 3) rows (x, y, occupancy) of the covered cells first, in raster order; and their count."""
    G = occ.shape[0]
    c = origin[0] + (jnp.arange(G, dtype=jnp.float32) + 0.5) * cell
    cy = origin[1] + (jnp.arange(G, dtype=jnp.float32) + 0.5) * cell
    rows = jnp.stack([jnp.broadcast_to(c[:, None], (G, G)), jnp.broadcast_to(cy[None, :], (G, G)), occ], -1)
    rows = rows.reshape(G * G, 3)
    covered = rows[:, 2] > 0
    dest = jnp.where(covered, jnp.cumsum(covered.astype(jnp.int32)) - 1, G * G)  # G²: dropped
    out = jnp.zeros_like(rows).at[dest].set(rows, mode="drop", unique_indices=True)
    return out, jnp.sum(covered).astype(jnp.int32)


def scoop_cell_coords(x: Array, fp: Footprint, hand: HandParams) -> tuple[Array, Array, Array]:
    """The footprint's cell centres in the scoop's axes at pose x, and a cell's width across an edge.

    Args:
      x: (5,) decision vector (rad, m); only d and γ are used.
      fp: the footprint (in P).
      hand: the hand (scoop geometry).

    Returns:
      ``(u, v, w)``: (G, G) distance from the scoop hinge along the scoop (m), (G, G) lateral
      offset from the scoop's centre line (m), and () the extent of one cell along either
      rectangle edge's normal (m).

    Example:
      >>> import jax.numpy as jnp
      >>> fp = Footprint(occupancy=jnp.ones((2, 2)), origin=jnp.array([-0.01, -0.01]),
      ...                cell=jnp.asarray(0.01), closing_radius=jnp.asarray(0.002))
      >>> u, v, w = scoop_cell_coords(jnp.zeros(5), fp, HandParams())
      >>> [round(float(a), 3) for a in (u[0, 0], v[0, 0], w)]  # scoop centre 80 mm from the hinge
      [0.075, -0.005, 0.01]
    """
    G = fp.occupancy.shape[0]
    c = fp.origin[0] + (jnp.arange(G, dtype=jnp.float32) + 0.5) * fp.cell
    cy = fp.origin[1] + (jnp.arange(G, dtype=jnp.float32) + 0.5) * fp.cell
    return _in_scoop_axes(x, c[:, None], cy[None, :], fp.cell, hand)


def _in_scoop_axes(x: Array, px: Array, py: Array, cell: Array, hand: HandParams):
    """Points (px, py) of P in the scoop's axes (u along it from the hinge, v across), and the
    extent of one cell along either rectangle edge's normal (m)."""
    cg, sg = jnp.cos(x[3]), jnp.sin(x[3])
    u = px * cg + py * sg + hand.d_origin_x + x[2]
    v = -px * sg + py * cg
    return u, v, cell * (jnp.abs(cg) + jnp.abs(sg))


def _rect_cover(u: Array, v: Array, w: Array, hand: HandParams) -> Array:
    """Fraction of each cell on the scoop rectangle: a linear ramp across the cell's width ``w``
    along each edge's normal (exact for edges parallel to the raster), continuous in d and γ."""
    inv_w = 1.0 / w  # one division per x, not three per cell
    ramp = lambda s: jnp.clip(0.5 + s * inv_w, 0.0, 1.0)
    return ramp(u) * ramp(hand.scoop_length - u) * ramp(hand.scoop_half_width - jnp.abs(v))


def _area_ratio_covered(x: Array, fp: Footprint, hand: HandParams, k: int) -> Array:
    """:func:`area_ratio` summed over the first ``k`` rows of ``fp.cells`` (exact when k ≥ n_covered)."""
    rows = fp.cells[:k]
    u, v, w = _in_scoop_axes(x, rows[:, 0], rows[:, 1], fp.cell, hand)
    # A dot, not a sum of products: XLA:CPU's reduce was ~2.5× slower over these few thousand cells.
    cover = jnp.dot(_rect_cover(u, v, w, hand), rows[:, 2], precision=jax.lax.Precision.HIGHEST)
    return cover * fp.cell**2 / hand.scoop_area


def area_ratio(x: Array, fp: Footprint, hand: HandParams) -> Array:
    """() A_scoop(x) / A_tot: the footprint area inside the scoop rectangle over the scoop area.

    Only d and γ matter: they place the scoop rectangle in P. Cells crossed by the rectangle's
    edge count in part (a linear ramp across one cell), so the ratio is continuous in d and γ.

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      fp: the footprint (in P).
      hand: the hand (scoop size).

    Returns:
      () the ratio in [0, 1] (dimensionless).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> fp = Footprint(occupancy=jnp.ones((4, 4)), origin=jnp.array([-0.02, -0.02]),
      ...                cell=jnp.asarray(0.01), closing_radius=jnp.asarray(0.0))
      >>> hand = HandParams()  # scoop 16 cm × 11 cm = 176 cm²
      >>> round(float(area_ratio(jnp.zeros(5), fp, hand)), 4)  # 16 cm² all on the scoop
      0.0909
      >>> round(float(area_ratio(jnp.array([0.0, 0.0, 0.12, 0.0, 0.0]), fp, hand)), 4)  # d = 12 cm: past the tip
      0.0
    """
    u, v, w = scoop_cell_coords(x, fp, hand)
    return jnp.sum(_rect_cover(u, v, w, hand) * fp.occupancy) * fp.cell**2 / hand.scoop_area


@pytree_dataclass
class Evaluation:
    """Everything the model computes for one decision vector (arrays gain a leading P if batched).

    Made by :func:`evaluate_one`.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> pts = jnp.zeros((64, 3)).at[:, 2].set(jnp.linspace(0.0, 0.05, 64))
      >>> fp = Footprint(occupancy=jnp.ones((4, 4)), origin=jnp.array([-0.02, -0.02]),
      ...                cell=jnp.asarray(0.01), closing_radius=jnp.asarray(0.0))
      >>> one = lambda x: evaluate_one(x, pts, jnp.ones(64, bool), jnp.zeros(3), jnp.asarray(0.03),
      ...                              fp, HandParams(), ModelConfig(n_points=64))
      >>> ev = jax.eval_shape(one, jnp.zeros(5))  # shapes only, nothing compiled
      >>> ev.fitness.shape, ev.feasible.dtype, ev.closure.q.shape
      ((), dtype('bool'), (2, 4))
    """

    fitness: Array
    """() fo1 or fo2 (0 for infeasible poses and grasps no finger touches)."""
    gii: Array
    """() Grasp Isotropy Index of the closed grasp (0 unless a finger touches)."""
    area_ratio: Array
    """() A_scoop / A_tot in [0, 1]."""
    feasible: Array
    """() bool: the open hand reaches the pose without passing through the object."""
    closure: contact.Closure
    """Final joint angles, contacts (in H) and link flags."""


def evaluate_one(
    x: Array,
    points_plane: Array,
    mask: Array,
    center_plane: Array,
    radius: Array,
    fp: Footprint,
    hand: HandParams,
    config: ModelConfig,
    objective: Objective = "fo2",
    obstacles: Array | None = None,
    *,
    slab_size: int | None = None,
) -> Evaluation:
    """Model of ``docs/model.md`` for one x: close, collect contacts, GII, area term and fitness.

    Args:
      x: (5,) decision vector (rad, m).
      points_plane: (N, 3) object points in P (m); mask: (N,) validity.
      center_plane: (3,) object centre in P (m) — the grasp-matrix reference point.
      radius: () object radius (m), the length unit when ``config.normalize_length``.
      fp: footprint of the object (see :func:`footprint`).
      hand, config: hand and static configuration.
      objective: ``"fo1"`` or ``"fo2"`` (static).
      obstacles: optional (K, 4) obstacle planes in P (see ``contact.close_hand``).
      slab_size: static; see ``contact.close_hand`` (exact when no finger's slab holds more).

    Returns:
      The :class:`Evaluation` (fitness, GII, area ratio, feasibility, the closure in H).

    Raises:
      ValueError: ``objective`` is neither ``"fo1"`` nor ``"fo2"``.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> from scoopjax.model.hand import HandParams
      >>> v = np.random.default_rng(0).normal(size=(64, 3))
      >>> ball = jnp.asarray(0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0, 0, 0.03], jnp.float32)
      >>> m, cfg = jnp.ones(64, bool), ModelConfig(n_points=64, area_grid=32)
      >>> one = jax.jit(lambda x: evaluate_one(x, ball, m, jnp.array([0.0, 0.0, 0.03]), jnp.asarray(0.03),
      ...                                      footprint(ball, m, cfg), HandParams(), cfg))
      >>> ev = one(jnp.array([-0.5236, 0.5236, 0.04, 0.0, 0.0]))  # θ ∓30°, d = 40 mm
      >>> bool(ev.feasible), int(ev.closure.contacts.mask.sum()), bool(ev.fitness > ev.gii > 0)
      (True, 4, True)
    """
    _check_objective(objective)
    clo, g = _closure_gii(x, points_plane, mask, center_plane, radius, hand, config, obstacles, slab_size)
    return _evaluation(clo, g, area_ratio(x, fp, hand), objective)


def _check_objective(objective: str) -> None:
    parse_objective(objective)


def _closure_gii(x, points_plane, mask, center_plane, radius, hand, config, obstacles, slab_size):
    """The closed hand at x and the GII of its grasp (0 when infeasible or no finger touches)."""
    clo = contact.close_hand(x, points_plane, mask, hand, config, obstacles, slab_size=slab_size)
    c = clo.contacts
    center_h = distances.points_in_hand(x, center_plane[None], hand)[0]
    unit = radius if config.normalize_length else config.length_unit
    G = quality.grasp_matrix(c.points_h, c.normals_h, center_h, mask=c.mask, length_unit=unit)
    any_finger = jnp.any(clo.finger_touch)
    return clo, jnp.where(any_finger & clo.feasible, quality.gii(G), 0.0)


def _evaluation(clo: contact.Closure, g: Array, a: Array, objective: str) -> Evaluation:
    fit = g if objective == "fo1" else jnp.where(g > 0, g + a, 0.0)
    return Evaluation(fitness=fit, gii=g, area_ratio=a, feasible=clo.feasible, closure=clo)


def evaluate_batch(
    X: Array,
    points_plane: Array,
    mask: Array,
    center_plane: Array,
    radius: Array,
    fp: Footprint,
    hand: HandParams,
    config: ModelConfig,
    objective: Objective = "fo2",
    obstacles: Array | None = None,
) -> Evaluation:
    """:func:`evaluate_one` over a population, computed over only the points and cells that matter.

    Two exact shortcuts, each one ``lax.switch`` on a quantity shared by the whole batch:

    * Only points near a finger's flexion plane can touch it (``contact.slab_count``). The batch
      is closed over the smallest of ``config.slab_tiers`` points per finger that holds every
      row's slab, or over all N when none does.
    * Only covered raster cells add to the area term: it is summed over the first
      ``ceil(f · G²)`` rows of ``fp.cells`` for the smallest ``f`` of ``config.area_tiers`` that
      holds ``fp.n_covered`` (the whole raster when none does, or when ``fp`` has no ``cells``).

    The result equals the plain ``vmap`` of :func:`evaluate_one` (the area term up to float
    rounding of its sum). Under an outer ``vmap`` over problems, a switch whose index is batched
    runs every branch: pass a config with ``slab_tiers=()`` and ``area_tiers=()`` there.

    Args:
      X: (P, 5) decision vectors (rad, m).
      points_plane, mask, center_plane, radius, fp, hand, config, objective, obstacles: as in
        :func:`evaluate_one` (shared by all rows).

    Returns:
      The :class:`Evaluation` with a leading axis P.

    Raises:
      ValueError: ``objective`` is neither ``"fo1"`` nor ``"fo2"``.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> from scoopjax.model.hand import HandParams
      >>> v = np.random.default_rng(0).normal(size=(64, 3))
      >>> ball = jnp.asarray(0.03 * v / np.linalg.norm(v, axis=1, keepdims=True) + [0, 0, 0.03], jnp.float32)
      >>> m, c, r = jnp.ones(64, bool), jnp.array([0.0, 0.0, 0.03]), jnp.asarray(0.03)
      >>> cfg = ModelConfig(n_points=64, area_grid=32, slab_tiers=(16,))
      >>> fp, X = footprint(ball, m, cfg), jnp.radians(jnp.array([[-30.0, 30, 0, 0, 0], [0, 0, 10, 0, 0]]))
      >>> fast = evaluate_batch(X, ball, m, c, r, fp, HandParams(), cfg)
      >>> plain = jax.vmap(lambda x: evaluate_one(x, ball, m, c, r, fp, HandParams(), cfg))(X)
      >>> bool(jnp.allclose(fast.fitness, plain.fitness, atol=1e-6)), fast.fitness.shape
      (True, (2,))
    """
    _check_objective(objective)

    def closures(size: int | None):
        return jax.vmap(
            lambda x: _closure_gii(x, points_plane, mask, center_plane, radius, hand, config, obstacles, size)
        )(X)

    n = points_plane.shape[0]
    tiers = [t for t in config.slab_tiers if t < n] if config.finger_points is None else []
    if tiers:
        need = jnp.max(jax.vmap(lambda x: contact.slab_count(x, points_plane, mask, hand))(X))
        branch = jnp.searchsorted(jnp.asarray(tiers, jnp.int32), need)  # len(tiers): all N points
        clo, g = jax.lax.switch(branch, [lambda t=t: closures(t) for t in tiers] + [lambda: closures(None)])
    else:
        clo, g = closures(None)

    full = lambda: jax.vmap(lambda x: area_ratio(x, fp, hand))(X)
    n_cells = fp.occupancy.shape[-1] * fp.occupancy.shape[-2]
    sizes = sorted({math.ceil(f * n_cells) for f in config.area_tiers})  # fractions in (0, 1)
    if fp.cells is not None and sizes:
        part = lambda k: jax.vmap(lambda x: _area_ratio_covered(x, fp, hand, k))(X)
        branch = jnp.searchsorted(jnp.asarray(sizes, jnp.int32), fp.n_covered)
        a = jax.lax.switch(branch, [lambda k=k: part(k) for k in sizes] + [full])
    else:
        a = full()
    return jax.vmap(lambda c_, g_, a_: _evaluation(c_, g_, a_, objective))(clo, g, a)


def obstacles_to_plane(obstacles_world: Array, R_world_plane: Array, origin_world: Array) -> Array:
    """Obstacle planes [n, c] (free where n·p ≥ c) from the world frame to the plane frame P.

    Args:
      obstacles_world: (K, 4) rows [n_x, n_y, n_z, c] in the world (unit n, c in m).
      R_world_plane: (3, 3) rotation of P in the world.
      origin_world: (3,) origin of P in the world (m).

    Returns:
      (K, 4) the same planes in P.

    Example:
      >>> import jax.numpy as jnp
      >>> wall = jnp.array([[-1.0, 0.0, 0.0, -0.3]])  # free where x ≤ 0.3 m in the world
      >>> obstacles_to_plane(wall, jnp.eye(3), jnp.array([0.1, 0.0, 0.0])).tolist()  # P at x = 0.1 m
      [[-1.0, 0.0, 0.0, -0.2...]]
    """
    n_w, c_w = obstacles_world[:, :3], obstacles_world[:, 3]
    n_p = n_w @ R_world_plane
    return jnp.concatenate([n_p, (c_w - n_w @ origin_world)[:, None]], axis=1)
