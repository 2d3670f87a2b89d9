"""Mesh primitives of the object set: polygons, prisms, lofts, solids of revolution.

The host-side builders ``scoopjax.data.objects`` makes every object from: each returns new
``trimesh.Trimesh`` objects (or polygon arrays), closed surfaces for ``Object.mesh`` and convex
pieces for ``Object.parts`` (lofts and revolved solids come as both: :func:`loft` /
:func:`loft_parts`, :func:`revolve` / :func:`revolve_parts`). Round sections are polygons of
``SIDES`` sides, so that every hull face stays under MJX's coplanar-vertex limit
(``scoopjax.data.objects.MAX_FACE_VERTICES``; there are no true cylinders).

Frames and units: the builder's frame; ``scoopjax.data.objects`` builds in millimetres and scales
to metres at the end, so lengths here are in whatever unit the caller uses.

Example:
  >>> from scoopjax.data import shapes
  >>> m = shapes.prism(shapes.ngon(1.0), 0.0, 1.0)  # a 16-gon prism
  >>> m.is_convex, len(m.vertices)
  (True, 32)
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scoopjax.data import convex

SIDES = 16
"""Polygon sides used for round sections (≤ 18 keeps every face under MAX_FACE_VERTICES)."""


def ngon(radius_x: float, radius_y: float | None = None, sides: int = SIDES,
         phase: float = 0.0) -> np.ndarray:
    """(sides, 2) polygon vertices on an ellipse, counter-clockwise.

    Example:
      >>> np.round(ngon(1.0, sides=4), 6).tolist()
      [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.0, -1.0]]
    """
    ry = radius_x if radius_y is None else radius_y
    a = phase + 2.0 * np.pi * np.arange(sides) / sides
    return np.stack([radius_x * np.cos(a), ry * np.sin(a)], axis=1)


def hull(points: np.ndarray) -> trimesh.Trimesh:
    """Convex hull of (K, 3) points as a closed trimesh.

    Example:
      >>> m = hull(np.r_[np.zeros((1, 3)), np.eye(3)])  # a corner tetrahedron
      >>> m.is_convex, round(float(m.volume), 6)
      (True, 0.166667)
    """
    return trimesh.convex.convex_hull(np.asarray(points, dtype=float))


def box(size: tuple[float, float, float], center=(0.0, 0.0, 0.0),
        T: np.ndarray | None = None) -> trimesh.Trimesh:
    """Box of ``size`` (m) centred at ``center``, then moved by ``T``.

    Example:
      >>> np.round(box((0.1, 0.2, 0.3), (0.0, 0.0, 0.15)).bounds, 6).tolist()
      [[-0.05, -0.1, 0.0], [0.05, 0.1, 0.3]]
    """
    m = trimesh.creation.box(extents=size)
    m.apply_translation(center)
    if T is not None:
        m.apply_transform(T)
    return m


def prism(poly: np.ndarray, z0: float, z1: float, T: np.ndarray | None = None) -> trimesh.Trimesh:
    """Convex prism of a convex (K, 2) polygon between heights z0 < z1, then moved by ``T``.

    Example:
      >>> m = prism(ngon(1.0, sides=6), 0.0, 2.0)
      >>> len(m.vertices), round(float(m.extents[2]), 6)
      (12, 2.0)
    """
    pts = np.concatenate([np.c_[poly, np.full(len(poly), z0)], np.c_[poly, np.full(len(poly), z1)]])
    if T is not None:
        pts = convex.transform(pts, T)
    return hull(pts)


def frame_along(tangent: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(3, 3) columns (u, v, t): t along ``tangent``, u as close to ``up`` as possible.

    Example:
      >>> F = frame_along(np.array([2.0, 0, 0]), np.array([0.0, 0, 1]))
      >>> (F.T + 0.0).tolist()  # rows u, v, t
      [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]
    """
    t = tangent / np.linalg.norm(tangent)
    u = up - np.dot(up, t) * t
    if np.linalg.norm(u) < 1e-9:
        u = np.cross(t, [1.0, 0.0, 0.0])
    u = u / np.linalg.norm(u)
    return np.stack([u, np.cross(t, u), t], axis=1)


def rings_along(centres: np.ndarray, radii_u: np.ndarray, radii_v: np.ndarray,
                up=(0.0, 0.0, 1.0), sides: int = 10) -> list[np.ndarray]:
    """Polygon rings (sides, 3) perpendicular to the polyline ``centres`` (M, 3).

    Example:
      >>> rings = rings_along(np.c_[np.zeros(3), np.zeros(3), [0.0, 1, 2]], np.ones(3), np.ones(3))
      >>> len(rings), rings[0].shape
      (3, (10, 3))
    """
    centres = np.asarray(centres, dtype=float)
    tang = np.gradient(centres, axis=0)
    rings = []
    for c, t, ru, rv in zip(centres, tang, radii_u, radii_v, strict=True):
        F = frame_along(t, np.asarray(up, dtype=float))
        poly = ngon(ru, rv, sides, phase=np.pi / sides)
        rings.append(c + poly[:, :1] * F[:, 0] + poly[:, 1:] * F[:, 1])
    return rings


