"""The paper's object set (Turco et al., Table II, plus Experiment 3's candy tube and box).

Every object is built procedurally and deterministically from a few convex primitives (polygonal
prisms, lofted rings, sectors of a revolved profile), so that one definition yields both

* ``mesh``: a closed surface for sampling and pictures. It is the concatenation of a few closed
  components (for example the mug's body and its handle), each watertight; where components meet
  they overlap by at most a few millimetres inside the solid.
* ``parts``: a convex decomposition that MuJoCo and MJX accept (``SIMULATION.md``): at most
  ``MAX_HULL_VERTICES`` vertices per hull and no coplanar face with more than
  ``MAX_FACE_VERTICES`` vertices (polygons have at most 18 sides; there are no true cylinders).
  The union of the parts is the object's solid; ``scoopjax.data.synthetic`` ray-casts and samples it.

Frames and units: metres and kilograms. An object's own frame has the object resting on z = 0 in
its default pose, with its bounding box centred on x = y = 0. Other stable resting poses are in
``Object.rest_poses`` (4 × 4 transforms ``T_world_object`` that put the object on z = 0, centred).

Sizes and masses are the paper's (Table II); the paper lists sizes as unordered dimensions, so
which dimension lies along which axis is this module's choice, stated in each object's
``description``. Meshes are generated at load time (cached); ``python -m scoopjax.data.objects --write
DIR`` exports them as OBJ/STL files with a JSON index.

Example:
  >>> from scoopjax.data import objects
  >>> obj = objects.load("metal_mug")
  >>> round(obj.mass_kg, 3), obj.mesh.is_watertight, len(obj.parts) > 10
  (0.118, True, True)
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import pathlib
from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np
import trimesh

MAX_HULL_VERTICES = 100
"""MJX handles convex hulls up to about this many vertices well (``SIMULATION.md``)."""
MAX_FACE_VERTICES = 20
"""MJX decimates coplanar faces with more vertices, which changes contact results."""
_SIDES = 16
"""Polygon sides used for round sections (≤ 18 keeps every face under MAX_FACE_VERTICES)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Object:
    """One object of the set, in its own frame (resting on z = 0, centred in x and y).

    The trimesh members are shared by every ``load`` of the same name (cached): copy them before
    changing them.

    Example:
      >>> o = load("gelatin_box")
      >>> o.name, o.paper_id, o.size_m
      ('gelatin_box', 9, (0.028, 0.085, 0.073))
    """

    name: str
    """Identifier used by ``load`` (snake case, e.g. ``"metal_mug"``)."""
    paper_id: int | None
    """ID in the paper's Table II (1–12), None for Experiment 3's candy tube and box."""
    mass_kg: float
    """Mass from the paper, kg."""
    size_m: tuple[float, ...]
    """The paper's size figures, metres, in the paper's order (diameter first for round ones)."""
    mesh: trimesh.Trimesh
    """Closed surface (vertices in metres, object frame); concatenation of watertight components."""
    parts: tuple[trimesh.Trimesh, ...]
    """Convex hulls (object frame, metres) whose union is the solid; each fits MuJoCo/MJX."""
    rest_poses: Mapping[str, np.ndarray]
    """Named (4, 4) transforms T_world_object of stable resting poses; ``"default"`` is identity."""
    description: str
    """What the shape is and how the paper's dimensions map onto the axes."""

    @property
    def extents_m(self) -> np.ndarray:
        """(3,) axis-aligned extents of the mesh in the object frame, metres.

        Example:
          >>> np.round(load("gelatin_box").extents_m, 3).tolist()
          [0.085, 0.073, 0.028]
        """
        return np.asarray(self.mesh.extents, dtype=float)

    @property
    def density_kg_m3(self) -> float:
        """Uniform density that gives ``mass_kg`` for the union of the parts, kg/m³.

        Example:
          >>> round(load("gelatin_box").density_kg_m3)  # 97 g in 85 × 73 × 28 mm
          558
        """
        return self.mass_kg / _union_volume(self.parts)


# ----------------------------------------------------------------------------------------------
# Geometry helpers (host-side numpy; every function returns new meshes)
# ----------------------------------------------------------------------------------------------


