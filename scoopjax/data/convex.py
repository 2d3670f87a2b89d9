"""Geometry of solids given as unions of convex parts: half-spaces, volume, ray casting, samples.

Every body of the object set (``scoopjax.data.objects``) and of the synthetic scenes
(``scoopjax.data.synthetic``) is a union of convex hulls (``trimesh.Trimesh``). This module holds
the host-side NumPy geometry both build on: a hull's face planes (:func:`halfspaces`), the
Monte-Carlo volume of a union (:func:`union_volume`), rigid transforms of points and parts
(:func:`transform`, :func:`moved`), first hits of rays against hulls (:func:`ray_hull`,
:func:`first_hit`) and against triangles (:func:`first_hit_triangles`), and uniform samples of a
union's boundary (:func:`union_surface_samples`). It imports nothing from the project.

Ray casting is vectorised NumPy against convex hulls given as half-spaces: each ray enters a hull
at the largest entering face parameter and leaves at the smallest leaving one (no optional
dependency: trimesh's ray module needs rtree or embree).

Frames and units: the parts' frame, metres.

Example:
  >>> import trimesh
  >>> from scoopjax.data import convex
  >>> A, b = convex.halfspaces(trimesh.creation.box(extents=(1, 1, 1)))
  >>> float(convex.ray_hull(np.array([0.0, 0, -2]), np.array([[0.0, 0, 1]]), A, b)[0])
  1.5
"""

from __future__ import annotations

import numpy as np
import trimesh


