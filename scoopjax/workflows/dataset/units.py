"""Dataset work units: the objects (built-in names or a folder of meshes), their units and scenes.

A **work unit** (:class:`Unit`) is an object, one of its rest poses, a scene kind — ``table``,
``wall``, ``object`` (against the standing cracker box), ``box`` (inside the open box) — and a seed.
:func:`scene_spec` builds its scene (a mesh object takes the built-in gelatin box's place),
:func:`sim_scene` the simulator's scene of a chosen sliding plane.

A folder SOURCE holds meshes (``.obj .stl .ply``, ``scale`` to metres); each is one object whose
collision and rendering shape is its convex hull (concave meshes are filled) or, with ``coacd``,
its CoACD convex parts; its rest poses are trimesh's most probable stable poses, its mass
``density`` × volume. A file that does not load as a closed, finite, sized mesh is listed in
:func:`load_source`'s skipped list (the manifest's ``skipped``) and left out.

Example:
  >>> units = list_units(["apple"], kinds=("table", "wall"), seeds=2)
  >>> [u.id for u in units]
  ['apple/default/table/0', 'apple/default/table/1', 'apple/default/wall/0', 'apple/default/wall/1']
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import pathlib
from typing import Any, Sequence

import numpy as np

SCENE_KINDS = ("table", "wall", "object", "box")
"""Scene kinds: Experiments 1, 2, 3a (the cracker box's face) and 3b (the open box) of the paper."""
MESH_SUFFIXES = (".obj", ".stl", ".ply")
"""Mesh files a folder SOURCE may hold."""
DEFAULT_DENSITY = 500.0
"""kg/m³ of folder meshes: about the median density of the paper's Table II objects (513 kg/m³)."""


@dataclasses.dataclass(frozen=True)
class Unit:
    """One work unit: an object at a rest pose in a scene kind, with a seed.

    Example:
      >>> Unit("apple", "default", "wall", 3).id
      'apple/default/wall/3'
    """

    object_id: str
    """Built-in name or mesh file stem."""
    pose: str
    """Rest pose name."""
    kind: str
    """Scene kind (``SCENE_KINDS``)."""
    seed: int
    """Seed of the unit."""

    @property
    def id(self) -> str:
        """``object/pose/kind/seed``, unique in a dataset.

        Example:
          >>> Unit("box", "default", "box", 0).id
          'box/default/box/0'
        """
        return f"{self.object_id}/{self.pose}/{self.kind}/{self.seed}"


def load_mesh_object(path: str | os.PathLike, scale: float = 1.0, density: float = DEFAULT_DENSITY,
                     max_poses: int = 4, data: bytes | None = None, coacd: bool = False):
    """A folder mesh as an ``objects.Object``: its convex hull (or CoACD parts), stable rest poses.

    Args:
      path: ``.obj``, ``.stl`` or ``.ply`` file.
      scale: factor to metres (1e-3 for millimetres).
      density: kg/m³; mass = density × volume (of the mesh if closed, else of its hull).
      max_poses: the most probable stable poses kept (trimesh ``compute_stable_poses``).
      data: the file's bytes, if already read (a Ray node without the folder); ``path`` then
        only names the object and the format.
      coacd: split the mesh into convex parts with CoACD (``scoopjax.sim.mesh.convex_parts``,
        cached; needs ``scoopjax[mesh]``) instead of using its convex hull, for concave meshes.

    Returns:
      ``(Object, sha256 of the file)``.

    Raises:
      ValueError: the file does not load as a finite mesh 1 cm – 0.5 m across with a volume.

    Example:
      >>> import tempfile, trimesh
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     _ = trimesh.creation.box((60, 50, 40)).export(f"{tmp}/brick.stl")
      ...     obj, sha = load_mesh_object(f"{tmp}/brick.stl", scale=1e-3)
      >>> obj.name, round(obj.mass_kg, 3), len(sha)
      ('brick', 0.06, 64)
    """
    import io

    import trimesh

    from scoopjax.data import objects

    p = pathlib.Path(path)
    data = p.read_bytes() if data is None else data
    try:
        m = trimesh.load(io.BytesIO(data), file_type=p.suffix.lower().lstrip("."), force="mesh")
    except Exception as e:  # noqa: BLE001 - any parser error is a corrupt file
        raise ValueError(f"{p.name}: not a readable mesh ({type(e).__name__}: {e})") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.vertices) < 4 or len(m.faces) < 4:
        raise ValueError(f"{p.name}: no mesh with at least 4 vertices and faces")
    from scoopjax import io as sio

    sio.check_mesh_faces(len(m.faces), p.name)  # before the hull, the rest poses and CoACD
    v = np.asarray(m.vertices, float) * scale
    if not np.isfinite(v).all():
        raise ValueError(f"{p.name}: non-finite vertices")
    ext = float((v.max(0) - v.min(0)).max())
    if not 0.01 <= ext <= 0.5:
        raise ValueError(f"{p.name}: {ext:.3g} m across after scale {scale}; give --scale so it is 1 cm to 0.5 m")
    m = trimesh.Trimesh(v, np.asarray(m.faces), process=True)
    hull = m.convex_hull
    vol = float(m.volume) if m.is_watertight and m.volume > 0 else float(hull.volume)
    if not vol > 1e-9:
        raise ValueError(f"{p.name}: zero volume (a flat or degenerate mesh)")
    lo, hi = hull.bounds
    T0 = np.eye(4)
    T0[:3, 3] = [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]]
    hull.apply_transform(T0)
    m.apply_transform(T0)
    parts = (hull,)
    if coacd:
        from scoopjax.sim.mesh import convex_parts

        parts = tuple(trimesh.convex.convex_hull(v) for v in convex_parts(m))
    poses = {"default": np.eye(4)}
    try:
        Ts, prob = hull.compute_stable_poses(n_samples=1, threshold=0.0)
        for i, T in enumerate(Ts[np.argsort(-prob)][:max_poses]):
            poses[f"stable{i}"] = _rest_on_floor(hull, np.asarray(T, float))
    except Exception:  # noqa: BLE001 - keep the default pose if trimesh cannot rank poses
        pass
    obj = objects.Object(name=p.stem, paper_id=None, mass_kg=density * vol, size_m=tuple(hull.extents),
                         mesh=m, parts=parts, rest_poses=poses,
                         description=f"mesh {p.name} ({'CoACD parts' if coacd else 'convex hull'})")
    return obj, hashlib.sha256(data).hexdigest()