def _ngon(radius_x: float, radius_y: float | None = None, sides: int = _SIDES,
          phase: float = 0.0) -> np.ndarray:
    """(sides, 2) polygon vertices on an ellipse, counter-clockwise."""
    ry = radius_x if radius_y is None else radius_y
    a = phase + 2.0 * np.pi * np.arange(sides) / sides
    return np.stack([radius_x * np.cos(a), ry * np.sin(a)], axis=1)


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    """Convex hull of (K, 3) points as a closed trimesh."""
    return trimesh.convex.convex_hull(np.asarray(points, dtype=float))


def _transform(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (K, 3) points."""
    return points @ T[:3, :3].T + T[:3, 3]


def _box(size: tuple[float, float, float], center=(0.0, 0.0, 0.0),
         T: np.ndarray | None = None) -> trimesh.Trimesh:
    """Box of ``size`` (m) centred at ``center``, then moved by ``T``."""
    m = trimesh.creation.box(extents=size)
    m.apply_translation(center)
    if T is not None:
        m.apply_transform(T)
    return m


def _prism(poly: np.ndarray, z0: float, z1: float, T: np.ndarray | None = None) -> trimesh.Trimesh:
    """Convex prism of a convex (K, 2) polygon between heights z0 < z1, then moved by ``T``."""
    pts = np.concatenate([np.c_[poly, np.full(len(poly), z0)], np.c_[poly, np.full(len(poly), z1)]])
    if T is not None:
        pts = _transform(pts, T)
    return _hull(pts)


def _frame_along(tangent: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(3, 3) columns (u, v, t): t along ``tangent``, u as close to ``up`` as possible."""
    t = tangent / np.linalg.norm(tangent)
    u = up - np.dot(up, t) * t
    if np.linalg.norm(u) < 1e-9:
        u = np.cross(t, [1.0, 0.0, 0.0])
    u = u / np.linalg.norm(u)
    return np.stack([u, np.cross(t, u), t], axis=1)


def _rings_along(centres: np.ndarray, radii_u: np.ndarray, radii_v: np.ndarray,
                 up=(0.0, 0.0, 1.0), sides: int = 10) -> list[np.ndarray]:
    """Polygon rings (sides, 3) perpendicular to the polyline ``centres`` (M, 3)."""
    centres = np.asarray(centres, dtype=float)
    tang = np.gradient(centres, axis=0)
    rings = []
    for c, t, ru, rv in zip(centres, tang, radii_u, radii_v, strict=True):
        F = _frame_along(t, np.asarray(up, dtype=float))
        poly = _ngon(ru, rv, sides, phase=np.pi / sides)
        rings.append(c + poly[:, :1] * F[:, 0] + poly[:, 1:] * F[:, 1])
    return rings


def _loft(rings: list[np.ndarray]) -> trimesh.Trimesh:
    """Closed surface through polygon rings of equal size, capped by fans at both ends."""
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
    return _oriented(trimesh.Trimesh(verts, np.asarray(faces), process=True))


def _loft_parts(rings: list[np.ndarray]) -> list[trimesh.Trimesh]:
    """Convex pieces of a loft: the hull of each pair of consecutive rings."""
    return [_hull(np.concatenate([a, b])) for a, b in zip(rings[:-1], rings[1:], strict=True)]


def _oriented(m: trimesh.Trimesh) -> trimesh.Trimesh:
    """``m`` with outward faces (flip the winding when the signed volume is negative)."""
    if m.volume < 0:
        m.invert()
    return m


def _revolve(loop_rz: np.ndarray, sides: int = _SIDES) -> trimesh.Trimesh:
    """Closed surface of revolution (about +z) of a closed (P, 2) profile loop of (r, z) points.

    Points with r = 0 lie on the axis and become one vertex each.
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
    return _oriented(trimesh.Trimesh(np.asarray(verts), np.asarray(faces), process=True))


def _revolve_parts(quads_rz: list[np.ndarray], sides: int = _SIDES) -> list[trimesh.Trimesh]:
    """Convex pieces of a revolved solid: each convex (4, 2) profile quad swept over each sector.

    A quad with an edge on the axis (r = 0) is swept all the way round as one hull (a disc).
    """
    ang = 2.0 * np.pi * np.arange(sides + 1) / sides
    parts = []
    for quad in quads_rz:
        quad = np.asarray(quad, dtype=float)

        def at(a, q=quad):
            return np.c_[q[:, 0] * math.cos(a), q[:, 0] * math.sin(a), q[:, 1]]

        if np.min(quad[:, 0]) <= 1e-12:
            parts.append(_hull(np.concatenate([at(a) for a in ang[:-1]])))
        else:
            parts += [_hull(np.concatenate([at(a0), at(a1)])) for a0, a1 in zip(ang[:-1], ang[1:])]
    return parts


def _shell_quads(outer: np.ndarray, inner: np.ndarray) -> list[np.ndarray]:
    """Profile quads between matching (P, 2) outer and inner (r, z) polylines."""
    return [np.stack([outer[i], outer[i + 1], inner[i + 1], inner[i]]) for i in range(len(outer) - 1)]


def _solid_quads(profile: np.ndarray) -> list[np.ndarray]:
    """Profile quads of a solid of revolution whose (P, 2) profile runs from axis to axis."""
    return [np.array([[0.0, a[1]], a, b, [0.0, b[1]]]) for a, b in zip(profile[:-1], profile[1:], strict=True)]


def _concat(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One mesh holding several closed components (vertices not merged across components)."""
    verts, faces, off = [], [], 0
    for m in meshes:
        verts.append(np.asarray(m.vertices))
        faces.append(np.asarray(m.faces) + off)
        off += len(m.vertices)
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)


