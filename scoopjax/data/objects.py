"""The paper's object set (Turco et al., Table II, plus Experiment 3's candy tube and box).

Every object is built procedurally and deterministically from a few convex primitives (polygonal
prisms, lofted rings, sectors of a revolved profile), so that one definition yields both

* ``mesh``: a closed surface for sampling and pictures. It is the concatenation of a few closed
  components (for example the mug's body and its handle), each watertight; where components meet
  they overlap by at most a few millimetres inside the solid.
* ``parts``: a convex decomposition that MuJoCo and MJX accept: at most ``MAX_HULL_VERTICES``
  vertices per hull and no coplanar face with more than ``MAX_FACE_VERTICES`` vertices (polygons
  have at most 18 sides; there are no true cylinders). The union of the parts is the object's
  solid; ``scoopjax.data.synthetic`` ray-casts and samples it (``scoopjax.data.convex``).

The primitives the builders use (polygons, prisms, lofts, solids of revolution) live in
``scoopjax.data.shapes``; the geometry of convex unions (half-spaces, volume) in
``scoopjax.data.convex``.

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

from scoopjax import io
from scoopjax.data import convex, shapes

MAX_HULL_VERTICES = 100
"""MJX handles convex hulls up to about this many vertices well: keep hulls small."""
MAX_FACE_VERTICES = 20
"""MJX decimates coplanar faces with more vertices, which changes contact results (a 100-gon
cylinder prism succeeded in MJX 0 times in 16 where MuJoCo C succeeded 46 in 48; an 18-gon one
14 in 16 against 47 in 48)."""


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
        return self.mass_kg / convex.union_volume(self.parts)


def _place(mesh: trimesh.Trimesh, parts: list[trimesh.Trimesh],
           scale: tuple[float, float, float] | None = None):
    """Scale (optional) then move so the solid rests on z = 0 with its box centred in x, y."""
    S = np.eye(4)
    if scale is not None:
        ext = mesh.extents
        S[:3, :3] = np.diag([s / e if s else 1.0 for s, e in zip(scale, ext, strict=True)])
    lo, hi = convex.transform(mesh.vertices, S).min(0), convex.transform(mesh.vertices, S).max(0)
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
    rings = shapes.rings_along(centres, radius, radius * 0.95, sides=10)
    return shapes.loft(rings), shapes.loft_parts(rings), (190.0, 0.0, 36.0), (
        "curved banana lying on its side: a lofted 10-gon tube, 36 mm thick (z), bent over a 70° "
        "arc in the table plane with a 190 mm chord along x")


def _apple():
    z = np.linspace(0.0, 75.0, 9)
    u = z / 75.0
    r = 37.5 * np.sin(np.pi * np.clip(0.08 + 0.9 * u, 0, 1)) ** 0.7 * (0.92 + 0.08 * u)
    r[0], r[-1] = 12.0, 9.0
    profile = np.c_[r, z]
    loop = np.concatenate([[[0.0, 0.0]], profile, [[0.0, 75.0]]])
    body, parts = shapes.revolve(loop), shapes.revolve_parts(shapes.solid_quads(profile))
    stem = shapes.prism(shapes.ngon(2.0, sides=6), 74.0, 84.0)
    return shapes.concat([body, stem]), parts + [stem], (75.0, 75.0, 0.0), (
        "apple: a 16-sided solid of revolution 75 mm across with flattened poles, plus a stem")


def _toy_dolphin():
    s = np.linspace(0.0, 1.0, 9)
    centres = np.c_[200.0 * s - 100.0, np.zeros_like(s), 30.0 + 6.0 * np.sin(np.pi * s)]
    r = 4.0 + 28.0 * np.sin(np.pi * np.clip(s * 1.1, 0, 1)) ** 0.8
    r[-1] = 5.0
    rings = shapes.rings_along(centres, r, 0.85 * r, up=(0.0, 1.0, 0.0), sides=12)
    body, parts = shapes.loft(rings), shapes.loft_parts(rings)
    dorsal = shapes.hull(np.array([[-25, -3, 50], [15, -3, 50], [-25, 3, 50], [15, 3, 50], [-35, 0, 90], [-32, 0, 88]], float))
    fins = []
    for side in (-1.0, 1.0):
        fins.append(shapes.hull(np.array([[-30, 15 * side, 25], [-5, 15 * side, 25], [-30, 15 * side, 31],
                                    [-5, 15 * side, 31], [-35, 40 * side, 4], [-28, 40 * side, 2]], float)))
    fluke = shapes.hull(np.array([[88, -4, 32], [88, 4, 32], [88, -4, 38], [88, 4, 38],
                            [104, -34, 33], [104, 34, 33], [96, -36, 35], [96, 36, 35]], float))
    comps = [body, dorsal, *fins, fluke]
    return shapes.concat(comps), parts + [dorsal, *fins, fluke], (200.0, 80.0, 90.0), (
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
        comps.append(shapes.hull(np.array([[-5, -6, 4], [-5, 6, 4], [-5, -6, 16], [-5, 6, 16],
                                     [-85, -9, 0], [-85, 9, 0], [-85, -9, 8], [-85, 9, 8]], float) @ T[:3, :3].T
                           + T[:3, 3]))
        # jaw: a short pointed plate going forward (+x), slightly converging
        jaw = np.array([[0, -5, 3], [0, 5, 3], [0, -5, 14], [0, 5, 14],
                        [30, -3 + 6 * side, 0], [30, 3 + 6 * side, 0], [30, -3 + 6 * side, 9], [30, 3 + 6 * side, 9]], float)
        comps.append(shapes.hull(jaw + [pivot_x, 6.0 * side, 0.0]))
    spring = shapes.prism(shapes.ngon(13.5, sides=12), 0.0, 20.0, T=_rot_about_y_at(pivot_x, 13.5))
    comps.append(spring)
    return shapes.concat(comps), comps, (115.0, 90.0, 27.0), (
        "spring clamp lying flat: two handles in a V behind a 12-gon spring coil, two jaws in "
        "front; 115 mm along x, 90 mm across y, 27 mm thick (z, the coil's diameter)")


def _rot_about_y_at(x: float, z: float) -> np.ndarray:
    """(4, 4) transform turning a prism along z into one along y, centred at (x, −10, z) mm."""
    T = np.eye(4)
    T[:3, :3] = _RX90
    T[:3, 3] = [x, 10.0, z]
    return T


def _pasta_pack():
    m = shapes.box((182.0, 114.0, 65.0), (0, 0, 32.5))
    return m, [m], (182.0, 114.0, 65.0), "pasta pack: a box lying on its largest face (182 × 114 × 65 mm, z up)"


def _metal_mug():
    ro, ri, h, tb = 40.0, 37.0, 82.0, 4.0
    loop = np.array([[0, 0], [ro, 0], [ro, h], [ri, h], [ri, tb], [0, tb]], float)
    body = shapes.revolve(loop)
    parts = shapes.revolve_parts([np.array([[0, 0], [ro, 0], [ro, tb], [0, tb]], float),
                            np.array([[ri, tb], [ro, tb], [ro, h], [ri, h]], float)])
    t = np.linspace(-np.pi / 2, np.pi / 2, 7)
    centres = np.c_[ro - 3.0 + 28.0 * np.cos(t), np.zeros_like(t), 45.0 + 25.0 * np.sin(t)]
    rings = shapes.rings_along(centres, np.full(7, 5.0), np.full(7, 7.0), up=(0.0, 1.0, 0.0), sides=8)
    handle = shapes.loft(rings)
    return shapes.concat([body, handle]), parts + shapes.loft_parts(rings), (0.0, 0.0, 82.0), (
        "metal mug: hollow 16-sided cup 80 mm across and 82 mm tall (3 mm wall, 4 mm bottom) with "
        "a lofted C handle on +x")


def _metal_bowl():
    z = np.array([0.0, 8.0, 22.0, 38.0, 53.0])
    ro = np.array([38.0, 56.0, 70.0, 77.0, 79.5])
    outer = np.c_[ro, z]
    inner = np.c_[ro - 2.5, np.maximum(z, 3.0)]
    inner[0] = [ro[0] - 2.5 - 3.0, 3.0]
    loop = np.concatenate([[[0.0, 0.0]], outer, inner[::-1], [[0.0, 3.0]]])
    parts = shapes.revolve_parts([np.array([[0, 0], outer[0], inner[0], [0, 3.0]])] + shapes.shell_quads(outer, inner))
    return shapes.revolve(loop), parts, (159.0, 159.0, 53.0), (
        "metal bowl: hollow 16-sided bowl 159 mm across and 53 mm tall, 2.5 mm wall, 3 mm bottom")


def _cracker_box():
    m = shapes.box((158.0, 60.0, 210.0), (0, 0, 105.0))
    return m, [m], (158.0, 60.0, 210.0), "cracker box standing upright: 158 (x) × 60 (y) × 210 (z) mm"


def _gelatin_box():
    m = shapes.box((85.0, 73.0, 28.0), (0, 0, 14.0))
    return m, [m], (85.0, 73.0, 28.0), "gelatin box lying flat: 85 (x) × 73 (y) × 28 (z) mm"


def _screwdriver():
    T = np.eye(4)
    T[:3, :3] = _RY90.T  # prism axis z → +x
    handle = shapes.prism(shapes.ngon(15.5, sides=12), -95.0, 0.0, T=T)
    collar = shapes.prism(shapes.ngon(9.0, sides=10), 0.0, 8.0, T=T)
    shaft = shapes.prism(shapes.ngon(3.0, sides=8), 8.0, 110.0, T=T)
    tip = shapes.hull(convex.transform(np.array([[-3.0, -3.0, 110], [3, -3, 110], [-3, 3, 110], [3, 3, 110],
                                     [-0.6, -3.0, 120], [0.6, -3.0, 120], [-0.6, 3.0, 120], [0.6, 3.0, 120]]), T))
    comps = [handle, collar, shaft, tip]
    return shapes.concat(comps), comps, (215.0, 31.0, 31.0), (
        "screwdriver lying along x: 12-gon handle 31 mm across and 95 mm long, collar, 6 mm shaft "
        "and flat tip, 215 mm overall; the shaft does not touch the table")


def _chips_can():
    m = shapes.prism(shapes.ngon(37.5, sides=18), 0.0, 250.0)
    return m, [m], (75.0, 75.0, 250.0), "chips can standing: 18-gon prism 75 mm across, 250 mm tall"


def _plastic_funnel():
    # mouth down on the table, spout up; outer (r, z) and inner surfaces 2 mm apart
    outer = np.array([[62.5, 0.0], [62.5, 8.0], [9.0, 75.0], [6.0, 115.0]])
    inner = np.array([[60.5, 0.0], [60.5, 8.0], [7.0, 74.0], [4.0, 115.0]])
    loop = np.concatenate([outer, inner[::-1]])
    parts = shapes.revolve_parts(shapes.shell_quads(outer, inner))
    return shapes.revolve(loop), parts, (125.0, 125.0, 115.0), (
        "plastic funnel standing on its mouth: hollow 16-sided cone 125 mm across with a spout, "
        "115 mm tall, 2 mm wall")


def _candy_tube():
    T = np.eye(4)
    T[:3, :3] = _RY90.T
    m = shapes.prism(shapes.ngon(9.0, sides=12), -114.0, 114.0, T=T)
    return m, [m], (228.0, 18.0, 18.0), "candy tube lying along x: 12-gon prism 18 mm across, 228 mm long"


def _box_exp3():
    m = shapes.box((153.0, 125.0, 74.0), (0, 0, 37.0))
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

    def export(mesh, p: pathlib.Path, file_type: str) -> None:
        with io.atomic_path(p) as tmp:  # a reader never sees a half-written mesh
            mesh.export(tmp, file_type=file_type)
        written.append(p)

    for n in names():
        o = load(n)
        export(o.mesh, d / f"{n}.obj", "obj")
        for k, part in enumerate(o.parts):
            export(part, d / f"{n}_part{k:03d}.stl", "stl")
    idx = d / "index.json"
    io.write_json(idx, metadata())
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
