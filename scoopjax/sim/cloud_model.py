"""A collision model of the object from the observed cloud, for checking plans in physics.

A robot has no mesh of the object, only the partial view cloud the planner saw. To simulate a plan
before executing it (:mod:`scoopjax.workflows.verify`), the cloud is turned into a rigid body:

1. **Completion toward the support.** Every point is also projected onto the sliding plane (the
   cloud is *extruded to its support*): the camera sees the top and the near side, and the object
   is assumed solid between what is seen and the plane it rests on or slides on.
2. **Convex parts** of the extruded set, by a maintained library:

   * ``"hull"`` (default): its convex hull (Qhull via trimesh): one part, built in milliseconds;
   * ``"coacd"``: a watertight height-field mesh of the extruded cloud (one column per ``cell``
     of the plane, as high as the highest point above it) split by CoACD
     (:func:`scoopjax.sim.mesh.convex_parts`, cached per mesh); tighter for concave objects,
     ~5–60 s per new cloud on 2 cores.
3. **Mass**: the user's, or a density times the model's volume (:data:`mesh.DEFAULT_DENSITY`).

Limits, by construction: what the camera did not see is filled by the hull (``"hull"``) or left
out (the back of a side view, ``"coacd"``); concavities are filled by ``"hull"`` (a bowl becomes a
dome, a banana a crescent's hull); the mass and its distribution (uniform) are assumed; friction is
the simulator's default for objects. The model is a *verifier's* world, not the true one:
:mod:`scoopjax.workflows.verify` reports how the two disagree in the paper's experiments. Host-side NumPy,
SI units, world frame (the frame of the cloud and the plan).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from scoopjax.sim.scene import SimScene
from scoopjax.spatial import quat_z_to, rotation_to_z

MODELS = ("hull", "coacd")
"""Names accepted by :func:`object_from_cloud`'s ``model``."""
CELL = 0.006
"""Height-field cell of the ``"coacd"`` model (m): ~the 5–6 mm spacing of a Kinect-class cloud at
0.6–0.8 m, so most cells hold a point."""
MIN_HEIGHT = 0.002
"""Points closer than this to the sliding plane (m) are taken as the plane, not the object."""
WORLD_HALF = 0.6
"""Half extent (m) of the boxes that stand for obstacle planes around the object."""
SLAB = 0.02
"""Half thickness (m) of an obstacle plane's box."""


@dataclasses.dataclass(frozen=True)
class CloudModel:
    """The object as the verifier sees it.

    Example:
      >>> g = np.linspace(-0.02, 0.02, 5)
      >>> top = np.c_[np.repeat(g, 5), np.tile(g, 5), np.full(25, 0.05)]  # the top face of a 40 x 40 x 50 mm box
      >>> m = object_from_cloud(top, [0, 0, 1], 0.0, density=1000.0)
      >>> len(m.parts), round(m.mass, 3), round(float(m.scene.world_vertices()[:, 2].min()), 4)
      (1, 0.08, 0.0)
    """

    scene: SimScene
    """The scene to simulate: the model, the sliding plane and the obstacle boxes (world frame)."""
    parts: tuple[np.ndarray, ...]
    """Convex parts, each (V_i, 3) vertices relative to ``scene.object_pos`` (m)."""
    mass: float
    """Mass (kg): given, or density × volume."""
    volume: float
    """Volume of the model (m³; the sum over parts)."""
    model: str
    """``"hull"`` or ``"coacd"``."""


def extrude_to_plane(cloud: Any, plane_normal: Any, plane_offset: float) -> np.ndarray:
    """The cloud and its projection onto the sliding plane n·p = offset.

    Args:
      cloud: (N, 3) object points (m, world frame).
      plane_normal: (3,) normal of the sliding plane, out of the surface (toward the object).
      plane_offset: the plane's offset along the unit normal (m).

    Returns:
      (2 N', 3) the N' points at least :data:`MIN_HEIGHT` above the plane, then their projections.

    Raises:
      ValueError: fewer than 4 points above the plane.

    Example:
      >>> extrude_to_plane([[0, 0, 0.05], [0.01, 0, 0.04], [0, 0.01, 0.03], [0.01, 0.01, 0.02]], [0, 0, 1], 0.0)[4:, 2].tolist()
      [0.0, 0.0, 0.0, 0.0]
    """
    p = np.asarray(cloud, np.float64).reshape(-1, 3)
    n = np.asarray(plane_normal, np.float64)
    n = n / np.linalg.norm(n)
    h = p @ n - float(plane_offset)
    keep = np.isfinite(h) & (h >= MIN_HEIGHT)
    if keep.sum() < 4:
        raise ValueError(f"cloud: {int(keep.sum())} points lie ≥ {MIN_HEIGHT * 1e3:.0f} mm above the sliding plane; "
                         "the object model needs at least 4 (check plane_normal and plane_offset)")
    p, h = p[keep], h[keep]
    return np.concatenate([p, p - h[:, None] * n])


def _height_field_mesh(cloud: np.ndarray, n: np.ndarray, offset: float, cell: float):
    """A watertight mesh of columns (one per occupied cell) from the plane up to the highest point."""
    import trimesh

    R = rotation_to_z(n)  # plane frame: z along n
    q = cloud @ R.T
    q[:, 2] -= offset
    q = q[q[:, 2] >= MIN_HEIGHT]
    ij = np.floor(q[:, :2] / cell).astype(np.int64)
    cells: dict[tuple[int, int], float] = {}
    for (i, j), z in zip(map(tuple, ij), q[:, 2], strict=True):
        cells[(i, j)] = max(cells.get((i, j), 0.0), float(z))
    boxes = []
    for (i, j), z in cells.items():
        b = trimesh.creation.box((cell, cell, z))
        b.apply_translation([(i + 0.5) * cell, (j + 0.5) * cell, z / 2 + offset])
        boxes.append(b)
    m = trimesh.util.concatenate(boxes)  # a soup of columns: CoACD's manifold pre-processing remeshes it
    m.apply_transform(np.r_[np.c_[R.T, np.zeros(3)], [[0, 0, 0, 1]]])
    return m