def _union_volume(parts: tuple[trimesh.Trimesh, ...] | list[trimesh.Trimesh], n: int = 60_000) -> float:
    """Volume of the union of convex parts by a fixed-seed Monte Carlo estimate, m³."""
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    pts = np.random.default_rng(0).uniform(lo, hi, size=(n, 3))
    inside = np.zeros(n, dtype=bool)
    for A, b in (halfspaces(p) for p in parts):
        inside |= np.all(pts @ A.T <= b, axis=1)
    return float(np.prod(hi - lo) * inside.mean())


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

    Example:
      >>> coplanar_face_sizes(load("gelatin_box").parts[0]).tolist()  # a box: 4 corners per face
      [4, 4, 4, 4, 4, 4]
    """
    A, b = halfspaces(part)
    v = np.asarray(part.vertices)
    return np.sum(np.abs(v @ A.T - b) <= tol, axis=0)


def _place(mesh: trimesh.Trimesh, parts: list[trimesh.Trimesh],
           scale: tuple[float, float, float] | None = None):
    """Scale (optional) then move so the solid rests on z = 0 with its box centred in x, y."""
    S = np.eye(4)
    if scale is not None:
        ext = mesh.extents
        S[:3, :3] = np.diag([s / e if s else 1.0 for s, e in zip(scale, ext, strict=True)])
    lo, hi = _transform(mesh.vertices, S).min(0), _transform(mesh.vertices, S).max(0)
    S[:3, 3] = [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]]
    mesh = mesh.copy()
    mesh.apply_transform(S)
    out = []
    for p in parts:
        q = p.copy()
        q.apply_transform(S)
        out.append(q)
    return mesh, out


def _pose(R: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    """(4, 4) T that rotates by R and then rests the rotated mesh on z = 0, centred in x, y."""
    v = np.asarray(mesh.vertices) @ R.T
    lo, hi = v.min(0), v.max(0)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]]
    return T


_RX90 = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
_RY90 = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
_RZ90 = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
_RX180 = np.diag([1.0, -1, -1])


# ----------------------------------------------------------------------------------------------
# The objects (millimetres inside the builders for readability; converted to metres at the end)
# ----------------------------------------------------------------------------------------------


def _banana():
    s = np.linspace(0.0, 1.0, 10)
    bend = np.deg2rad(70.0)  # arc angle of the centre line
    R = 95.0 / math.sin(bend / 2)  # chord of 190 mm
    a = -bend / 2 + bend * s
    centres = np.c_[R * np.sin(a), R * np.cos(a) - R * math.cos(bend / 2), np.zeros_like(s)]
    radius = 4.0 + 14.0 * np.sin(np.pi * s) ** 0.5
    rings = _rings_along(centres, radius, radius * 0.95, sides=10)
    return _loft(rings), _loft_parts(rings), (190.0, 0.0, 36.0), (
        "curved banana lying on its side: a lofted 10-gon tube, 36 mm thick (z), bent over a 70° "
        "arc in the table plane with a 190 mm chord along x")


def _apple():
    z = np.linspace(0.0, 75.0, 9)
    u = z / 75.0
    r = 37.5 * np.sin(np.pi * np.clip(0.08 + 0.9 * u, 0, 1)) ** 0.7 * (0.92 + 0.08 * u)
    r[0], r[-1] = 12.0, 9.0
    profile = np.c_[r, z]
    loop = np.concatenate([[[0.0, 0.0]], profile, [[0.0, 75.0]]])
    body, parts = _revolve(loop), _revolve_parts(_solid_quads(profile))
    stem = _prism(_ngon(2.0, sides=6), 74.0, 84.0)
    return _concat([body, stem]), parts + [stem], (75.0, 75.0, 0.0), (
        "apple: a 16-sided solid of revolution 75 mm across with flattened poles, plus a stem")


def _toy_dolphin():
    s = np.linspace(0.0, 1.0, 9)
    centres = np.c_[200.0 * s - 100.0, np.zeros_like(s), 30.0 + 6.0 * np.sin(np.pi * s)]
    r = 4.0 + 28.0 * np.sin(np.pi * np.clip(s * 1.1, 0, 1)) ** 0.8
    r[-1] = 5.0
    rings = _rings_along(centres, r, 0.85 * r, up=(0.0, 1.0, 0.0), sides=12)
    body, parts = _loft(rings), _loft_parts(rings)
    dorsal = _hull(np.array([[-25, -3, 50], [15, -3, 50], [-25, 3, 50], [15, 3, 50], [-35, 0, 90], [-32, 0, 88]], float))
    fins = []
    for side in (-1.0, 1.0):
        fins.append(_hull(np.array([[-30, 15 * side, 25], [-5, 15 * side, 25], [-30, 15 * side, 31],
                                    [-5, 15 * side, 31], [-35, 40 * side, 4], [-28, 40 * side, 2]], float)))
    fluke = _hull(np.array([[88, -4, 32], [88, 4, 32], [88, -4, 38], [88, 4, 38],
                            [104, -34, 33], [104, 34, 33], [96, -36, 35], [96, 36, 35]], float))
    comps = [body, dorsal, *fins, fluke]
    return _concat(comps), parts + [dorsal, *fins, fluke], (200.0, 80.0, 90.0), (
        "toy dolphin lying on its belly: lofted 12-gon body along x (200 mm), dorsal fin up "
        "(90 mm tall), pectoral fins and tail flukes spread across y (80 mm)")


def _spring_clamp():
    comps = []
    pivot_x = 20.0
    for side in (-1.0, 1.0):
        ang = math.radians(18.0) * side
        T = np.eye(4)
        T[:3, :3] = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0], [0, 0, 1]])
        T[:3, 3] = [pivot_x, 0.0, 0.0]
        # handle: a long tapered plate going back (−x) from the pivot, rising toward the spring
        comps.append(_hull(np.array([[-5, -6, 4], [-5, 6, 4], [-5, -6, 16], [-5, 6, 16],
                                     [-85, -9, 0], [-85, 9, 0], [-85, -9, 8], [-85, 9, 8]], float) @ T[:3, :3].T
                           + T[:3, 3]))
        # jaw: a short pointed plate going forward (+x), slightly converging
        jaw = np.array([[0, -5, 3], [0, 5, 3], [0, -5, 14], [0, 5, 14],
                        [30, -3 + 6 * side, 0], [30, 3 + 6 * side, 0], [30, -3 + 6 * side, 9], [30, 3 + 6 * side, 9]], float)
        comps.append(_hull(jaw + [pivot_x, 6.0 * side, 0.0]))
    spring = _prism(_ngon(13.5, sides=12), 0.0, 20.0, T=_rot_about_y_at(pivot_x, 13.5))
    comps.append(spring)
    return _concat(comps), comps, (115.0, 90.0, 27.0), (
        "spring clamp lying flat: two handles in a V behind a 12-gon spring coil, two jaws in "
        "front; 115 mm along x, 90 mm across y, 27 mm thick (z, the coil's diameter)")


def _rot_about_y_at(x: float, z: float) -> np.ndarray:
    """(4, 4) transform turning a prism along z into one along y, centred at (x, −10, z) mm."""
    T = np.eye(4)
    T[:3, :3] = _RX90
    T[:3, 3] = [x, 10.0, z]
    return T


def _pasta_pack():
    m = _box((182.0, 114.0, 65.0), (0, 0, 32.5))
    return m, [m], (182.0, 114.0, 65.0), "pasta pack: a box lying on its largest face (182 × 114 × 65 mm, z up)"


def _metal_mug():
    ro, ri, h, tb = 40.0, 37.0, 82.0, 4.0
    loop = np.array([[0, 0], [ro, 0], [ro, h], [ri, h], [ri, tb], [0, tb]], float)
    body = _revolve(loop)
    parts = _revolve_parts([np.array([[0, 0], [ro, 0], [ro, tb], [0, tb]], float),
                            np.array([[ri, tb], [ro, tb], [ro, h], [ri, h]], float)])
    t = np.linspace(-np.pi / 2, np.pi / 2, 7)
    centres = np.c_[ro - 3.0 + 28.0 * np.cos(t), np.zeros_like(t), 45.0 + 25.0 * np.sin(t)]
    rings = _rings_along(centres, np.full(7, 5.0), np.full(7, 7.0), up=(0.0, 1.0, 0.0), sides=8)
    handle = _loft(rings)
    return _concat([body, handle]), parts + _loft_parts(rings), (0.0, 0.0, 82.0), (
        "metal mug: hollow 16-sided cup 80 mm across and 82 mm tall (3 mm wall, 4 mm bottom) with "
        "a lofted C handle on +x")


def _metal_bowl():
    z = np.array([0.0, 8.0, 22.0, 38.0, 53.0])
    ro = np.array([38.0, 56.0, 70.0, 77.0, 79.5])
    outer = np.c_[ro, z]
    inner = np.c_[ro - 2.5, np.maximum(z, 3.0)]
    inner[0] = [ro[0] - 2.5 - 3.0, 3.0]
    loop = np.concatenate([[[0.0, 0.0]], outer, inner[::-1], [[0.0, 3.0]]])
    parts = _revolve_parts([np.array([[0, 0], outer[0], inner[0], [0, 3.0]])] + _shell_quads(outer, inner))
    return _revolve(loop), parts, (159.0, 159.0, 53.0), (
        "metal bowl: hollow 16-sided bowl 159 mm across and 53 mm tall, 2.5 mm wall, 3 mm bottom")


def _cracker_box():
    m = _box((158.0, 60.0, 210.0), (0, 0, 105.0))
    return m, [m], (158.0, 60.0, 210.0), "cracker box standing upright: 158 (x) × 60 (y) × 210 (z) mm"


def _gelatin_box():
    m = _box((85.0, 73.0, 28.0), (0, 0, 14.0))
    return m, [m], (85.0, 73.0, 28.0), "gelatin box lying flat: 85 (x) × 73 (y) × 28 (z) mm"


def _screwdriver():
    T = np.eye(4)
    T[:3, :3] = _RY90.T  # prism axis z → +x
    handle = _prism(_ngon(15.5, sides=12), -95.0, 0.0, T=T)
    collar = _prism(_ngon(9.0, sides=10), 0.0, 8.0, T=T)
    shaft = _prism(_ngon(3.0, sides=8), 8.0, 110.0, T=T)
    tip = _hull(_transform(np.array([[-3.0, -3.0, 110], [3, -3, 110], [-3, 3, 110], [3, 3, 110],
                                     [-0.6, -3.0, 120], [0.6, -3.0, 120], [-0.6, 3.0, 120], [0.6, 3.0, 120]]), T))
    comps = [handle, collar, shaft, tip]
    return _concat(comps), comps, (215.0, 31.0, 31.0), (
        "screwdriver lying along x: 12-gon handle 31 mm across and 95 mm long, collar, 6 mm shaft "
        "and flat tip, 215 mm overall; the shaft does not touch the table")


def _chips_can():
    m = _prism(_ngon(37.5, sides=18), 0.0, 250.0)
    return m, [m], (75.0, 75.0, 250.0), "chips can standing: 18-gon prism 75 mm across, 250 mm tall"


def _plastic_funnel():
    # mouth down on the table, spout up; outer (r, z) and inner surfaces 2 mm apart
    outer = np.array([[62.5, 0.0], [62.5, 8.0], [9.0, 75.0], [6.0, 115.0]])
    inner = np.array([[60.5, 0.0], [60.5, 8.0], [7.0, 74.0], [4.0, 115.0]])
    loop = np.concatenate([outer, inner[::-1]])
    parts = _revolve_parts(_shell_quads(outer, inner))
    return _revolve(loop), parts, (125.0, 125.0, 115.0), (
        "plastic funnel standing on its mouth: hollow 16-sided cone 125 mm across with a spout, "
        "115 mm tall, 2 mm wall")


def _candy_tube():
    T = np.eye(4)
    T[:3, :3] = _RY90.T
    m = _prism(_ngon(9.0, sides=12), -114.0, 114.0, T=T)
    return m, [m], (228.0, 18.0, 18.0), "candy tube lying along x: 12-gon prism 18 mm across, 228 mm long"


def _box_exp3():
    m = _box((153.0, 125.0, 74.0), (0, 0, 37.0))
    return m, [m], (153.0, 125.0, 74.0), "box lying on its largest face: 153 (x) × 125 (y) × 74 (z) mm"


def _box_poses(mesh):
    """The six faces-down poses of a box-like object."""
    Rs = {"default": np.eye(3), "on_side": _RX90, "on_end": _RY90, "upside_down": _RX180,
          "on_other_side": _RX90.T, "on_other_end": _RY90.T}
    return {k: _pose(R, mesh) for k, R in Rs.items()}


def _cylinder_poses(mesh, lying_default: bool):
    """Resting poses of a can or tube: standing, lying along x, lying along y."""
    if lying_default:
        return {"default": np.eye(4), "lying_y": _pose(_RZ90, mesh), "standing": _pose(_RY90, mesh)}
    return {"default": np.eye(4), "lying_x": _pose(_RY90, mesh), "lying_y": _pose(_RX90, mesh)}


_SPECS: dict[str, tuple[int | None, float, tuple[float, ...], Callable, Callable | None]] = {
    # name: (paper id, mass g, paper size mm, builder, extra rest poses)
    "banana": (1, 66.0, (36.0, 190.0), _banana, None),
    "apple": (2, 68.0, (75.0,), _apple, None),
    "toy_dolphin": (3, 84.0, (80.0, 200.0, 90.0), _toy_dolphin, None),
    "spring_clamp": (4, 59.0, (90.0, 115.0, 27.0), _spring_clamp, None),
    "pasta_pack": (5, 510.0, (65.0, 114.0, 182.0), _pasta_pack, _box_poses),
    "metal_mug": (6, 118.0, (80.0, 82.0), _metal_mug, None),
    "metal_bowl": (7, 147.0, (159.0, 53.0), _metal_bowl, None),
    "cracker_box": (8, 411.0, (60.0, 158.0, 210.0), _cracker_box, _box_poses),
    "gelatin_box": (9, 97.0, (28.0, 85.0, 73.0), _gelatin_box, _box_poses),
    "screwdriver": (10, 98.4, (31.0, 215.0), _screwdriver, None),
    "chips_can": (11, 205.0, (75.0, 250.0), _chips_can, lambda m: _cylinder_poses(m, False)),
    "plastic_funnel": (12, 21.0, (125.0, 115.0), _plastic_funnel,
                       lambda m: {"default": np.eye(4), "upside_down": _pose(_RX180, m)}),
    "candy_tube": (None, 12.0, (18.0, 228.0), _candy_tube, lambda m: _cylinder_poses(m, True)),
    "box": (None, 93.0, (74.0, 153.0, 125.0), _box_exp3, _box_poses),
}


def names() -> tuple[str, ...]:
    """Names of all objects, in the paper's Table II order, then Experiment 3's two.

    Example:
      >>> names()[:3]
      ('banana', 'apple', 'toy_dolphin')
    """
    return tuple(_SPECS)


def table_ii_names() -> tuple[str, ...]:
    """The 11 objects of the paper's Experiments 1 and 2 (Table II without the cracker box).

    Example:
      >>> len(table_ii_names()), "cracker_box" in table_ii_names()
      (11, False)
    """
    return tuple(n for n, s in _SPECS.items() if s[0] is not None and n != "cracker_box")


@functools.lru_cache(maxsize=None)
def load(name: str) -> Object:
    """Build (once, then cached) the object called ``name``.

    Args:
      name: one of ``names()``.

    Returns:
      The ``Object`` in its own frame (metres), resting on z = 0 and centred in x and y.

    Raises:
      ValueError: for an unknown name (the message lists the known ones).

    Example:
      >>> obj = load("banana")
      >>> obj.paper_id, bool(abs(obj.extents_m[0] - 0.190) < 1e-6)
      (1, True)
    """
    if name not in _SPECS:
        raise ValueError(f"unknown object {name!r}; known objects: {', '.join(_SPECS)}")
    pid, mass_g, size_mm, build, poses = _SPECS[name]
    mesh, parts, scale, desc = build()
    mesh, parts = _place(mesh, parts, scale=tuple(float(s) for s in scale))
    mm = np.diag([1e-3, 1e-3, 1e-3, 1.0])
    mesh.apply_transform(mm)
    for p in parts:
        p.apply_transform(mm)
    rest = {"default": np.eye(4)} if poses is None else poses(mesh)
    for T in rest.values():
        T.setflags(write=False)
    return Object(
        name=name,
        paper_id=pid,
        mass_kg=mass_g * 1e-3,
        size_m=tuple(s * 1e-3 for s in size_mm),
        mesh=mesh,
        parts=tuple(parts),
        rest_poses=MappingProxyType(rest),
        description=desc,
    )


def metadata() -> dict[str, dict]:
    """JSON-ready metadata of every object: paper id, mass (kg), paper size (m), extents (m).

    Example:
      >>> round(metadata()["chips_can"]["mass_kg"], 6)
      0.205
    """
    out = {}
    for n in names():
        o = load(n)
        out[n] = {"paper_id": o.paper_id, "mass_kg": o.mass_kg, "size_m": list(o.size_m),
                  "extents_m": [round(float(e), 6) for e in o.extents_m], "n_parts": len(o.parts),
                  "rest_poses": sorted(o.rest_poses), "description": o.description}
    return out


def write_models(directory: str | pathlib.Path) -> list[pathlib.Path]:
    """Export every object as ``NAME.obj`` (surface), ``NAME_partK.stl`` (hulls) and ``index.json``.

    Args:
      directory: output folder (created if needed); files are in metres, object frame.

    Returns:
      The paths written.

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as d:
      ...     paths = write_models(d)
      >>> sorted({p.suffix for p in paths})
      ['.json', '.obj', '.stl']
    """
    d = pathlib.Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    written = []
    for n in names():
        o = load(n)
        p = d / f"{n}.obj"
        o.mesh.export(p)
        written.append(p)
        for k, part in enumerate(o.parts):
            q = d / f"{n}_part{k:03d}.stl"
            part.export(q)
            written.append(q)
    idx = d / "index.json"
    idx.write_text(json.dumps(metadata(), indent=1))
    return written + [idx]


def _main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="The scoopjax object set.")
    ap.add_argument("--write", metavar="DIR", help="export meshes and hulls to DIR")
    args = ap.parse_args(argv)
    if args.write:
        print(f"wrote {len(write_models(args.write))} files to {args.write}")
    else:
        print(json.dumps(metadata(), indent=1))


if __name__ == "__main__":
    _main()