def _rest_on_floor(mesh, T: np.ndarray) -> np.ndarray:
    """T followed by the translation that rests the mesh on z = 0, centred in x and y."""
    v = np.asarray(mesh.vertices) @ T[:3, :3].T + T[:3, 3]
    lo, hi = v.min(0), v.max(0)
    T = T.copy()
    T[:3, 3] += [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]]
    return T


def builtin_sha256(name: str) -> str:
    """SHA-256 of a built-in object's mesh (float64 vertices, then int64 faces).

    Example:
      >>> builtin_sha256("apple") == builtin_sha256("apple") != builtin_sha256("banana")
      True
    """
    from scoopjax.data import objects

    m = objects.load(name).mesh
    h = hashlib.sha256(np.ascontiguousarray(m.vertices, np.float64).tobytes())
    h.update(np.ascontiguousarray(m.faces, np.int64).tobytes())
    return h.hexdigest()


def list_units(objects_: Sequence[Any], kinds: Sequence[str] = SCENE_KINDS, seeds: int = 1,
               max_poses: int | None = None) -> list[Unit]:
    """Every unit of a dataset, in a fixed order (object, pose, kind, seed).

    Args:
      objects_: built-in names or ``objects.Object`` instances.
      kinds: scene kinds.
      seeds: seeds 0 … seeds − 1 per (object, pose, kind).
      max_poses: keep at most this many rest poses per object ("default" first).

    Returns:
      The list of :class:`Unit`.

    Example:
      >>> len(list_units(["chips_can"], kinds=("table",), seeds=3))  # three rest poses × 3 seeds
      9
    """
    from scoopjax.data import objects

    bad = sorted(set(kinds) - set(SCENE_KINDS))
    if bad:
        raise ValueError(f"unknown scene kind(s) {bad}; choose from {list(SCENE_KINDS)}")
    if seeds < 1:
        raise ValueError(f"seeds must be at least 1, got {seeds}")
    out = []
    for o in objects_:
        obj = objects.load(o) if isinstance(o, str) else o
        poses = sorted(obj.rest_poses, key=lambda k: (k != "default", k))[:max_poses]
        out += [Unit(obj.name, p, k, s) for p in poses for k in kinds for s in range(seeds)]
    return out