def loft(rings: list[np.ndarray]) -> trimesh.Trimesh:
    """Closed surface through polygon rings of equal size, capped by fans at both ends.

    Example:
      >>> rings = rings_along(np.c_[np.zeros(3), np.zeros(3), [0.0, 1, 2]], np.ones(3), np.ones(3))
      >>> m = loft(rings)
      >>> m.is_watertight, bool(m.volume > 0)
      (True, True)
    """
    R, S = len(rings), len(rings[0])
    verts = np.concatenate(rings + [rings[0].mean(0, keepdims=True), rings[-1].mean(0, keepdims=True)])
    faces = []
    for r in range(R - 1):
        for s in range(S):
            a, b = r * S + s, r * S + (s + 1) % S
            c, d = b + S, a + S
            faces += [[a, b, c], [a, c, d]]
    c0, c1 = R * S, R * S + 1
    for s in range(S):
        faces.append([c0, (s + 1) % S, s])
        faces.append([c1, (R - 1) * S + s, (R - 1) * S + (s + 1) % S])
    return oriented(trimesh.Trimesh(verts, np.asarray(faces), process=True))


def loft_parts(rings: list[np.ndarray]) -> list[trimesh.Trimesh]:
    """Convex pieces of a loft: the hull of each pair of consecutive rings.

    Example:
      >>> rings = rings_along(np.c_[np.zeros(3), np.zeros(3), [0.0, 1, 2]], np.ones(3), np.ones(3))
      >>> [p.is_convex for p in loft_parts(rings)]
      [True, True]
    """
    return [hull(np.concatenate([a, b])) for a, b in zip(rings[:-1], rings[1:], strict=True)]


def oriented(m: trimesh.Trimesh) -> trimesh.Trimesh:
    """``m`` with outward faces (flip the winding when the signed volume is negative).

    Example:
      >>> m = box((1.0, 1.0, 1.0))
      >>> _ = m.invert()  # inward faces: a negative volume
      >>> round(float(oriented(m).volume), 6)
      1.0
    """
    if m.volume < 0:
        m.invert()
    return m


def revolve(loop_rz: np.ndarray, sides: int = SIDES) -> trimesh.Trimesh:
    """Closed surface of revolution (about +z) of a closed (P, 2) profile loop of (r, z) points.

    Points with r = 0 lie on the axis and become one vertex each.

    Example:
      >>> m = revolve(np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]]))  # a 16-sided disc
      >>> m.is_watertight, len(m.vertices)
      (True, 34)
    """
    loop = np.asarray(loop_rz, dtype=float)
    P = len(loop)
    ang = 2.0 * np.pi * np.arange(sides) / sides
    verts, index = [], np.zeros((P, sides), dtype=int)
    for i, (r, z) in enumerate(loop):
        if r <= 1e-12:
            index[i] = len(verts)
            verts.append([0.0, 0.0, z])
        else:
            index[i] = len(verts) + np.arange(sides)
            verts += [[r * math.cos(a), r * math.sin(a), z] for a in ang]
    faces = []
    for i in range(P):
        k = (i + 1) % P
        for j in range(sides):
            jj = (j + 1) % sides
            q = [index[i, j], index[k, j], index[k, jj], index[i, jj]]
            for tri in ([q[0], q[1], q[2]], [q[0], q[2], q[3]]):
                if len(set(tri)) == 3:
                    faces.append(tri)
    return oriented(trimesh.Trimesh(np.asarray(verts), np.asarray(faces), process=True))


def revolve_parts(quads_rz: list[np.ndarray], sides: int = SIDES) -> list[trimesh.Trimesh]:
    """Convex pieces of a revolved solid: each convex (4, 2) profile quad swept over each sector.

    A quad with an edge on the axis (r = 0) is swept all the way round as one hull (a disc).

    Example:
      >>> len(revolve_parts([np.array([[1.0, 0], [2, 0], [2, 1], [1, 1]])]))  # a ring: one hull per sector
      16
    """
    ang = 2.0 * np.pi * np.arange(sides + 1) / sides
    parts = []
    for quad in quads_rz:
        quad = np.asarray(quad, dtype=float)

        def at(a, q=quad):
            return np.c_[q[:, 0] * math.cos(a), q[:, 0] * math.sin(a), q[:, 1]]

        if np.min(quad[:, 0]) <= 1e-12:
            parts.append(hull(np.concatenate([at(a) for a in ang[:-1]])))
        else:
            parts += [hull(np.concatenate([at(a0), at(a1)])) for a0, a1 in zip(ang[:-1], ang[1:], strict=True)]
    return parts


def shell_quads(outer: np.ndarray, inner: np.ndarray) -> list[np.ndarray]:
    """Profile quads between matching (P, 2) outer and inner (r, z) polylines.

    Example:
      >>> shell_quads(np.array([[2.0, 0], [2, 1]]), np.array([[1.0, 0], [1, 1]]))[0].tolist()
      [[2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 0.0]]
    """
    return [np.stack([outer[i], outer[i + 1], inner[i + 1], inner[i]]) for i in range(len(outer) - 1)]


def solid_quads(profile: np.ndarray) -> list[np.ndarray]:
    """Profile quads of a solid of revolution whose (P, 2) profile runs from axis to axis.

    Example:
      >>> solid_quads(np.array([[1.0, 0], [1, 1]]))[0].tolist()
      [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    """
    return [np.array([[0.0, a[1]], a, b, [0.0, b[1]]]) for a, b in zip(profile[:-1], profile[1:], strict=True)]


def concat(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One mesh holding several closed components (vertices not merged across components).

    Example:
      >>> m = concat([box((1.0, 1.0, 1.0)), box((1.0, 1.0, 1.0), (3.0, 0.0, 0.0))])
      >>> len(m.vertices), len(m.split(only_watertight=True))
      (16, 2)
    """
    verts, faces, off = [], [], 0
    for m in meshes:
        verts.append(np.asarray(m.vertices))
        faces.append(np.asarray(m.faces) + off)
        off += len(m.vertices)
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
