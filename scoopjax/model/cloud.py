"""Point-cloud input: host-side validation, fixed-size resampling with a mask, the object centre,
the sliding-plane frame, and normals estimated from neighbours.

Validation (:func:`validate`) runs on the host with NumPy before anything is traced, so bad input
fails with a ``ValueError`` that names the problem instead of producing NaNs inside jit.
:func:`prepare` is pure JAX with static shapes (jit it, or call it inside a jitted function).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from scoopjax.model import geometry
from scoopjax.types import Array, pytree_dataclass

MIN_POINTS = 32
"""Fewest valid points a cloud may have."""
MAX_EXTENT_M = 2.0
"""A cloud wider than this (m) is taken as a unit mix-up (millimetres given as metres)."""
MIN_EXTENT_M = 0.002
"""A cloud smaller than this (m) cannot be grasped (or is in kilometres...)."""
BELOW_PLANE_TOL_M = 0.005
"""Points more than this below a caller-given plane count as below it (m)."""


@pytree_dataclass
class ObjectCloud:
    """An object cloud resampled to N points and expressed in its sliding-plane frame P.

    Built by :func:`prepare`; a frozen pytree (every field is a traced leaf).

    Example:
      >>> import jax.numpy as jnp
      >>> oc = ObjectCloud(points_plane=jnp.zeros((32, 3)), mask=jnp.ones(32, bool),
      ...                  R_world_plane=jnp.eye(3), origin_world=jnp.array([0.5, 0.0, 0.7]),
      ...                  center_plane=jnp.zeros(3), radius=jnp.asarray(0.04))
      >>> oc.points_plane.shape, round(float(oc.radius), 6)
      ((32, 3), 0.04)
    """

    points_plane: Array
    """(N, 3) object points in P (m); z is the height above the sliding plane."""
    mask: Array
    """(N,) bool, True for real points (False for padding)."""
    R_world_plane: Array
    """(3, 3) rotation of P in the world frame (columns: P's axes)."""
    origin_world: Array
    """(3,) P's origin in the world: the object centre projected onto the plane (m)."""
    center_plane: Array
    """(3,) object centre (centroid of valid points) in P (m); x = y = 0 by construction."""
    radius: Array
    """() largest distance of a valid point from the centre (m)."""

    @property
    def T_world_plane(self) -> Array:
        """(4, 4) pose of P in the world frame.

        ``[[R_world_plane, origin_world], [0, 0, 0, 1]]`` (m): maps P coordinates to the world.

        Example:
          >>> import jax.numpy as jnp
          >>> oc = ObjectCloud(jnp.zeros((32, 3)), jnp.ones(32, bool), jnp.eye(3),
          ...                  jnp.array([0.5, 0.25, 0.75]), jnp.zeros(3), jnp.asarray(0.04))
          >>> oc.T_world_plane[:3, 3].tolist()
          [0.5, 0.25, 0.75]
        """
        return geometry.make_transform(self.R_world_plane, self.origin_world)


def validate(
    cloud: Any,
    plane_normal: Any,
    *,
    plane_offset: float | None = None,
    reference_axis: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Check a user cloud and plane normal on the host; raise ``ValueError`` naming any problem.

    Args:
      cloud: (M, 3) object points in the world frame, metres.
      plane_normal: (3,) sliding-plane normal in the world frame, pointing out of the surface
        toward the object (any positive length).
      plane_offset: optional plane offset c of the plane n·p = c (m, with n normalised); by default
        the lowest cloud point along n.
      reference_axis: optional (3,) world axis that fixes γ = 0; must not be parallel to n.

    Returns:
      ``(cloud, unit_normal)`` as float32 NumPy arrays.

    Example:
      >>> import numpy as np
      >>> pts, n = validate(np.random.default_rng(0).normal(size=(64, 3)) * 0.03, [0, 0, 1])
      >>> pts.shape, float(np.linalg.norm(n))
      ((64, 3), 1.0)
    """
    pts = np.asarray(cloud, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[-1] != 3:
        raise ValueError(f"cloud must have shape (M, 3), got {pts.shape}")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise ValueError(
            f"cloud has {int(bad.sum())} non-finite (NaN/inf) points of {len(pts)}; "
            "drop them first (e.g. cloud[np.isfinite(cloud).all(1)])"
        )
    if len(pts) < MIN_POINTS:
        raise ValueError(f"cloud has {len(pts)} points; at least {MIN_POINTS} are needed")
    n = np.asarray(plane_normal, dtype=np.float64).reshape(-1)
    if n.shape != (3,):
        raise ValueError(f"plane_normal must have 3 components, got shape {n.shape}")
    if not np.isfinite(n).all():
        raise ValueError(f"plane_normal must be finite, got {n.tolist()}")
    norm = float(np.linalg.norm(n))
    if norm < 1e-9:
        raise ValueError("plane_normal is zero: give the sliding plane's normal (unit vector)")
    n = n / norm
    extent = float(np.max(pts.max(0) - pts.min(0)))
    if extent > MAX_EXTENT_M:
        raise ValueError(
            f"cloud extent is {extent:.3g} m: are the points in millimetres? scoopjax expects "
            "metres (divide by 1000)"
        )
    if extent < MIN_EXTENT_M:
        raise ValueError(
            f"cloud extent is {extent * 1e3:.3g} mm: too small to grasp (a single cluster?)"
        )
    if reference_axis is not None:
        r = np.asarray(reference_axis, dtype=np.float64).reshape(-1)
        if r.shape != (3,) or not np.isfinite(r).all():
            raise ValueError("reference_axis must be a finite 3-vector")
        rp = r - np.dot(r, n) * n
        if np.linalg.norm(rp) < 1e-3 * max(np.linalg.norm(r), 1e-12):
            raise ValueError("reference_axis is parallel to plane_normal: it cannot fix γ = 0")
    heights = pts @ n
    if plane_offset is not None:
        if not np.isfinite(plane_offset):
            raise ValueError("plane_offset must be finite")
        below = heights < plane_offset - BELOW_PLANE_TOL_M
        if below.mean() > 0.5:
            raise ValueError(
                f"{below.mean():.0%} of the object is below the sliding plane: is the normal "
                "pointing into the surface? It must point out of the surface, toward the object"
            )
    return pts.astype(np.float32), n.astype(np.float32)


CEILING_COS = -0.7
"""A sliding-plane normal whose cosine with ``up`` is below this (more than ≈ 45° past
horizontal, pointing down) is a ceiling: no scoop slides under an object resting against one."""


def check_up(plane_normal: Any, up: Any, *, names: tuple[str, str] = ("plane_normal", "up")) -> None:
    """Refuse a sliding-plane normal that points down, against gravity's ``up`` (a ceiling).

    The normal points out of the surface toward the object, so a table's is ``up`` and a wall's
    is horizontal; one pointing down (cosine with ``up`` below :data:`CEILING_COS`) is almost
    always a flipped normal or a file whose frame is not z-up.

    Args:
      plane_normal: (3,) the sliding plane's normal (any positive length; a zero or bad one is
        left to :func:`validate`, which names it).
      up: (3,) the world direction against gravity (any positive length).
      names: how the message names the two inputs (the CLI passes its option names).

    Raises:
      ValueError: a downward normal, or a zero or non-finite ``up``.

    Example:
      >>> check_up([0, 0, 1], [0, 0, 1]); check_up([1, 0, 0], [0, 0, 1])  # a table, a wall
      >>> check_up([0, 0, -1], [0, 0, 1])
      Traceback (most recent call last):
      ...
      ValueError: plane_normal 0 0 -1 points down (against up 0 0 1): the scoop would slide under a ceiling; the normal points out of the surface toward the object, so flip it (or give up if the cloud's frame is not z-up)
    """
    u = np.asarray(up, dtype=np.float64).reshape(-1)
    if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u) < 1e-9:
        raise ValueError(f"{names[1]} must be a finite, non-zero 3-vector: the world direction against gravity "
                         "(default 0 0 1)")
    try:
        n = np.asarray(plane_normal, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return
    if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) < 1e-9:
        return
    if n @ u / (np.linalg.norm(n) * np.linalg.norm(u)) < CEILING_COS:
        fmt = " ".join
        raise ValueError(
            f"{names[0]} {fmt(f'{v:g}' for v in n)} points down (against {names[1]} {fmt(f'{v:g}' for v in u)}): "
            f"the scoop would slide under a ceiling; the normal points out of the surface toward the object, so flip "
            f"it (or give {names[1]} if the cloud's frame is not z-up)")


def resample_indices(m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Static (host) indices that map M input points to N slots, and the slots' validity mask.

    M ≥ N takes N evenly strided points; M < N keeps all M and pads with masked copies.

    Args:
      m: M, number of input points (static).
      n: N, number of slots (static).

    Returns:
      ``(idx, mask)``: (N,) int64 indices into the input and (N,) bool validity of the slots
      (padding slots repeat point 0 and are False).

    Example:
      >>> resample_indices(6, 3)
      (array([0, 2, 4]), array([ True,  True,  True]))
      >>> resample_indices(2, 4)
      (array([0, 1, 0, 0]), array([ True,  True, False, False]))
    """
    if m >= n:
        idx = (np.arange(n, dtype=np.int64) * m) // n
        return idx, np.ones(n, dtype=bool)
    idx = np.concatenate([np.arange(m), np.zeros(n - m, dtype=np.int64)])
    return idx, np.arange(n) < m


def prepare(
    cloud: Array,
    plane_normal: Array,
    *,
    n_points: int,
    plane_offset: Array | None = None,
    reference_axis: Array | None = None,
    mask: Array | None = None,
) -> ObjectCloud:
    """Resample a (validated) world cloud to ``n_points`` and express it in the plane frame P.

    Args:
      cloud: (M, 3) object points in the world frame (m); validate on the host first.
      plane_normal: (3,) unit sliding-plane normal in the world, toward the object.
      n_points: N, static.
      plane_offset: optional () offset c of the plane n·p = c (m); default: lowest valid point.
      reference_axis: optional (3,) world axis fixing γ = 0 (see ``geometry.plane_frame``).
      mask: optional (M,) validity of the input points (for already padded clouds).

    Returns:
      The :class:`ObjectCloud`: (N, 3) points in P (padding at the centre, masked out), the pose
      of P and the centre and radius of the valid points (m).

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> g = np.linspace(-0.015, 0.015, 4)  # a 30 mm cube of 64 points on a table at z = 0.7 m
      >>> cube = np.stack(np.meshgrid(g, g, g + 0.015), -1).reshape(-1, 3) + [0.5, 0.2, 0.7]
      >>> oc = jax.jit(prepare, static_argnames="n_points")(cube, jnp.array([0.0, 0.0, 1.0]), n_points=100)
      >>> oc.points_plane.shape, int(oc.mask.sum())  # 64 real points, 36 masked slots
      ((100, 3), 64)
      >>> np.asarray(oc.origin_world, float).round(4).tolist(), round(float(oc.center_plane[2]), 4)
      ([0.5, 0.2, 0.7], 0.015)
    """
    cloud = jnp.asarray(cloud, jnp.float32)
    idx, pad_mask = resample_indices(cloud.shape[0], n_points)
    pts = cloud[idx]
    valid = jnp.asarray(pad_mask)
    if mask is not None:
        valid = valid & jnp.asarray(mask)[idx]
    n = geometry.normalize(jnp.asarray(plane_normal, jnp.float32))
    R = geometry.plane_frame(n, reference_axis)
    w = valid.astype(jnp.float32)
    count = jnp.maximum(w.sum(), 1.0)
    center = (pts * w[:, None]).sum(0) / count
    heights = pts @ n
    if plane_offset is None:
        offset = jnp.min(jnp.where(valid, heights, jnp.inf))
    else:
        offset = jnp.asarray(plane_offset, jnp.float32)
    origin = center - (jnp.dot(center, n) - offset) * n
    p_plane = (pts - origin) @ R
    c_plane = (center - origin) @ R
    radius = jnp.max(jnp.where(valid, geometry.safe_norm(pts - center), 0.0))
    p_plane = jnp.where(valid[:, None], p_plane, c_plane)  # padding sits at the centre, masked
    return ObjectCloud(
        points_plane=p_plane,
        mask=valid,
        R_world_plane=R,
        origin_world=origin,
        center_plane=c_plane,
        radius=radius,
    )


def estimate_normals(points: Array, mask: Array, query: Array, k: int = 16) -> Array:
    """Outward unit normals at query points from the PCA of their k nearest cloud neighbours.

    Args:
      points: (N, 3) cloud (any frame, m).
      mask: (N,) validity.
      query: (Q, 3) points (same frame) where normals are wanted.
      k: neighbours (static).

    Returns:
      (Q, 3) unit normals, oriented away from the valid points' centroid.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> i = np.arange(256) + 0.5; z = 1 - 2 * i / 256; phi = np.pi * (1 + 5**0.5) * i
      >>> r = np.sqrt(1 - z**2)  # a Fibonacci sphere of radius 30 mm
      >>> ball = jnp.asarray(0.03 * np.stack([r * np.cos(phi), r * np.sin(phi), z], 1), jnp.float32)
      >>> q = jnp.array([[0.0, 0.0, 0.03], [0.03, 0.0, 0.0]])
      >>> nrm = jax.jit(estimate_normals)(ball, jnp.ones(256, bool), q)
      >>> (jnp.round(nrm, 1) + 0.0).tolist()
      [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    """
    d2 = jnp.sum((query[:, None, :] - points[None, :, :]) ** 2, axis=-1)
    d2 = jnp.where(mask[None, :], d2, jnp.inf)
    _, nn = jax.lax.top_k(-d2, k)
    nb = points[nn]  # (Q, k, 3)
    ok = mask[nn][..., None].astype(points.dtype)
    mu = (nb * ok).sum(1) / jnp.maximum(ok.sum(1), 1.0)
    dev = (nb - mu[:, None, :]) * ok
    cov = jnp.einsum("qki,qkj->qij", dev, dev) + 1e-12 * jnp.eye(3)
    _, vecs = jnp.linalg.eigh(cov)
    nrm = vecs[..., 0]
    w = mask.astype(points.dtype)
    centroid = (points * w[:, None]).sum(0) / jnp.maximum(w.sum(), 1.0)
    flip = jnp.sum(nrm * (query - centroid), axis=-1) < 0
    return jnp.where(flip[:, None], -nrm, nrm)


def validate_obstacles(obstacles: Any) -> np.ndarray:
    """Check extra obstacle planes on the host; return them as (K, 4) float32 rows [unit n, c].

    Args:
      obstacles: None, an array-like (K, 4) of rows [n_x, n_y, n_z, c] (world, free side n·p ≥ c,
        metres), or a sequence of ``(normal, point_on_plane)`` pairs.

    Returns:
      (K, 4) float32 rows [n (unit, world), c (m)]; (0, 4) for None.

    Raises:
      ValueError: a shape other than (K, 4) or (normal, point) pairs, non-finite values or a zero
        normal.

    Example:
      >>> validate_obstacles([([0.0, 0.0, 2.0], [0.0, 0.0, 0.5])]).tolist()  # normal, point
      [[0.0, 0.0, 1.0, 0.5]]
      >>> validate_obstacles(None).shape
      (0, 4)
    """
    if obstacles is None:
        return np.zeros((0, 4), np.float32)
    pairs = isinstance(obstacles, (list, tuple)) and len(obstacles) > 0 and all(
        isinstance(o, (list, tuple)) and len(o) == 2 for o in obstacles
    )
    if pairs:
        rows = []
        for i, (nrm, pt) in enumerate(obstacles):
            nrm, pt = np.asarray(nrm, float), np.asarray(pt, float)
            if nrm.size != 3 or pt.size != 3:
                raise ValueError(f"obstacle {i}: a (normal, point) pair needs two 3-vectors, got sizes "
                                 f"{nrm.size} and {pt.size}")
            nrm, pt = nrm.reshape(3), pt.reshape(3)
            rows.append([*nrm, float(nrm @ pt)])
        obstacles = rows
    arr = np.asarray(obstacles, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[-1] != 4:
        raise ValueError(f"obstacles must be rows [n_x, n_y, n_z, c] of shape (K, 4) or (normal, point) "
                         f"pairs, got an array of shape {arr.shape}")
    arr = arr.reshape(-1, 4)
    if not np.isfinite(arr).all():
        raise ValueError("obstacle planes must be finite")
    norms = np.linalg.norm(arr[:, :3], axis=1)
    if (norms < 1e-9).any():
        raise ValueError("an obstacle plane has a zero normal")
    arr[:, :3] /= norms[:, None]
    arr[:, 3] /= norms
    return arr.astype(np.float32)