def _obstacle_boxes(obstacles: Any, center: np.ndarray) -> tuple[tuple[np.ndarray, ...], ...]:
    """Slabs standing for obstacle planes (n, offset): the hand stays on n·p ≥ offset.

    A plane whose normal is a world axis becomes an axis-aligned box; any other (a segmented wall
    a degree off, a slanted surface) an oriented box whose local z is the normal. Either way the
    slab's free face lies on the plane, ``WORLD_HALF`` wide around the object's centre projected
    onto it, ``2 SLAB`` thick behind it.
    """
    out = []
    for row in np.asarray(obstacles, np.float64).reshape(-1, 4):
        n, off = row[:3], float(row[3])
        n = n / np.linalg.norm(n)
        axis = int(np.argmax(np.abs(n)))
        if abs(abs(n[axis]) - 1.0) <= 1e-6:
            c = center.copy()
            half = np.full(3, WORLD_HALF)
            c[axis] = (off - SLAB) / n[axis]
            half[axis] = SLAB
            out.append((c, half))
        else:
            foot = center - (float(center @ n) - off) * n  # the object's centre projected onto the plane
            out.append((foot - SLAB * n, np.array([WORLD_HALF, WORLD_HALF, SLAB]), quat_z_to(n)))
    return tuple(out)


def object_from_cloud(
    cloud: Any,
    plane_normal: Sequence[float],
    plane_offset: float,
    *,
    obstacles: Any = None,
    environment: Sequence[tuple[Any, Any]] | None = None,
    model: str = "hull",
    mass: float | None = None,
    density: float | None = None,
    cell: float = CELL,
    name: str = "cloud model",
) -> CloudModel:
    """A :class:`SimScene` of the object as modelled from its cloud, on the plan's sliding plane.

    Args:
      cloud: (N, 3) points of the object (m, world frame), as given to the planner.
      plane_normal: (3,) sliding-plane normal (out of the surface, toward the object).
      plane_offset: the sliding plane's offset along the unit normal (m).
      obstacles: (K, 4) obstacle planes (unit normal toward the free side, offset), as given to
        the planner; each becomes a 4 cm slab behind the plane (an oriented box where the
        normal is not a world axis). Ignored when
        ``environment`` is given.
      environment: static boxes of the scene, ``((3,) centre, (3,) half sizes)`` in the world (m),
        when the caller knows them (e.g. a box's walls of finite height).
      model: ``"hull"`` or ``"coacd"`` (see the module docstring).
      mass: the object's mass (kg), when known; else
      density: kg/m³ times the model's volume (default :data:`scoopjax.sim.mesh.DEFAULT_DENSITY`).
      cell: height-field cell of ``"coacd"`` (m).
      name: a label for reports.

    Returns:
      The :class:`CloudModel`.

    Raises:
      ValueError: a bad model name, both mass and density, non-positive values, fewer than 4
        points above the plane, or a non-axis-aligned obstacle plane.

    Example:
      >>> g = np.linspace(-0.03, 0.03, 7)
      >>> top = np.c_[np.repeat(g, 7), np.tile(g, 7), np.full(49, 0.04)]  # only the top face seen
      >>> m = object_from_cloud(top, [0, 0, 1], 0.0, mass=0.1, obstacles=[[0, -1, 0, -0.05]])
      >>> round(m.volume * 1e6, 1), len(m.scene.boxes), float(m.scene.boxes[0][0][1])  # 60 x 60 x 40 mm; wall y >= 0.05
      (144.0, 1, 0.07)
    """
    import trimesh

    from scoopjax.sim import mesh as mesh_lib

    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    if mass is not None and density is not None:
        raise ValueError("give a mass or a density, not both")
    for label, v in (("mass", mass), ("density", density), ("cell", cell)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"{label} must be positive, got {v}")
    n = np.asarray(plane_normal, np.float64)
    if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) < 1e-9:
        raise ValueError(f"plane_normal must be a non-zero (3,) vector, got {plane_normal!r}")
    n = n / np.linalg.norm(n)
    ext = extrude_to_plane(cloud, n, plane_offset)
    if model == "hull":
        parts = mesh_lib.convex_parts(trimesh.points.PointCloud(ext).convex_hull, cache=False)
    else:
        hf = _height_field_mesh(np.asarray(cloud, np.float64).reshape(-1, 3), n, float(plane_offset), cell)
        parts = mesh_lib.convex_parts(hf)
    volume = float(sum(trimesh.points.PointCloud(p).convex_hull.volume for p in parts))  # of the parts simulated
    if mass is None:
        mass = (mesh_lib.DEFAULT_DENSITY if density is None else density) * volume
    allv = np.concatenate(parts)
    center = 0.5 * (allv.min(0) + allv.max(0))
    rel = tuple(np.asarray(p, np.float64) - center for p in parts)
    boxes = (tuple((np.asarray(c, np.float64), np.asarray(s, np.float64)) for c, s in environment)
             if environment is not None else (_obstacle_boxes(obstacles, center) if obstacles is not None else ()))
    scene = SimScene(rel, float(mass), center, plane_normal=n, plane_origin=n * float(plane_offset), boxes=boxes,
                     name=name)
    return CloudModel(scene, rel, float(mass), volume, model)
