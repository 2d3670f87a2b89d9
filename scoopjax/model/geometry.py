"""Frames and distances: plane frames from a normal, rigid transforms, point/segment distances.

Everything here is pure JAX, works on one item (vmap for batches) and is NaN-safe: degenerate
inputs (zero-length segments, parallel segments) return defined values; except the two host
(NumPy) functions of the plane frame, :func:`plane_frame_np` and :func:`plane_axes_np`, the one
home of that concept for host-side code (simulation scenes, scene segmentation).
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
import numpy as np

from scoopjax.types import Array

_EPS = 1e-12


def dot(u: Array, v: Array) -> Array:
    """Dot products of (..., 3) vectors over the last axis, written out component by component.

    Same numbers as ``jnp.sum(u * v, axis=-1)`` up to rounding, but with no reduction, so XLA fuses
    it with its neighbours (tiny reductions each become a separate kernel on XLA:CPU).

    Args:
      u, v: (..., 3) vectors (broadcastable; any frame and units).

    Returns:
      (...,) the dot products.

    Example:
      >>> import jax.numpy as jnp
      >>> float(dot(jnp.array([1.0, 2.0, 3.0]), jnp.array([4.0, 5.0, 6.0])))
      32.0
    """
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def rotate(R: Array, v: Array) -> Array:
    """``R @ v`` for (..., 3) vectors, written out with :func:`dot` (tiny batched matmuls are slow
    on XLA:CPU).

    Args:
      R: (3, 3) rotation (or any matrix) ``R_a_b``.
      v: (..., 3) vectors in frame b.

    Returns:
      (..., 3) the vectors in frame a.

    Example:
      >>> import jax.numpy as jnp
      >>> (jnp.round(rotate(rot_z(jnp.pi / 2), jnp.array([[1.0, 0.0, 0.0]])), 6) + 0.0).tolist()
      [[0.0, 1.0, 0.0]]
    """
    return jnp.stack([dot(R[i], v) for i in range(3)], axis=-1)


def safe_norm(v: Array, axis: int = -1, keepdims: bool = False) -> Array:
    """Euclidean norm whose gradient is finite at zero.

    Args:
      v: (..., D) vectors (any frame and units).
      axis: axis to reduce.
      keepdims: keep the reduced axis with length 1.

    Returns:
      (...,) norms in the units of ``v``; 0 (with a zero gradient) where the squared norm is at
      most 1e-12.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> float(safe_norm(jnp.array([3.0, 4.0]))), jax.grad(safe_norm)(jnp.zeros(3)).tolist()
      (5.0, [0.0, 0.0, 0.0])
    """
    sq = jnp.sum(v * v, axis=axis, keepdims=keepdims)
    pos = sq > _EPS
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def normalize(v: Array, axis: int = -1) -> Array:
    """``v`` scaled to unit length along ``axis`` (zero vectors stay zero).

    Args:
      v: (..., D) vectors (any frame and units).
      axis: the vector axis.

    Returns:
      Unit vectors of the shape of ``v`` (dimensionless); zero vectors are returned as zeros.

    Example:
      >>> import jax.numpy as jnp
      >>> print(normalize(jnp.array([[0.0, 3.0, 4.0], [0.0, 0.0, 0.0]])))
      [[0.  0.6 0.8]
       [0.  0.  0. ]]
    """
    n = safe_norm(v, axis=axis, keepdims=True)
    return v / jnp.where(n > 0, n, 1.0)


def rot_x(a: Array) -> Array:
    """(3, 3) rotation by ``a`` rad about +x (right-hand rule).

    Args:
      a: () angle (rad).

    Returns:
      (3, 3) rotation matrix ``R`` with ``R @ p`` rotating the column vector ``p``.

    Example:
      >>> import jax.numpy as jnp
      >>> (jnp.round(rot_x(jnp.pi / 2) @ jnp.array([0.0, 1.0, 0.0]), 6) + 0.0).tolist()
      [0.0, 0.0, 1.0]
    """
    return _axis_rotation(a, ("o z z", "z c -s", "z s c"))


def _axis_rotation(a: Array, rows: tuple[str, str, str]) -> Array:
    """(3, 3) rotation about a coordinate axis from its rows' pattern of cos ``c``, sin ``s``, ``-s``,
    one ``o`` and zero ``z`` (exact: only those entries, stacked)."""
    c, s = jnp.cos(a), jnp.sin(a)
    e = {"c": c, "s": s, "-s": -s, "o": jnp.ones_like(a), "z": jnp.zeros_like(a)}
    return jnp.stack([jnp.stack([e[k] for k in row.split()]) for row in rows])


def rot_y(a: Array) -> Array:
    """(3, 3) rotation by ``a`` () rad about +y (right-hand rule), as :func:`rot_x` about +x.

    Example:
      >>> import jax.numpy as jnp
      >>> (jnp.round(rot_y(jnp.pi / 2) @ jnp.array([0.0, 0.0, 1.0]), 6) + 0.0).tolist()
      [1.0, 0.0, 0.0]
    """
    return _axis_rotation(a, ("c z s", "z o z", "-s z c"))


def rot_z(a: Array) -> Array:
    """(3, 3) rotation by ``a`` () rad about +z (right-hand rule), as :func:`rot_x` about +x.

    Example:
      >>> import jax.numpy as jnp
      >>> R = rot_z(jnp.pi / 2)
      >>> (jnp.round(R[:, 0], 6) + 0.0).tolist()  # its first column: where x goes, to y
      [0.0, 1.0, 0.0]
    """
    return _axis_rotation(a, ("c -s z", "s c z", "z z o"))


def plane_frame(normal: Array, reference_axis: Array | None = None) -> Array:
    """Rotation ``R_world_plane`` of the sliding-plane frame P (``docs/model.md``).

    P's z axis is the unit plane normal; its x axis is the normalised projection of the reference
    axis onto the plane (world x by default, world y when world x is within ~25 deg of the
    normal); y = z × x.

    Args:
      normal: (3,) plane normal in the world frame (any positive length), pointing out of the
        surface toward the object.
      reference_axis: optional (3,) world direction that fixes what γ = 0 means (for example the
        direction from the object toward the robot base). Must not be parallel to ``normal``.

    Returns:
      (3, 3) matrix whose columns are P's x, y, z axes expressed in the world frame.

    Example:
      >>> import jax.numpy as jnp
      >>> R = plane_frame(jnp.array([0.0, 0.0, 2.0]))
      >>> bool(jnp.allclose(R, jnp.eye(3)))
      True
    """
    z = normalize(jnp.asarray(normal, dtype=jnp.float32))
    if reference_axis is None:
        wx = jnp.array([1.0, 0.0, 0.0], dtype=z.dtype)
        wy = jnp.array([0.0, 1.0, 0.0], dtype=z.dtype)
        ref = jnp.where(jnp.abs(z[0]) > 0.9, wy, wx)
    else:
        ref = jnp.asarray(reference_axis, dtype=z.dtype)
    x = normalize(ref - jnp.dot(ref, z) * z)
    y = jnp.cross(z, x)
    return jnp.stack([x, y, z], axis=1)


def plane_frame_np(normal: Any, reference_axis: Any = None) -> np.ndarray:
    """Host (NumPy, float64) twin of :func:`plane_frame`: the same rule, for host-side code.

    The simulator's scenes build P with it (``scoopjax.sim.scene``); the traced model uses
    :func:`plane_frame` (float32). The operations are those the scenes used before this function
    existed, so moving them here changed no bit.

    Args:
      normal: (3,) plane normal in the world frame (any positive length).
      reference_axis: optional (3,) world direction fixing x (default world x, or world y when
        world x is within ~25 deg of the normal).

    Returns:
      (3, 3) float64 ``R_world_plane``, columns P's x, y, z in the world.

    Example:
      >>> R = plane_frame_np([1.0, 0.0, 0.0])  # a wall: x falls back to world y
      >>> (R.T + 0.0).tolist()
      [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    """
    z = np.asarray(normal, dtype=float)
    z = z / np.linalg.norm(z)
    if reference_axis is None:
        ref = np.array([0.0, 1.0, 0.0]) if abs(z[0]) > 0.9 else np.array([1.0, 0.0, 0.0])
    else:
        ref = np.asarray(reference_axis, dtype=float)
    x = ref - ref.dot(z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def plane_axes_np(normal: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes of a plane with unit ``normal`` (host, float64).

    P's y and −x of :func:`plane_frame_np` up to rounding (the same reference axis, except at
    exactly |n_x| = 0.9), computed by cross products: the first axis is ``n × ref`` normalised,
    the second ``n × first``. The scene segmentation's rasters and angle bins are built on it
    (``scoopjax.perception``). It is not computed as ``plane_frame_np`` because that would move
    every raster coordinate by rounding, and the redesign that gave the plane frame one home
    (issue 16) had to keep the segmentation bit-identical; unifying the two is a result change
    for a later step.

    Args:
      normal: (3,) unit plane normal (any frame).

    Returns:
      (2, 3) float64 rows: two orthonormal directions spanning the plane.

    Example:
      >>> F = plane_axes_np(np.array([0.0, 0.0, 1.0]))
      >>> (F + 0.0).tolist(), np.allclose(F, plane_frame_np([0.0, 0.0, 1.0])[:, [1, 0]].T * [[1], [-1]])
      ([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]], True)
    """
    n = normal
    e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])


