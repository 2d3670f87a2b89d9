"""x → fitness: the scoop-area term, GII of the closed grasp, fo1 and fo2 (pure JAX).

``fo1 = GII`` and ``fo2 = GII + A_scoop / A_tot``, both 0 when GII is 0: the pose is infeasible,
no finger touches the object, or G is rank-deficient (``SSG.md``, point 5). A_scoop is the part
of the object's orthogonal projection on the sliding plane that lies inside the scoop
rectangle; the projection (the *footprint*) does not depend on x, so it is rasterised once per cloud by :func:`footprint` and
only the rectangle moves with d and γ.
"""

from __future__ import annotations

from typing import Literal

import jax
import jax.numpy as jnp

from scoopjax import contact, quality
from scoopjax.config import ModelConfig
from scoopjax.hand import HandParams
from scoopjax.types import Array, pytree_dataclass

Objective = Literal["fo1", "fo2"]
OBJECTIVES = ("fo1", "fo2")


@pytree_dataclass
class Footprint:
    """Raster of the object's projection on the sliding plane, in the plane frame P."""

    occupancy: Array
    """(G, G) float32 in {0, 1}: cell (i, j) covers x = x0 + (i + ½)·cell, y = y0 + (j + ½)·cell."""
    origin: Array
    """(2,) lower corner (x0, y0) of the raster in P (m)."""
    cell: Array
    """() cell size (m)."""
    closing_radius: Array
    """() radius of the morphological closing disc (m): twice the 99th percentile of the projected
    points' nearest-neighbour distances."""

    @property
    def area(self) -> Array:
        """() total footprint area (m²)."""
        return self.occupancy.sum() * self.cell**2


def _disc_conv(img: Array, radius_cells: Array, k: int) -> Array:
    """(G, G) count of set cells of ``img`` within ``radius_cells`` of each cell (static k ≥ radius)."""
    off = jnp.arange(-k, k + 1, dtype=jnp.float32)
    kern = ((off[:, None] ** 2 + off[None, :] ** 2) <= radius_cells**2).astype(jnp.float32)
    out = jax.lax.conv_general_dilated(
        img[None, None], kern[None, None], window_strides=(1, 1), padding="SAME"
    )
    return out[0, 0]


def footprint(points_plane: Array, mask: Array, config: ModelConfig) -> Footprint:
    """Rasterise the object's projection on the plane (closing of the projected points).

    Args:
      points_plane: (N, 3) object points in P (m).
      mask: (N,) validity.
      config: static configuration (raster size, smallest cell, kernel radius).

    Returns:
      The :class:`Footprint`: projected points splatted with discs of the closing radius R, then
      eroded by R (a morphological closing), so concave outlines are kept, unlike a convex hull.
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
    ij = jnp.floor((xy - origin) / cell).astype(jnp.int32)
    inb = mask & jnp.all((ij >= 0) & (ij < G), axis=1)
    ij = jnp.clip(ij, 0, G - 1)
    hist = jnp.zeros((G, G), jnp.float32).at[ij[:, 0], ij[:, 1]].add(inb.astype(jnp.float32))
    rc = R / cell
    dil = (_disc_conv((hist > 0).astype(jnp.float32), rc, k) > 0.5).astype(jnp.float32)
    # Known bias: points snap to cell centres, so the outline grows by up to half a cell (+1.5 to
    # +6.5 % against a 0.125 mm reference raster; tests/test_reference.py xfails it). Eroding by
    # half a cell more over-corrects concave and thin outlines, so it is not done.
    ero = 1.0 - (_disc_conv(1.0 - dil, rc, k) > 0.5).astype(jnp.float32)
    return Footprint(occupancy=ero, origin=origin, cell=cell, closing_radius=R)


def area_ratio(x: Array, fp: Footprint, hand: HandParams) -> Array:
    """() A_scoop(x) / A_tot: the footprint area inside the scoop rectangle over the scoop area.

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, m).
      fp: the footprint (in P).
      hand: the hand (scoop size).
    """
    G = fp.occupancy.shape[0]
    c = fp.origin[0] + (jnp.arange(G, dtype=jnp.float32) + 0.5) * fp.cell
    cy = fp.origin[1] + (jnp.arange(G, dtype=jnp.float32) + 0.5) * fp.cell
    cg, sg = jnp.cos(x[3]), jnp.sin(x[3])
    u = c[:, None] * cg + cy[None, :] * sg + hand.scoop_center_x + x[2]
    v = -c[:, None] * sg + cy[None, :] * cg
    inside = (u >= 0.0) & (u <= hand.scoop_length) & (jnp.abs(v) <= hand.scoop_half_width)
    return jnp.sum(jnp.where(inside, fp.occupancy, 0.0)) * fp.cell**2 / hand.scoop_area


@pytree_dataclass
class Evaluation:
    """Everything the model computes for one decision vector (arrays gain a leading P if batched)."""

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
) -> Evaluation:
    """Model of ``SSG.md`` for one x: close, collect contacts, GII, area term and fitness.

    Args:
      x: (5,) decision vector (rad, m).
      points_plane: (N, 3) object points in P (m); mask: (N,) validity.
      center_plane: (3,) object centre in P (m) — the grasp-matrix reference point.
      radius: () object radius (m), the length unit when ``config.normalize_length``.
      fp: footprint of the object (see :func:`footprint`).
      hand, config: hand and static configuration.
      objective: ``"fo1"`` or ``"fo2"`` (static).
      obstacles: optional (K, 4) obstacle planes in P (see ``contact.close_hand``).
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    clo = contact.close_hand(x, points_plane, mask, hand, config, obstacles)
    c = clo.contacts
    center_h = contact.points_in_hand(x, center_plane[None], hand)[0]
    unit = radius if config.normalize_length else config.length_unit
    G = quality.grasp_matrix(c.points_h, c.normals_h, center_h, mask=c.mask, length_unit=unit)
    any_finger = jnp.any(clo.finger_touch)
    g = jnp.where(any_finger & clo.feasible, quality.gii(G), 0.0)
    a = area_ratio(x, fp, hand)
    if objective == "fo1":
        fit = g
    else:
        fit = jnp.where(g > 0, g + a, 0.0)
    return Evaluation(fitness=fit, gii=g, area_ratio=a, feasible=clo.feasible, closure=clo)


def obstacles_to_plane(obstacles_world: Array, R_world_plane: Array, origin_world: Array) -> Array:
    """(K, 4) obstacle planes [n, c] (free where n·p ≥ c) from the world frame to P."""
    n_w, c_w = obstacles_world[:, :3], obstacles_world[:, 3]
    n_p = n_w @ R_world_plane
    return jnp.concatenate([n_p, (c_w - n_w @ origin_world)[:, None]], axis=1)