def _is_builtin(obj) -> bool:
    from scoopjax.data import objects

    return obj.name in objects.names() and objects.load(obj.name) is obj


def scene_spec(u: Unit, obj, yaw: float):
    """The unit's ``scene.SceneSpec``: the built-in scene maker, or a mesh placed like a built-in.

    A mesh object takes the place of the built-in gelatin box in the same scene (same support,
    same constraint face, camera at the same offset from the object's centre).

    Example:
      >>> from scoopjax.data import objects
      >>> s = scene_spec(Unit("apple", "default", "wall", 0), objects.load("apple"), 0.0)
      >>> s.kind, [p.name for p in s.planes if p.touches]
      ('wall', ['table', 'wall'])
    """
    from scoopjax.data import synthetic as scene

    makers = {"table": scene.table_scene, "wall": scene.wall_scene, "object": scene.object_scene,
              "box": scene.box_scene}
    if _is_builtin(obj):
        return makers[u.kind](obj.name, pose=obj.rest_poses[u.pose], yaw=yaw)
    ref = makers[u.kind]("gelatin_box")
    tgt = [b for b in ref.bodies if b.label == scene.Label.TARGET][0]
    V = np.concatenate([np.asarray(p.vertices) for p in tgt.parts])
    rlo, rhi = V.min(0), V.max(0)
    c, s = math.cos(yaw), math.sin(yaw)
    Rz = np.eye(4)
    Rz[:2, :2] = [[c, -s], [s, c]]
    T = Rz @ np.asarray(obj.rest_poses[u.pose], float)
    W = np.asarray(obj.mesh.vertices) @ T[:3, :3].T + T[:3, 3]
    lo, hi = W.min(0), W.max(0)
    shift = np.array([(rlo[0] + rhi[0] - lo[0] - hi[0]) / 2, (rlo[1] + rhi[1] - lo[1] - hi[1]) / 2, rlo[2] - lo[2]])
    if u.kind != "table":  # pushed against the constraint face, like the built-in
        shift[1] = rhi[1] - hi[1]
    T[:3, 3] += shift
    parts = []
    for p in obj.parts:
        q = p.copy()
        q.apply_transform(T)
        parts.append(q)
    centre = tuple(float(v) for v in (lo + hi) / 2 + shift)
    eye = tuple(float(e) for e in np.asarray(ref.eye) - np.asarray(ref.look_at) + centre)
    bodies = tuple(b for b in ref.bodies if b.label != scene.Label.TARGET) + (
        scene.Body(obj.name, scene.Label.TARGET, tuple(parts)),)
    return dataclasses.replace(ref, target=obj.name, T_world_object=T, bodies=bodies, eye=eye, look_at=centre)