def transform(T: Array, p: Array) -> Array:
    """Apply the (4, 4) rigid transform ``T`` to points ``p`` of shape (..., 3).

    Args:
      T: (4, 4) homogeneous transform ``T_a_b`` (m), mapping frame-b coordinates to frame a.
      p: (..., 3) points in frame b (m).

    Returns:
      (..., 3) the same points in frame a (m).

    Example:
      >>> import jax.numpy as jnp
      >>> T = make_transform(rot_z(jnp.pi / 2), jnp.array([1.0, 0.0, 0.0]))
      >>> jnp.round(transform(T, jnp.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]])), 6).tolist()
      [[1.0, 1.0, 0.0], [1.0, 0.0, 2.0]]
    """
    return p @ T[:3, :3].T + T[:3, 3]


def make_transform(R: Array, t: Array) -> Array:
    """(4, 4) homogeneous transform from a (3, 3) rotation and a (3,) translation.

    Args:
      R: (3, 3) rotation ``R_a_b`` (columns: b's axes in frame a).
      t: (3,) origin of b in frame a (m).

    Returns:
      (4, 4) ``T_a_b`` = [[R, t], [0, 0, 0, 1]], in the dtype of ``R``.

    Example:
      >>> import jax.numpy as jnp
      >>> print(make_transform(jnp.eye(3), jnp.array([0.1, 0.2, 0.3])))
      [[1.  0.  0.  0.1]
       [0.  1.  0.  0.2]
       [0.  0.  1.  0.3]
       [0.  0.  0.  1. ]]
    """
    top = jnp.concatenate([R, t[:, None]], axis=1)
    bottom = jnp.array([[0.0, 0.0, 0.0, 1.0]], dtype=R.dtype)
    return jnp.concatenate([top, bottom], axis=0)