def halfspaces(part: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Face planes of a convex hull: (F, 3) outward unit normals A and (F,) offsets b.

    A point x (same frame as the part, metres) is inside the hull when ``A @ x <= b``. Coplanar
    triangles are merged into one plane.

    Example:
      >>> A, b = halfspaces(trimesh.creation.box(extents=(1, 1, 1)))
      >>> A.shape, bool(np.all(b > 0))
      ((6, 3), True)
    """
    n = np.asarray(part.face_normals, dtype=float)
    d = np.einsum("ij,ij->i", n, np.asarray(part.triangles_center))
    key = np.round(np.c_[n, d] * 1e6).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    return n[first], d[first]


def coplanar_face_sizes(part: trimesh.Trimesh, tol: float = 1e-7) -> np.ndarray:
    """(F,) number of hull vertices lying on each distinct face plane of a convex part.

    Args:
      part: a convex hull (m).
      tol: distance (m) within which a vertex lies on a face plane.

    Example:
      >>> coplanar_face_sizes(trimesh.creation.box(extents=(1, 1, 1))).tolist()  # 4 corners per face
      [4, 4, 4, 4, 4, 4]
    """
    A, b = halfspaces(part)
    v = np.asarray(part.vertices)
    return np.sum(np.abs(v @ A.T - b) <= tol, axis=0)


def union_volume(parts: tuple[trimesh.Trimesh, ...] | list[trimesh.Trimesh], n: int = 60_000) -> float:
    """Volume of the union of convex parts by a fixed-seed Monte Carlo estimate, m³.

    Args:
      parts: convex hulls (m); n: number of uniform samples in their bounding box.

    Example:
      >>> box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
      >>> round(union_volume([box, box.copy()]) * 1e6)  # two coincident 10 cm cubes: 1 litre
      1000
    """
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    pts = np.random.default_rng(0).uniform(lo, hi, size=(n, 3))
    inside = np.zeros(n, dtype=bool)
    for A, b in (halfspaces(p) for p in parts):
        inside |= np.all(pts @ A.T <= b, axis=1)
    return float(np.prod(hi - lo) * inside.mean())


def transform(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (K, 3) points.

    Example:
      >>> T = np.eye(4)
      >>> T[:3, 3] = [1.0, 2.0, 3.0]
      >>> transform(np.zeros((1, 3)), T).tolist()
      [[1.0, 2.0, 3.0]]
    """
    return points @ T[:3, :3].T + T[:3, 3]


def moved(parts, T: np.ndarray) -> tuple[trimesh.Trimesh, ...]:
    """Copies of ``parts`` moved by the (4, 4) transform ``T``.

    Example:
      >>> T = np.eye(4)
      >>> T[2, 3] = 1.0
      >>> moved([trimesh.creation.box(extents=(1, 1, 1))], T)[0].bounds[0].tolist()
      [-0.5, -0.5, 0.5]
    """
    out = []
    for p in parts:
        q = p.copy()
        q.apply_transform(T)
        out.append(q)
    return tuple(out)


def halfspaces_world(parts) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(A, b, vertices) for each convex part (:func:`halfspaces` and its (V, 3) vertices).

    Example:
      >>> [(A.shape, V.shape) for A, b, V in halfspaces_world([trimesh.creation.box(extents=(1, 1, 1))])]
      [((6, 3), (8, 3))]
    """
    out = []
    for p in parts:
        A, b = halfspaces(p)
        out.append((A, b, np.asarray(p.vertices)))
    return out


def ray_hull(o: np.ndarray, d: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) entry parameter t of rays o + t d (o (3,) or (K, 3), d (K, 3)) into {A x ≤ b}; inf on a miss.

    Example:
      >>> A, b = halfspaces(trimesh.creation.box(extents=(1, 1, 1)))
      >>> ray_hull(np.array([0.0, 0, -2]), np.array([[0.0, 0, 1], [1.0, 0, 0]]), A, b).tolist()
      [1.5, inf]
    """
    num = b - (o @ A.T if o.ndim == 1 else o @ A.T)  # (F,) or (K, F)
    den = d @ A.T  # (K, F)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    entering, leaving = den < 0, den > 0
    t_in = np.max(np.where(entering, t, -np.inf), axis=1)
    t_out = np.min(np.where(leaving, t, np.inf), axis=1)
    parallel_out = np.any((den == 0) & (np.broadcast_to(num, den.shape) < 0), axis=1)
    hit = (t_in <= t_out) & (t_in > 0) & ~parallel_out
    return np.where(hit, t_in, np.inf)


def first_hit(o: np.ndarray, d: np.ndarray, parts) -> np.ndarray:
    """(K,) first-hit parameter of rays from o (3,) along d (K, 3) against convex parts.

    Rays are pruned per part by its bounding sphere (scattered rays have no pixel box).

    Example:
      >>> parts = [trimesh.creation.box(extents=(1, 1, 1))]
      >>> first_hit(np.array([0.0, 0, -2]), np.array([[0.0, 0, 2], [0.0, 2, 0]]), parts).tolist()
      [0.75, inf]
    """
    best = np.full(len(d), np.inf)
    dn = d / np.linalg.norm(d, axis=1, keepdims=True)
    for A, b, V in halfspaces_world(parts):
        c = V.mean(0)
        r = np.max(np.linalg.norm(V - c, axis=1))
        w = c - o
        along = dn @ w
        miss = np.sum(w * w) - along**2 > r * r
        idx = np.flatnonzero(~miss)
        if idx.size:
            best[idx] = np.minimum(best[idx], ray_hull(o, d[idx], A, b))
    return best


def first_hit_triangles(o: np.ndarray, d: np.ndarray, tris: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """(K,) first-hit parameter of rays o + t d against (T, 3, 3) triangles (Möller–Trumbore).

    Example:
      >>> tri = np.array([[[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]])  # in the plane z = 0
      >>> first_hit_triangles(np.array([0.0, 0, -2]), np.array([[0.0, 0, 1], [0.0, 0, -1]]), tri).tolist()
      [2.0, inf]
    """
    e1, e2, v0 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0], tris[:, 0]
    best = np.full(len(d), np.inf)
    for s in range(0, len(d), chunk):
        dd = d[s:s + chunk, None, :]
        p = np.cross(dd, e2[None])
        det = np.sum(p * e1[None], axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = o - v0
            u = np.sum(tv[None] * p, axis=-1) * inv
            q = np.cross(tv, e1)
            v = np.sum(dd * q[None], axis=-1) * inv
            t = np.sum(e2 * q, axis=-1)[None] * inv
        ok = (np.abs(det) > 1e-15) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
        best[s:s + chunk] = np.min(np.where(ok, t, np.inf), axis=1)
    return best


def union_surface_samples(rng: np.random.Generator, parts, n: int) -> np.ndarray:
    """(n, 3) points uniform over the boundary of the union of convex ``parts`` (their frame, m).

    Points are drawn area-weighted on every part's faces and kept when they lie inside no other
    part (faces shared by two parts are inside-or-on both, hence rejected).

    Example:
      >>> parts = [trimesh.creation.box(extents=(0.1, 0.1, 0.1))]
      >>> union_surface_samples(np.random.default_rng(0), parts, 100).shape
      (100, 3)
    """
    tris = np.concatenate([np.asarray(p.triangles) for p in parts])
    owner = np.concatenate([np.full(len(p.faces), k) for k, p in enumerate(parts)])
    area = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1) / 2
    hs = halfspaces_world(parts)
    out, have = [], 0
    for _ in range(50):
        m = max(2 * (n - have), 64)
        f = rng.choice(len(tris), size=m, p=area / area.sum())
        r1, r2 = rng.random(m), rng.random(m)
        s = np.sqrt(r1)
        pts = (1 - s)[:, None] * tris[f, 0] + (s * (1 - r2))[:, None] * tris[f, 1] + (s * r2)[:, None] * tris[f, 2]
        keep = np.ones(m, dtype=bool)
        if len(parts) > 1:
            for k, (A, b, _) in enumerate(hs):
                other = owner[f] != k
                inside = np.all(pts[other] @ A.T <= b + 1e-7, axis=1)
                keep[np.flatnonzero(other)[inside]] = False
        out.append(pts[keep])
        have += int(keep.sum())
        if have >= n:
            break
    return np.concatenate(out)[:n]