def sim_scene(spec, obj, normal, offset: float, tol: float = 0.01):
    """The ``sim.SimScene`` of a scene sliding on the plane n·p = offset.

    Parts of the static bodies lying wholly on the plane's far side (the slid-on surface and what
    is under it) are dropped; the others become boxes (their axis-aligned bounds; every static
    part of the scene makers is an axis-aligned box).

    Example:
      >>> from scoopjax.data import objects, synthetic as scene
      >>> spec = scene.wall_scene("apple")
      >>> sc = sim_scene(spec, objects.load("apple"), (0.0, 0.0, 1.0), 0.0)
      >>> len(sc.boxes), round(sc.mass, 3)  # the wall is a box; the table is the plane
      (1, 0.068)
    """
    from scoopjax.data import synthetic as scene
    from scoopjax.sim import SimScene

    n = np.asarray(normal, float)
    boxes = []
    for b in spec.bodies:
        if b.label == scene.Label.TARGET:
            continue
        for p in b.parts:
            V = np.asarray(p.vertices, float)
            if (V @ n).max() <= offset + tol:
                continue
            boxes.append(((V.min(0) + V.max(0)) / 2, (V.max(0) - V.min(0)) / 2))
    tgt = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    V = np.concatenate([np.asarray(p.vertices) for p in tgt.parts])
    c = (V.min(0) + V.max(0)) / 2
    parts = tuple(np.asarray(p.vertices, float) - c for p in tgt.parts)
    return SimScene(parts, float(obj.mass_kg), c, plane_normal=n, plane_origin=n * offset, boxes=tuple(boxes),
                    name=obj.name)



def resolve_source(src):
    """``(Object, sha256)`` of an entry of a sources map (a built-in name or a mesh tuple).

    Args:
      src: a built-in name, or ``(file name, bytes, scale, density, max_poses, coacd)`` of a mesh
        (:func:`load_source`'s map; the bytes travel with the work).

    Example:
      >>> obj, sha = resolve_source("apple")
      >>> obj.name, sha == builtin_sha256("apple")
      ('apple', True)
    """
    from scoopjax.data import objects

    if isinstance(src, str):
        return objects.load(src), builtin_sha256(src)
    path, data, scale, density, max_poses, coacd = src
    return load_mesh_object(path, scale, density, max_poses, data=data, coacd=coacd)

def load_source(source: str, scale: float, density: float, max_poses: int | None, coacd: bool = False):
    """(objects, sources map, skipped list) of a SOURCE: "builtin", names joined by ",", or a folder.

    Args:
      source: ``"builtin"``, built-in names joined by commas, or a folder of meshes.
      scale, density, max_poses, coacd: folder meshes (:func:`load_mesh_object`; ``max_poses``
        None keeps 4).

    Returns:
      The objects (names or ``Object``), the sources map (object id → :func:`resolve_source`'s
      entry) and the skipped files (``{"file", "reason"}``).

    Raises:
      ValueError: an unknown object name, or a folder without a mesh file.

    Example:
      >>> load_source("apple,banana", 1.0, DEFAULT_DENSITY, None)
      (['apple', 'banana'], {'apple': 'apple', 'banana': 'banana'}, [])
    """
    from scoopjax import io as sio
    from scoopjax.data import objects

    p = pathlib.Path(source)
    if p.is_dir():
        objs, srcs, skipped = [], {}, []
        files = sorted(f for f in p.iterdir() if f.suffix.lower() in MESH_SUFFIXES)
        if not files:
            raise ValueError(f"{source}: no {'/'.join(MESH_SUFFIXES)} file in the folder")
        for f in files:
            if f.stem in srcs:
                skipped.append({"file": f.name, "reason": f"another file already gives the object id {f.stem!r}"})
                continue
            try:
                sio.check_input_size(f, "mesh")  # from the size alone, before the file is read
                n_faces = sio.header_face_count(f)
                if n_faces is not None:
                    sio.check_mesh_faces(n_faces, f.name)
                data = f.read_bytes()
                obj, _ = load_mesh_object(f, scale, density, max_poses or 4, data=data, coacd=coacd)
            except (ValueError, OSError) as e:
                skipped.append({"file": f.name, "reason": str(e)})
                continue
            objs.append(obj)
            srcs[obj.name] = (f.name, data, scale, density, max_poses or 4, coacd)
        return objs, srcs, skipped
    names = objects.names() if source == "builtin" else tuple(s for s in source.split(",") if s)
    for n in names:
        objects.load(n)  # ValueError naming the unknown object
    return list(names), {n: n for n in names}, []