def point_segment_sqdist(p: Array, a: Array, b: Array) -> tuple[Array, Array]:
    """Squared distance from points to a segment, and the segment parameter of the closest point.

    Args:
      p: (..., D) points.
      a: (D,) segment start.
      b: (D,) segment end.

    Returns:
      ``(d2, t)``: (...,) squared distances and (...,) parameters in [0, 1] (0 for a
      zero-length segment).

    Example:
      >>> import jax.numpy as jnp
      >>> p = jnp.array([[0.5, 1.0, 0.0], [2.0, 0.0, 0.0]])
      >>> d2, t = point_segment_sqdist(p, jnp.zeros(3), jnp.array([1.0, 0.0, 0.0]))
      >>> d2.tolist(), t.tolist()
      ([1.0, 1.0], [0.5, 1.0])
    """
    ab = b - a
    ap = p - a
    denom = jnp.dot(ab, ab)
    t = jnp.clip(jnp.sum(ap * ab, axis=-1) / jnp.where(denom > _EPS, denom, 1.0), 0.0, 1.0)
    t = jnp.where(denom > _EPS, t, 0.0)
    diff = ap - t[..., None] * ab
    return jnp.sum(diff * diff, axis=-1), t


def segment_segment_sqdist(p1: Array, q1: Array, p2: Array, q2: Array) -> Array:
    """Squared distance between segments [p1, q1] and [p2, q2] in 3D (robust when parallel).

    Follows the classic clamped closest-point construction (Ericson, *Real-Time Collision
    Detection*, 5.1.9) with guarded divisions.

    Args:
      p1, q1: (..., 3) ends of the first segment(s) (any frame, m).
      p2, q2: (..., 3) ends of the second segment(s) (same frame and shape, m); either segment may
        have zero length.

    Returns:
      (...,) squared distance between the closest points (m²).

    Example:
      >>> import jax.numpy as jnp
      >>> o, ex = jnp.zeros(3), jnp.array([1.0, 0.0, 0.0])
      >>> float(segment_segment_sqdist(o, ex, jnp.array([0.5, -1.0, 2.0]), jnp.array([0.5, 1.0, 2.0])))
      4.0
      >>> float(segment_segment_sqdist(o, ex, jnp.array([0.0, 1.0, 0.0]), jnp.array([1.0, 1.0, 0.0])))  # parallel
      1.0
    """
    # Dot products written out: under vmap, tiny dot_generals and reductions are slow on XLA:CPU.
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = dot(d1, d1), dot(d2, d2), dot(d2, r)
    c, b = dot(d1, r), dot(d1, d2)
    denom = a * e - b * b
    safe_a = jnp.where(a > _EPS, a, 1.0)
    safe_e = jnp.where(e > _EPS, e, 1.0)
    s = jnp.where(denom > _EPS * jnp.maximum(a * e, 1.0), (b * f - c * e) / jnp.where(denom > 0, denom, 1.0), 0.0)
    s = jnp.clip(s, 0.0, 1.0)
    t = (b * s + f) / safe_e
    # Re-clamp t and recompute s where t left [0, 1].
    t_c = jnp.clip(t, 0.0, 1.0)
    s = jnp.where(t != t_c, jnp.clip((t_c * b - c) / safe_a, 0.0, 1.0), s)
    t = t_c
    # Degenerate segments: a point against a segment (or two points).
    s = jnp.where(e <= _EPS, jnp.clip(-c / safe_a, 0.0, 1.0), s)
    t = jnp.where(e <= _EPS, 0.0, t)
    t = jnp.where(a <= _EPS, jnp.clip(f / safe_e, 0.0, 1.0), t)
    s = jnp.where(a <= _EPS, 0.0, s)
    diff = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return dot(diff, diff)


def point_box_sqdist(p: Array, lo: Array, hi: Array) -> Array:
    """Squared distance from points (..., 3) to an axis-aligned box [lo, hi] (0 inside).

    Args:
      p: (..., 3) points in the box's frame (m).
      lo: (3,) lowest corner of the box (m).
      hi: (3,) highest corner of the box (m).

    Returns:
      (...,) squared distances to the box (m²); 0 for points inside or on it.

    Example:
      >>> import jax.numpy as jnp
      >>> p = jnp.array([[0.5, 0.5, 0.5], [2.0, 0.5, 0.5], [2.0, 2.0, 0.5]])
      >>> point_box_sqdist(p, jnp.zeros(3), jnp.ones(3)).tolist()
      [0.0, 1.0, 2.0]
    """
    d = jnp.maximum(jnp.maximum(lo - p, p - hi), 0.0)
    return dot(d, d)
