"""Scenes for simulation: the sliding plane, optional boxes (walls, obstacles) and the object.

The object is a free rigid body made of convex parts (vertex arrays, hulls taken by MuJoCo) with
its total mass split over the parts by volume. Everything is host-side NumPy, SI units.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from scoopjax.model.geometry import plane_frame_np
from scoopjax.spatial import quat_about_z, quat_matrix


def box_vertices(size: Sequence[float]) -> np.ndarray:
    """(8, 3) corners of a box of full size ``size`` (m) centred at the origin.

    Args:
      size: (3,) full edge lengths along x, y, z (m).

    Returns:
      (8, 3) float64 corners in the part's own frame (m).

    Example:
      >>> box_vertices((0.06, 0.06, 0.04)).max(axis=0).tolist()
      [0.03, 0.03, 0.02]
    """
    h = 0.5 * np.asarray(size, dtype=float)
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h


def prism_vertices(radius: float, height: float, n_sides: int) -> np.ndarray:
    """(2 n_sides, 3) vertices of a regular prism along z, centred at the origin (m).

    Args:
      radius: circumradius of the polygon (m).
      height: length along z (m).
      n_sides: sides of the polygon, in [3, 20] (MJX decimates larger faces).

    Returns:
      (2 n_sides, 3) float64 vertices, the bottom ring (z = −height/2) first (m).

    Raises:
      ValueError: ``n_sides`` outside [3, 20].

    Example:
      >>> prism_vertices(0.035, 0.08, 12).shape
      (24, 3)
    """
    if not 3 <= n_sides <= 20:
        raise ValueError(f"n_sides must be in [3, 20] (MJX decimates larger faces), got {n_sides}")
    a = 2 * np.pi * np.arange(n_sides) / n_sides
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    return np.concatenate([np.c_[ring, np.full(n_sides, -height / 2)], np.c_[ring, np.full(n_sides, height / 2)]])


def sphere_vertices(radius: float, n_lat: int = 7, n_lon: int = 12) -> np.ndarray:
    """Vertices of a small convex polyhedron approximating a sphere (≲ 100 vertices, m).

    Args:
      radius: sphere radius (m); every vertex lies on the sphere.
      n_lat: rings of latitude between the poles.
      n_lon: vertices per ring (alternate rings are offset by half a step).

    Returns:
      (2 + n_lat · n_lon, 3) float64 vertices centred at the origin (m), the two poles first.

    Example:
      >>> v = sphere_vertices(0.04)
      >>> v.shape, bool(np.allclose(np.linalg.norm(v, axis=1), 0.04))
      ((86, 3), True)
    """
    pts = [[0, 0, radius], [0, 0, -radius]]
    for i in range(1, n_lat + 1):
        phi = np.pi * i / (n_lat + 1)
        for j in range(n_lon):
            t = 2 * np.pi * (j + 0.5 * (i % 2)) / n_lon
            pts.append([radius * np.sin(phi) * np.cos(t), radius * np.sin(phi) * np.sin(t), radius * np.cos(phi)])
    return np.asarray(pts, dtype=float)


def capsule_vertices(radius: float, length: float, n_ring: int = 10, n_lat: int = 3) -> np.ndarray:
    """Vertices of a convex polyhedral capsule along x (cylinder ``length`` + hemispherical caps, m).

    Args:
      radius: cap and cylinder radius (m).
      length: length of the cylindrical part along x (m); the capsule spans length + 2 radius.
      n_ring: vertices per ring around x.
      n_lat: rings per cap, from the cylinder's rim toward the tip.

    Returns:
      (2 (1 + n_lat · n_ring), 3) float64 vertices centred at the origin (m).

    Example:
      >>> v = capsule_vertices(0.02, 0.12)
      >>> v.shape, float(v[:, 0].max())
      ((62, 3), 0.08)
    """
    pts = []
    for side in (-1.0, 1.0):
        pts.append([side * (length / 2 + radius), 0.0, 0.0])
        for i in range(n_lat):
            phi = 0.5 * np.pi * i / n_lat  # 0 at the cylinder's rim
            for j in range(n_ring):
                t = 2 * np.pi * j / n_ring
                pts.append([side * (length / 2 + radius * np.sin(phi)), radius * np.cos(phi) * np.cos(t),
                            radius * np.cos(phi) * np.sin(t)])
    return np.asarray(pts, dtype=float)


@dataclasses.dataclass(frozen=True, eq=False)
class SimScene:
    """A table-top (or wall) scene: sliding plane, boxes and one object of convex parts.

    Scenes compare by identity (``eq=False``); ``key()`` gives a content hash for caching.

    Example:
      >>> sc = SimScene(parts=(box_vertices((0.06, 0.06, 0.04)),), mass=0.1, object_pos=np.array([0, 0, 0.02]))
      >>> sc.unit_normal.tolist(), sc.mass
      ([0.0, 0.0, 1.0], 0.1)
    """

    parts: tuple[np.ndarray, ...]
    """Convex parts of the object, each (V_i, 3) vertices in the object frame (m)."""
    mass: float
    """Object mass (kg)."""
    object_pos: np.ndarray
    """(3,) object frame origin in the world (m)."""
    object_quat: np.ndarray = dataclasses.field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    """(4,) object frame orientation in the world, (w, x, y, z)."""
    plane_normal: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    """(3,) unit normal of the sliding plane in the world, out of the surface."""
    plane_origin: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    """(3,) a point of the sliding plane in the world (m)."""
    boxes: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    """Static boxes (walls, obstacles): ((3,) centre, (3,) half sizes) in the world (m), axis-aligned,
    or ((3,) centre, (3,) half sizes, (4,) unit quaternion w, x, y, z of the box frame in the world)."""
    name: str = "object"
    """A label for reports."""
    _cache: dict = dataclasses.field(default_factory=dict, init=False, repr=False)
    """Derived quantities computed once (the scene is immutable)."""

    def __post_init__(self):
        if not self.parts:
            raise ValueError("SimScene needs at least one convex part")
        for i, p in enumerate(self.parts):
            p = np.asarray(p)
            if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 4 or not np.isfinite(p).all():
                raise ValueError(f"part {i} must be a finite (V >= 4, 3) vertex array, got shape {p.shape}")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"mass must be positive and finite, got {self.mass}")
        n = np.asarray(self.plane_normal, dtype=float)
        if not np.isfinite(n).all() or np.linalg.norm(n) < 1e-9:
            raise ValueError(f"plane_normal must be a non-zero finite vector, got {n}")

    @property
    def R_world_plane(self) -> np.ndarray:
        """(3, 3) the arm-base / plane frame: columns x, y, z (= normal) in the world.

        Example:
          >>> wall = dataclasses.replace(SimScene.box(), plane_normal=np.array([1.0, 0.0, 0.0]))
          >>> wall.R_world_plane[:, 2].tolist()
          [1.0, 0.0, 0.0]
        """
        if "R_world_plane" not in self._cache:
            self._cache["R_world_plane"] = plane_frame_np(self.plane_normal)
        return self._cache["R_world_plane"].copy()

    @property
    def unit_normal(self) -> np.ndarray:
        """(3,) unit plane normal in the world.

        Example:
          >>> SimScene.box().unit_normal.tolist()
          [0.0, 0.0, 1.0]
        """
        n = np.asarray(self.plane_normal, dtype=float)
        return n / np.linalg.norm(n)

    def world_vertices(self) -> np.ndarray:
        """(ΣV_i, 3) all part vertices in the world at the initial pose (m).

        Returns:
          (ΣV_i, 3) float64 vertices of every part, in order, in the world frame (m).

        Example:
          >>> float(SimScene.box((0.06, 0.06, 0.04)).world_vertices()[:, 2].min())
          0.0
        """
        if "world_vertices" not in self._cache:
            R = quat_matrix(np.asarray(self.object_quat, dtype=float) / np.linalg.norm(self.object_quat))
            self._cache["world_vertices"] = np.concatenate([np.asarray(p) for p in self.parts]) @ R.T + np.asarray(self.object_pos)
        return self._cache["world_vertices"].copy()

    def object_center(self) -> np.ndarray:
        """(3,) volume-weighted centroid of the parts' hulls in the world at the initial pose (m).

        Returns:
          (3,) float64 centroid in the world frame (m); a copy of a value cached per scene.

        Example:
          >>> SimScene.box((0.06, 0.06, 0.04), xy=(0.1, 0.0)).object_center().round(6).tolist()
          [0.1, 0.0, 0.02]
        """
        if "object_center" not in self._cache:
            self._cache["object_center"] = self._object_center()
        return self._cache["object_center"].copy()

    def _object_center(self) -> np.ndarray:
        from scipy.spatial import ConvexHull

        R = quat_matrix(np.asarray(self.object_quat, dtype=float) / np.linalg.norm(self.object_quat))
        cs, vs = [], []
        for p in self.parts:
            h = ConvexHull(np.asarray(p, dtype=float))
            # centroid of a convex hull via a tetrahedral fan from its mean vertex
            c0 = h.points[h.vertices].mean(axis=0)
            a, b, c = (h.points[h.simplices[:, i]] for i in range(3))  # (F, 3) each: the facets' corners
            u, w = a - c0, np.cross(b - c0, c - c0)
            tet_v = np.abs(u[:, 0] * w[:, 0] + u[:, 1] * w[:, 1] + u[:, 2] * w[:, 2]) / 6.0  # (F,) volumes
            tet_c = (a + b + c + c0) / 4.0  # (F, 3) centroids
            cs.append((tet_c * tet_v[:, None]).sum(0) / tet_v.sum())
            vs.append(tet_v.sum())
        c = (np.asarray(cs) * np.asarray(vs)[:, None]).sum(0) / np.sum(vs)
        return c @ R.T + np.asarray(self.object_pos)

    def key(self) -> str:
        """A content hash (for caching compiled models).

        Returns:
          The SHA-1 hex digest of the parts, the object pose, the plane, the mass and the boxes.

        Example:
          >>> SimScene.box().key() == SimScene.box().key() != SimScene.box(mass=0.2).key()
          True
        """
        import hashlib

        h = hashlib.sha1()
        for p in self.parts:
            h.update(np.ascontiguousarray(p, dtype=np.float64).tobytes())
        for a in (self.object_pos, self.object_quat, self.plane_normal, self.plane_origin):
            h.update(np.asarray(a, dtype=np.float64).tobytes())
        h.update(repr(self.mass).encode())
        for b in self.boxes:
            h.update(np.asarray(b[0], dtype=np.float64).tobytes() + np.asarray(b[1], dtype=np.float64).tobytes())
            if len(b) > 2:  # an oriented box (axis-aligned boxes hash as before)
                h.update(np.asarray(b[2], dtype=np.float64).tobytes())
        return h.hexdigest()

    @staticmethod
    def on_table(
        parts: Sequence[np.ndarray],
        mass: float,
        *,
        xy: Sequence[float] = (0.0, 0.0),
        yaw: float = 0.0,
        wall: float | None = None,
        name: str = "object",
    ) -> "SimScene":
        """An object resting on the table z = 0 (world z up).

        Args:
          parts: convex parts, each (V_i, 3) vertices in the object frame (m).
          mass: object mass (kg).
          xy: (2,) position of the object frame origin on the table (m).
          yaw: rotation of the object about world z (rad).
          wall: if given, a wall (10 cm high, 2 cm thick) whose near face is this far (m) beyond
            the object's +x-most point: a backstop when sliding along world +x.
          name: a label.

        Returns:
          The scene, with the object's lowest vertex on the table.

        Example:
          >>> sc = SimScene.on_table([box_vertices((0.06, 0.06, 0.04))], 0.1, wall=0.0)
          >>> sc.object_pos.tolist(), len(sc.boxes)
          ([0.0, 0.0, 0.02], 1)
        """
        c, s = math.cos(yaw), math.sin(yaw)
        q = quat_about_z(yaw)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        allv = np.concatenate([np.asarray(p, dtype=float) for p in parts]) @ R.T
        pos = np.array([xy[0], xy[1], -allv[:, 2].min()])
        boxes = ()
        if wall is not None:
            xw = xy[0] + allv[:, 0].max() + wall + 0.01
            boxes = ((np.array([xw, xy[1], 0.05]), np.array([0.01, 0.3, 0.05])),)
        return SimScene(tuple(np.asarray(p, dtype=float) for p in parts), float(mass), pos, q, boxes=boxes, name=name)

    @staticmethod
    def box(size: Sequence[float] = (0.06, 0.06, 0.04), mass: float = 0.1, **kw: Any) -> "SimScene":
        """A box of full ``size`` (m) and ``mass`` (kg) on the table; see ``on_table`` for ``kw``.

        Args:
          size: (3,) full edge lengths (m).
          mass: object mass (kg).
          **kw: see ``on_table`` (``xy``, ``yaw``, ``wall``, ``name``; default name ``"box"``).

        Returns:
          The :class:`SimScene`, the box resting on the table.

        Example:
          >>> SimScene.box((0.06, 0.06, 0.04), 0.1).name
          'box'
        """
        return SimScene.on_table([box_vertices(size)], mass, name=kw.pop("name", "box"), **kw)

    @staticmethod
    def prism(radius: float = 0.035, height: float = 0.08, n_sides: int = 12, mass: float = 0.15, **kw: Any) -> "SimScene":
        """A standing regular prism (a can) on the table; see ``on_table`` for ``kw``.

        Args:
          radius: circumradius (m); height: length along the world z (m); n_sides: in [3, 20].
          mass: object mass (kg).
          **kw: see ``on_table`` (default name ``"prism"``).

        Returns:
          The :class:`SimScene`.

        Example:
          >>> SimScene.prism(n_sides=12).parts[0].shape
          (24, 3)
        """
        return SimScene.on_table([prism_vertices(radius, height, n_sides)], mass, name=kw.pop("name", "prism"), **kw)

    @staticmethod
    def sphere(radius: float = 0.04, mass: float = 0.2, **kw: Any) -> "SimScene":
        """A polyhedral sphere (an apple) on the table; see ``on_table`` for ``kw``.

        Args:
          radius: sphere radius (m).
          mass: object mass (kg).
          **kw: see ``on_table`` (default name ``"sphere"``).

        Returns:
          The :class:`SimScene`.

        Example:
          >>> round(float(SimScene.sphere(0.04).object_pos[2]), 6)
          0.04
        """
        return SimScene.on_table([sphere_vertices(radius)], mass, name=kw.pop("name", "sphere"), **kw)

    @staticmethod
    def capsule(radius: float = 0.02, length: float = 0.12, mass: float = 0.12, **kw: Any) -> "SimScene":
        """A lying polyhedral capsule (a banana-like short, round object) on the table.

        Args:
          radius: capsule radius (m).
          length: cylindrical length along the world x before ``yaw`` (m).
          mass: object mass (kg).
          **kw: see ``on_table`` (default name ``"capsule"``).

        Returns:
          The :class:`SimScene`.

        Example:
          >>> SimScene.capsule(0.02, 0.12).parts[0].shape  # a 10-gon rim, lying on a flat
          (62, 3)
        """
        return SimScene.on_table([capsule_vertices(radius, length)], mass, name=kw.pop("name", "capsule"), **kw)

    @staticmethod
    def from_object(obj: Any, pose: str = "default", **kw: Any) -> "SimScene":
        """A scene from a ``scoopjax.objects.Object`` (its convex ``parts``, ``mass_kg``, ``rest_poses``).

        Args:
          obj: the object, or its name for ``scoopjax.objects.load``.
          pose: which of ``obj.rest_poses`` to rest it in.
          **kw: see ``on_table`` (``xy``, ``yaw``, ``wall``).

        Returns:
          The :class:`SimScene` with the object's parts in that rest pose on the table.

        Example:
          >>> import types
          >>> obj = types.SimpleNamespace(name="brick", parts=[box_vertices((0.05, 0.1, 0.02))], mass_kg=0.2)
          >>> sc = SimScene.from_object(obj)
          >>> sc.name, sc.mass
          ('brick', 0.2)
        """
        if isinstance(obj, str):
            from scoopjax.data import objects

            obj = objects.load(obj)
        T = np.asarray(getattr(obj, "rest_poses", {}).get(pose, np.eye(4)), dtype=float)
        parts = [np.asarray(getattr(p, "vertices", p), dtype=float) @ T[:3, :3].T + T[:3, 3] for p in obj.parts]
        mass = float(getattr(obj, "mass_kg", getattr(obj, "mass", 0.0)))
        return SimScene.on_table(parts, mass, name=kw.pop("name", getattr(obj, "name", "object")), **kw)
