"""Scoop-grasp datasets: objects × rest poses × scenes × seeds, planned, executed, stored as Parquet.

``python -m scoopjax.workflows.dataset SOURCE --out DIR`` (``scoopjax dataset``) labels every **work unit**
(:class:`Unit`: an object, one of its rest poses, a scene kind — ``table``, ``wall``, ``object``
(against the standing cracker box), ``box`` (inside the open box) — and a seed) with one row:

1. the scene (``scoopjax.data.synthetic``) with the object at its rest pose, turned by a yaw drawn from the
   seed; the camera view is rendered (``camera`` pixels, Kinect-like depth noise);
2. ``perception="segment"``: the view is segmented and planned on every candidate plane, the
   others as obstacles (as :func:`scoopjax.workflows.pipeline.grasp_scene` does); ``perception="none"``:
   the planner gets the rendered view's object points directly (its ground-truth labels) and the
   true planes the object touches — the same view without segmentation errors;
3. the best plan, when the model found a grasp, is executed in C MuJoCo (``scoopjax.sim``) in the
   true scene: the surface matching the chosen plane is the sliding plane, every other static
   part a box. With ``verify=K`` (``--verify K``) the executed plan is instead the most successful
   of the search's K best distinct candidates on the chosen plane, simulated first on a collision
   model built from the object cloud the planner saw (``scoopjax.workflows.verify``).

Units are grouped into shards of ``shard_size``; each shard is one Parquet file
(``shard-00000.parquet``, schema :data:`FIELDS` (:func:`arrow_schema`), version :data:`SCHEMA_VERSION`) written
atomically (temporary file, then ``os.replace``; mode 0644), with a JSON ``manifest.json`` beside
(rewritten atomically after each shard). A rerun with the same settings skips the shards already
on disk, so an interrupted run loses at most the shards in flight and never duplicates a row.
Engines: ``workers=0`` runs in this process; ``workers=N`` (default: one per core) runs shards
on N local processes (``concurrent.futures.ProcessPoolExecutor``, "spawn"), each with one JAX CPU
device, one compiled planner and single-threaded MuJoCo; ``ray=ADDRESS`` (or ``"auto"``) sends
the same shards to a Ray cluster as tasks (``pip install scoopjax[ray]``). Results do not depend
on the engine: every unit's randomness comes from its own key.

Processes: the local workers die with this process (Linux: ``prctl(PR_SET_PDEATHSIG)``, so also
when it is killed with SIGKILL) and ignore the terminal's Ctrl-C, which this process handles: on
SIGINT, SIGTERM or SIGHUP it kills its workers (or cancels its Ray tasks and disconnects, which
also stops a Ray it started itself), writes nothing half-done and exits 128 + the signal number
(130, 143, 129); a rerun resumes. JAX's compilation cache of the workers is the user's
(``scoopjax.cache``: private, checked; never inside the output folder). Ray runs whatever code
its clients send (cloudpickle), with no authentication by default: a cluster address that is not
this machine gets :data:`RAY_NOTE` once; ``--ray local`` gets :data:`RAY_LOCAL_NOTE` (the Ray it
starts listens on every interface: Ray's choice, not changed by ``_node_ip_address``).

A folder SOURCE holds meshes (``.obj .stl .ply``, ``scale`` to metres); each is one object whose
collision and rendering shape is its convex hull (concave meshes are filled) or, with ``coacd``,
its CoACD convex parts; its rest poses are trimesh's most probable stable poses, its mass
``density`` × volume. A file that
does not load as a closed, finite, sized mesh is listed in the manifest's ``skipped`` and left out.

Example:
  >>> units = list_units(["apple"], kinds=("table", "wall"), seeds=2)
  >>> [u.id for u in units]
  ['apple/default/table/0', 'apple/default/table/1', 'apple/default/wall/0', 'apple/default/wall/1']
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import pathlib
import sys
import time
import zlib
from typing import Any, Sequence

import numpy as np

SCHEMA_VERSION = 2
"""Version of :data:`FIELDS`; a change of a field's meaning or type increments it."""
SCENE_KINDS = ("table", "wall", "object", "box")
"""Scene kinds: Experiments 1, 2, 3a (the cracker box's face) and 3b (the open box) of the paper."""
MESH_SUFFIXES = (".obj", ".stl", ".ply")
"""Mesh files a folder SOURCE may hold."""
DEFAULT_DENSITY = 500.0
"""kg/m³ of folder meshes: about the median density of the paper's Table II objects (513 kg/m³)."""
N_OBSTACLES = 4
"""Obstacle rows of every plan (padded), so all units share one compiled program."""
SHARD_GLOB = "shard-*.parquet"
RAY_NOTE = ("Ray runs any code that a client of the cluster sends it, with no authentication by default: "
            "keep the cluster at {address} reachable only from machines and users you trust (a private network, "
            "a firewall, or an SSH tunnel); see https://docs.ray.io/en/latest/ray-security/index.html")
"""The note ``--ray`` prints once for a cluster that is not this machine (Ray's own security model)."""
RAY_LOCAL_NOTE = ("the Ray that --ray {address} starts listens on every network interface of this machine "
                  "(measured: its GCS, raylet and agents on 0.0.0.0 / ::), and Ray runs any code that a client "
                  "sends it, with no authentication by default: run it only where the network is trusted or "
                  "firewalled; see https://docs.ray.io/en/latest/ray-security/index.html")
"""The note ``--ray local`` (a Ray started by this command) prints once."""
EXIT_SIGNAL = 128
"""``scoopjax dataset`` stopped by signal N exits ``EXIT_SIGNAL + N`` (130 Ctrl-C, 143 SIGTERM)."""

FIELDS: tuple[tuple[str, str, str], ...] = (
    ("schema_version", "int32", "SCHEMA_VERSION of the row"),
    ("code_version", "string", "scoopjax version and git commit that made the row"),
    ("unit_id", "string", "object/pose/scene_kind/seed"),
    ("shard", "int32", "index of the shard file"),
    ("object_id", "string", "built-in object name or mesh file stem"),
    ("mesh_sha256", "string", "SHA-256 of the mesh file (built-ins: of its vertices and faces)"),
    ("pose", "string", "rest pose name"),
    ("yaw_rad", "float64", "extra rotation of the object about world +z, rad"),
    ("yaw_deg", "float64", "the same in degrees"),
    ("scene_kind", "string", "table, wall, object or box"),
    ("seed", "int64", "seed of the unit (with the unit's name it fixes every random draw)"),
    ("perception", "string", "segment or none"),
    ("status", "string", "ok (executed), planned (no simulation asked), no_grasp, perception_failed, sim_rejected or error"),
    ("failure_reason", "string", "why the unit has no successful execution ('' on sim success)"),
    ("object_points", "int32", "points of the object cloud given to the planner"),
    ("candidate_kinds", "list<string>", "kinds of the candidate planes, in planning order"),
    ("candidate_fitness", "list<float64>", "best fitness on each candidate plane"),
    ("plane_kind", "string", "kind of the chosen sliding plane (segmentation kind or true plane name)"),
    ("plane_true", "string", "the scene surface the chosen plane matched ('' if none)"),
    ("plane_normal", "list<float64>", "(3,) chosen plane's unit normal, world, toward the object"),
    ("plane_offset_m", "float64", "n·p on the chosen plane, m"),
    ("x", "list<float64>", "(5,) [θR, θL, d, γ, α] in rad, rad, m, rad, rad"),
    ("theta_r_deg", "float64", "θR, degrees"), ("theta_l_deg", "float64", "θL, degrees"),
    ("d_mm", "float64", "d, millimetres"), ("gamma_deg", "float64", "γ, degrees"),
    ("alpha_deg", "float64", "α, degrees"),
    ("fitness", "float64", "fo1 or fo2 at x"), ("gii", "float64", "Grasp Isotropy Index at x"),
    ("area_ratio", "float64", "A_scoop / A_tot at x"), ("feasible", "bool", "open hand reaches the pose"),
    ("grasp_found", "bool", "feasible, fitness > 0 and a finger contact"),
    ("no_grasp_reason", "string", "planner's reason when grasp_found is false"),
    ("contact_kinds", "list<string>", "existing contacts (finger_r1 … finger_l4, support, palm)"),
    ("contact_points_m", "list<float64>", "(C·3,) their world positions, m, row-major"),
    ("T_world_hand", "list<float64>", "(16,) pre-grasp pose of H in the world, row-major, m"),
    ("generations", "int32", "GA generations run"), ("evaluations", "int32", "fitness evaluations"),
    ("verify_candidates", "int32", "K distinct candidates simulated on the cloud model before execution (0: off)"),
    ("verify_perturbations", "int32", "M object-pose perturbations per verified candidate"),
    ("verify_successes", "list<int32>", "each candidate's successes out of M on the cloud model, in the search's rank order"),
    ("verify_chosen", "int32", "rank of the executed candidate (null without verification)"),
    ("verified", "bool", "the executed candidate lifted the cloud model at least once (null without verification)"),
    ("sim_executed", "bool", "the plan was executed in C MuJoCo"),
    ("sim_success", "bool", "lifted and held (null when not executed)"),
    ("sim_reason", "string", "simulator's failure reason"),
    ("sim_lift_mm", "float64", "object rise, mm (null when not executed)"),
    ("sim_slip_mm", "float64", "object motion in the hand after the lift, mm (null when not executed)"),
    ("sim_events", "list<string>", "first contact and phase events, in time order"),
    ("render_s", "float64", "seconds: scene and rendered view"), ("segment_s", "float64", "seconds: segmentation"),
    ("plan_s", "float64", "seconds: planning, all candidate planes"),
    ("verify_s", "float64", "seconds: verification (its search, cloud model and K × M rollouts)"),
    ("sim_s", "float64", "seconds: execution"),
    ("total_s", "float64", "seconds: the whole unit"),
)
"""The row schema: (name, Arrow type, meaning). SI fields carry their unit in the text; degree and
millimetre fields say so in their names."""


def arrow_schema():
    """The Parquet schema of :data:`FIELDS` (needs ``pyarrow``; ``pip install scoopjax[dataset]``).

    Example:
      >>> s = arrow_schema()
      >>> s.field("x").type, s.metadata[b"scoopjax.schema_version"]
      (ListType(list<item: double>), b'2')
    """
    import pyarrow as pa

    prim = {"int32": pa.int32(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(),
            "string": pa.string()}
    fields = []
    for name, typ, doc in FIELDS:
        t = pa.list_(prim[typ[5:-1]]) if typ.startswith("list<") else prim[typ]
        fields.append(pa.field(name, t, metadata={"doc": doc}))
    return pa.schema(fields, metadata={"scoopjax.schema_version": str(SCHEMA_VERSION)})


# ----------------------------------------------------------------------------------------------
# Objects and work units
# ----------------------------------------------------------------------------------------------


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


# ----------------------------------------------------------------------------------------------
# The per-unit job
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class JobConfig:
    """Settings of every unit of a dataset (part of the manifest; a rerun must match them).

    Example:
      >>> JobConfig(perception="none").perception, JobConfig().camera
      ('none', (320, 240))
    """

    objective: str = "fo2"
    """``fo2`` (the paper's) or ``fo1``."""
    n_points: int = 1024
    """Planner points (``ModelConfig.n_points``)."""
    population: int = 50
    """GA population."""
    max_generations: int = 10
    """GA generation cap."""
    min_generations: int = 3
    """Generations before the stall test."""
    perception: str = "segment"
    """``segment`` (render + segment) or ``none`` (the view's object pixels, true planes)."""
    camera: tuple[int, int] = (320, 240)
    """Rendered width × height, pixels (Kinect v2 field of view; 320 × 240 keeps the
    segmentation near 0.35 s a scene)."""
    noise_sigma_1m: float = 0.0018
    """Depth noise σ at 1 m, m (``scene.DepthNoise``: Kinect v2, Khoshelham & Elberink 2012)."""
    simulate: bool = True
    """Execute found grasps in C MuJoCo."""
    verify: int = 0
    """Sim-verified planning (``scoopjax.workflows.verify``): on the chosen plane, the search's ``verify``
    best distinct candidates are simulated on the collision model built from the object cloud the
    planner saw (never the true mesh) under ``verify_perturbations`` start poses each, and the
    most successful one is executed in the true scene (it is executed even when none lifted the
    cloud model; the row's ``verified`` says so). 0: off, the plain plan is executed."""
    verify_perturbations: int = 4
    """Object-pose perturbations per verified candidate (M)."""
    code_version: str = ""
    """Filled in by :func:`run` (scoopjax version and git commit)."""

    def __post_init__(self):
        if self.perception not in ("segment", "none"):
            raise ValueError(f"perception must be 'segment' or 'none', got {self.perception!r}")
        from scoopjax.model.objective import parse_objective

        parse_objective(self.objective)  # the one check of an objective name (ValueError)
        if self.noise_sigma_1m < 0:
            raise ValueError("noise must be non-negative")
        if self.verify < 0 or self.verify_perturbations < 1:
            raise ValueError(f"verify {self.verify}, verify_perturbations {self.verify_perturbations}: give K >= 0 "
                             "candidates (0: no verification) and M >= 1 perturbations")

    def planner_configs(self):
        """``(ModelConfig, SearchConfig)`` of these settings.

        Example:
          >>> cfg, srch = JobConfig(n_points=64, population=8, max_generations=2, min_generations=1).planner_configs()
          >>> cfg.n_points, srch.population_size, srch.stall_window
          (64, 8, 2)
        """
        import scoopjax

        srch = scoopjax.SearchConfig(population_size=self.population, max_generations=self.max_generations,
                                     min_generations=self.min_generations,
                                     stall_window=min(3, self.max_generations))
        return scoopjax.ModelConfig(n_points=self.n_points), srch


def _is_builtin(obj) -> bool:
    from scoopjax.data import objects

    return obj.name in objects.names() and objects.load(obj.name) is obj


def _unit_seed(u: Unit) -> int:
    return (u.seed * 1_000_003 + zlib.crc32(f"{u.object_id}/{u.pose}/{u.kind}".encode())) % (2**31)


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


def _match_true_plane(spec, normal, offset, cos_tol=math.cos(math.radians(5.0)), off_tol=0.02):
    best = None
    for p in spec.planes:
        dn, do = float(np.dot(p.normal, normal)), abs(p.offset - offset)
        if dn >= cos_tol and do <= off_tol and (best is None or do < best[0]):
            best = (do, p)
    return None if best is None else best[1]


def _empty_row(u: Unit, cfg: JobConfig, shard: int, sha: str) -> dict:
    row = {name: None for name, _, _ in FIELDS}
    row.update(schema_version=SCHEMA_VERSION, code_version=cfg.code_version, unit_id=u.id, shard=shard,
               object_id=u.object_id, mesh_sha256=sha, pose=u.pose, scene_kind=u.kind, seed=u.seed,
               perception=cfg.perception, failure_reason="", candidate_kinds=[], candidate_fitness=[],
               sim_executed=False, sim_events=[], render_s=0.0, segment_s=0.0, plan_s=0.0, sim_s=0.0,
               verify_candidates=cfg.verify, verify_perturbations=cfg.verify_perturbations if cfg.verify else 0,
               verify_successes=[], verify_s=0.0)
    return row


def run_unit(u: Unit, obj, sha: str, cfg: JobConfig, shard: int = 0) -> dict:
    """Label one unit: scene, view, (segmentation,) plans, execution. Returns the row (:data:`FIELDS`).

    Expected failures (no plane found, no grasp, a plan the simulator rejects) are rows with a
    ``status`` and ``failure_reason``; an unexpected exception is an ``error`` row naming it.

    Example:
      >>> from scoopjax.data import objects
      >>> u = Unit("apple", "default", "table", 0)
      >>> row = run_unit(u, objects.load("apple"), "-", dataclasses.replace(JobConfig(), camera=(8, 6)))
      >>> row["status"], row["failure_reason"][:40]  # an 8 × 6 image holds no plane
      ('perception_failed', 'no plane found: no plane holds 150 of th')
    """
    import jax

    from scoopjax.data import synthetic as scene
    from scoopjax.sim import simulate_batch
    from scoopjax.workflows import pipeline

    t_all = time.perf_counter()
    row = _empty_row(u, cfg, shard, sha)
    key = jax.random.key(_unit_seed(u))
    yaw = float(np.random.default_rng(_unit_seed(u)).uniform(0.0, 2 * math.pi))
    row.update(yaw_rad=yaw, yaw_deg=math.degrees(yaw))
    model_cfg, search = cfg.planner_configs()
    noise = scene.DepthNoise(sigma_1m=cfg.noise_sigma_1m)
    try:
        t0 = time.perf_counter()
        spec = scene_spec(u, obj, yaw)
        plan_kw = dict(pad_obstacles=N_OBSTACLES, objective=cfg.objective, config=model_cfg, search=search,
                       split_population=False)
        k_view, k_plan = jax.random.fold_in(key, 1), jax.random.fold_in(key, 2)
        try:
            cloud = scene.render(k_view, spec, spec.camera(*cfg.camera), noise=noise)
            row["render_s"] = time.perf_counter() - t0
            if cfg.perception == "segment":
                from scoopjax.perception import segment

                t0 = time.perf_counter()
                seg = segment.segment_scene(cloud, key=_unit_seed(u) + 1)  # apart from the yaw's stream
                pts, planes = seg.object_cloud, seg.candidates
                row["segment_s"] = time.perf_counter() - t0
            else:
                P, lab = cloud.points.reshape(-1, 3), cloud.labels.reshape(-1)
                pts = P[(lab == scene.Label.TARGET) & np.isfinite(P).all(axis=1)]
                planes = tuple(p for p in spec.planes if p.touches)
            row["object_points"] = int(len(pts))
            t0 = time.perf_counter()
            choice = pipeline.plan_on_planes(k_plan, pts, planes, **plan_kw)
            jax.block_until_ready(choice.plans)
            row["plan_s"] = time.perf_counter() - t0
        except ValueError as e:
            row.update(status="perception_failed", failure_reason=str(e))
            return row
        _fill_plan(row, choice)
        pl = choice.plane
        true = _match_true_plane(spec, np.asarray(pl.normal, float), float(pl.offset))
        row["plane_true"] = "" if true is None else true.name
        if not row["grasp_found"]:
            row.update(status="no_grasp", failure_reason=f"no grasp: {row['no_grasp_reason']}")
        elif not cfg.simulate:
            row.update(status="planned", failure_reason="not simulated")
        elif true is None:
            row.update(status="sim_rejected", failure_reason="the chosen plane matches no surface of the scene")
        else:
            t0 = time.perf_counter()
            try:
                sc = sim_scene(spec, obj, true.normal, true.offset)
                executed = choice.plan
                if cfg.verify:
                    try:
                        executed = _verified_plan(row, jax.random.fold_in(key, 3), pts, choice, cfg, plan_kw)
                    except ValueError as e:
                        raise ValueError(f"verification: {e}") from e
                    t0 = time.perf_counter()
                r = simulate_batch([executed], sc, nthread=1)[0]
            except ValueError as e:
                row.update(status="sim_rejected", failure_reason=f"simulator rejected the plan: {e}")
            else:
                row.update(status="ok", sim_executed=True, sim_success=bool(r.success), sim_reason=r.reason,
                           failure_reason="" if r.success else f"execution: {r.reason}",
                           sim_lift_mm=1e3 * float(r.lift), sim_slip_mm=1e3 * float(r.slip),
                           sim_events=[e.name for e in r.contact_events])
            row["sim_s"] = time.perf_counter() - t0
    except Exception as e:  # noqa: BLE001 - one bad unit must not end a long run; its row says why
        row.update(status="error", failure_reason=f"{type(e).__name__}: {e}")
    finally:
        row["total_s"] = time.perf_counter() - t_all
    for k, v in row.items():  # no NaN in a dataset: a value the simulator could not define is null
        if isinstance(v, float) and not math.isfinite(v):
            row[k] = None
    return row


def _verified_plan(row: dict, key, pts: np.ndarray, choice, cfg: JobConfig, plan_kw: dict):
    """Verify on the chosen plane (``JobConfig.verify``); fill the row's verification fields and its
    plan fields with the executed candidate; return that candidate's plan."""
    from scoopjax.workflows import pipeline
    from scoopjax.workflows.verify import VerifyConfig, plan_verified

    t0 = time.perf_counter()
    pl = choice.plane
    kw = {k: v for k, v in plan_kw.items() if k != "pad_obstacles"}
    vp = plan_verified(pts, np.asarray(pl.normal, float), key=key, plane_offset=float(pl.offset),
                       obstacles=pipeline.obstacle_rows(choice.planes, choice.best, N_OBSTACLES),
                       verify=VerifyConfig(candidates=cfg.verify, perturbations=cfg.verify_perturbations, fresh=0),
                       sim_kwargs={"nthread": 1}, **kw)
    _fill_plan(row, choice, vp.plan)
    row.update(verify_successes=[int(c.successes) for c in vp.candidates], verify_chosen=int(vp.chosen),
               verified=bool(vp.verified), verify_s=time.perf_counter() - t0)
    return vp.plan


def _fill_plan(row: dict, choice, plan=None) -> None:
    """The row's plan fields from ``plan`` (default the choice's best plan) on the chosen plane."""
    d = (choice.plan if plan is None else plan).to_dict()
    kinds = [getattr(p, "kind", None) or getattr(p, "name", "") for p in choice.planes]
    found = bool(d["grasp_found"]) if "grasp_found" in d else choice.found
    reason = d.get("no_grasp_reason", "" if found else "no grasp")
    pl = choice.plane
    row.update(
        candidate_kinds=kinds, candidate_fitness=[float(p.fitness) for p in choice.plans],
        plane_kind=kinds[choice.best], plane_normal=[float(v) for v in pl.normal], plane_offset_m=float(pl.offset),
        x=d["x"], **{k: d[k] for k in ("theta_r_deg", "theta_l_deg", "d_mm", "gamma_deg", "alpha_deg", "fitness",
                                        "gii", "area_ratio", "feasible", "generations", "evaluations")},
        grasp_found=found, no_grasp_reason=reason, contact_kinds=list(d["contact_kinds"]),
        contact_points_m=[float(v) for p in d["contact_points_m"] for v in p],
        T_world_hand=[float(v) for r in d["T_world_hand"] for v in r],
    )


# ----------------------------------------------------------------------------------------------
# Shards, manifest, engines
# ----------------------------------------------------------------------------------------------

_PROCESS_READY = False


def die_with_parent(parent_pid: int) -> None:
    """Make this process die when ``parent_pid`` (its parent) ends, however it ends.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (the kernel kills the process when the thread
    that started it exits, also after a SIGKILL of the parent); elsewhere nothing is armed. Then,
    if the parent has already gone (it died before the call), the process exits at once.

    Args:
      parent_pid: the pid of the process that started this one.

    Example:
      >>> die_with_parent(os.getppid())  # armed; this process's parent is alive
    """
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
    if os.getppid() != parent_pid:
        os._exit(1)


def setup_worker(cache_dir: str | None = None, single_thread: bool = False, parent_pid: int | None = None) -> None:
    """Prepare a worker process (once): one JAX CPU device, a shared compilation cache.

    Call before the process's first JAX computation (``ProcessPoolExecutor`` initializer, first
    Ray task); later calls do nothing. ``cache_dir`` is JAX's persistent compilation cache, shared
    by the workers of one machine so that only the first compiles; it is used only when it is the
    user's alone (``scoopjax.cache.trusted_dir``: created 0700, else one warning and no cache).
    ``single_thread`` also turns XLA's intra-op thread pool off; it is off by default because the
    pool's flags change the compiled program (last-bit differences from an in-process run, and no
    shared cache entry). ``parent_pid`` (local workers) makes the process die with its parent
    (:func:`die_with_parent`) and ignore Ctrl-C (the parent stops its workers itself).

    Example:
      >>> setup_worker(None, single_thread=False)  # in a running process: keeps its devices
    """
    global _PROCESS_READY
    if parent_pid is not None:
        import signal

        die_with_parent(parent_pid)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if _PROCESS_READY:
        return
    _PROCESS_READY = True
    if single_thread and "intra_op_parallelism_threads" not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                                   " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1").strip()
    import jax

    try:
        jax.config.update("jax_num_cpu_devices", 1)
    except RuntimeError:  # the backend already runs (in-process engine): keep it
        pass
    if cache_dir and not jax.config.jax_compilation_cache_dir:
        from scoopjax import cache

        folder = cache.trusted_dir(cache_dir)
        if folder is not None:
            jax.config.update("jax_compilation_cache_dir", str(folder))
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def run_shard(index: int, units: Sequence[Unit], sources: dict, cfg: JobConfig, cache_dir: str | None = None,
              setup: bool = True) -> dict:
    """Label a shard's units in this process; returns ``{"index", "rows", "rss_mib", "seconds", "pid"}``.

    ``sources`` maps object ids to a built-in name or a mesh ``(file name, bytes, scale, density,
    max_poses, coacd)``: the mesh travels with the work, so Ray nodes need no shared file system. With
    ``setup`` the process is first made a worker (:func:`setup_worker`); the in-process engine
    leaves its caller's JAX settings alone.

    Example:
      >>> out = run_shard(0, [], {}, JobConfig(), setup=False)
      >>> out["index"], out["rows"]
      (0, [])
    """
    import resource

    from scoopjax.threads import one_blas_thread

    if setup:
        setup_worker(cache_dir)
    t0 = time.perf_counter()
    rows = []
    cache: dict = {}
    # One BLAS thread in every engine: the workers are one per core, and a second BLAS thread per
    # worker only oversubscribes the cores (scoopjax.threads); the in-process engine does the
    # same, so that its rows are the workers' rows.
    with one_blas_thread():
        for u in units:
            if u.object_id not in cache:
                cache[u.object_id] = _resolve_source(sources[u.object_id])
            obj, sha = cache[u.object_id]
            rows.append(run_unit(u, obj, sha, cfg, index))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"index": index, "rows": rows, "rss_mib": rss, "seconds": time.perf_counter() - t0, "pid": os.getpid()}


def _resolve_source(src):
    from scoopjax.data import objects

    if isinstance(src, str):
        return objects.load(src), builtin_sha256(src)
    path, data, scale, density, max_poses, coacd = src
    return load_mesh_object(path, scale, density, max_poses, data=data, coacd=coacd)


def _atomic_write(path: pathlib.Path, write) -> None:
    from scoopjax import io

    with io.atomic_path(path) as tmp:
        write(tmp)


def write_shard(out: pathlib.Path, index: int, rows: list[dict]) -> pathlib.Path:
    """Write one shard atomically (``shard-IIIII.parquet``, mode 0644) and return its path.

    Example:
      >>> import tempfile, pyarrow.parquet as pq
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     p = write_shard(pathlib.Path(tmp), 3, [])
      ...     p.name, pq.read_metadata(p).num_rows, oct(p.stat().st_mode & 0o777)
      ('shard-00003.parquet', 0, '0o644')
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = pathlib.Path(out) / f"shard-{index:05d}.parquet"
    table = pa.Table.from_pylist(rows, schema=arrow_schema())
    _atomic_write(path, lambda p: pq.write_table(table, p))
    return path


def _shard_done(path: pathlib.Path, n_rows: int) -> bool:
    import pyarrow.parquet as pq

    try:
        md = pq.read_metadata(path)
        return md.num_rows == n_rows and md.schema.to_arrow_schema().metadata.get(
            b"scoopjax.schema_version") == str(SCHEMA_VERSION).encode()
    except Exception:  # noqa: BLE001 - missing or unreadable: not done
        return False


def read_dataset(out: str | os.PathLike, columns: Sequence[str] | None = None):
    """All shards of a dataset folder as one ``pyarrow.Table`` (rows in unit order; all or some columns).

    Example:
      >>> import tempfile
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     _ = write_shard(pathlib.Path(tmp), 0, [])
      ...     read_dataset(tmp).num_rows
      0
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted(pathlib.Path(out).glob(SHARD_GLOB))
    if not files:
        t = arrow_schema().empty_table()
        return t.select(list(columns)) if columns else t
    return pa.concat_tables([pq.read_table(f, columns=columns) for f in files])


def code_version() -> str:
    """``scoopjax`` version and the git commit of its checkout (``+dirty`` if modified).

    Example:
      >>> code_version().startswith("scoopjax ")
      True
    """
    import subprocess

    import scoopjax

    here = pathlib.Path(__file__).resolve().parent
    try:
        c = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=here, capture_output=True, text=True,
                           timeout=10, check=True).stdout.strip()
        d = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "."], cwd=here,
                           capture_output=True, text=True, timeout=10).stdout.strip()
        return f"scoopjax {scoopjax.__version__} {c}{'+dirty' if d else ''}"
    except Exception:  # noqa: BLE001 - not a git checkout (an installed wheel)
        return f"scoopjax {scoopjax.__version__}"


def _load_source(source: str, scale: float, density: float, max_poses: int | None, coacd: bool = False):
    """(objects, sources map, skipped list) of a SOURCE: "builtin", names joined by ",", or a folder."""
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


def run(source: str, out: str | os.PathLike, *, cfg: JobConfig = JobConfig(), kinds: Sequence[str] = SCENE_KINDS,
        seeds: int = 1, max_poses: int | None = None, shard_size: int = 8, workers: int | None = None,
        ray: str | None = None, scale: float = 1.0, density: float = DEFAULT_DENSITY, progress: bool = True,
        max_units: int | None = None, cache_dir: str | os.PathLike | None = None, coacd: bool = False) -> dict:
    """Make (or resume) a dataset in ``out``; returns the manifest.

    Args:
      source: ``"builtin"`` (every built-in object), built-in names joined by commas, or a folder
        of meshes.
      out: the dataset folder (created).
      cfg: the per-unit settings (:class:`JobConfig`).
      kinds, seeds, max_poses: which units (:func:`list_units`); ``max_units`` keeps the first.
      shard_size: units per shard file.
      workers: local processes (default: the CPUs this process may use); 0 runs in this process.
      ray: a Ray address or ``"auto"``: run the shards as Ray tasks instead.
      scale, density: folder meshes' unit factor to metres and density (kg/m³).
      coacd: folder meshes as CoACD convex parts instead of their convex hulls.
      progress: show a progress bar and the summary table (rich).
      cache_dir: JAX's persistent compilation cache of the worker processes (default the user's,
        ``scoopjax.cache.cache_dir()``; none when ``SCOOPJAX_CACHE_DIR=off``); used only when it
        is the user's alone. The in-process engine leaves this process's JAX settings alone.

    Returns:
      The manifest (also in ``out/manifest.json``).

    Raises:
      ValueError: a bad source, option, or a folder holding a dataset made with other settings.

    Example:
      >>> run("teapot", "/tmp/never_made")
      Traceback (most recent call last):
      ...
      ValueError: unknown object 'teapot'; known objects: ...
    """
    if shard_size < 1:
        raise ValueError(f"shard_size must be at least 1, got {shard_size}")
    objs, sources, skipped = _load_source(source, scale, density, max_poses, coacd)
    units = list_units(objs, kinds, seeds, max_poses)[:max_units]
    if not units:
        raise ValueError("no work unit: no usable object")
    cfg = dataclasses.replace(cfg, code_version=cfg.code_version or code_version())
    outp = pathlib.Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    shards = [units[i:i + shard_size] for i in range(0, len(units), shard_size)]
    settings = {"source": str(source), "kinds": list(kinds), "seeds": seeds, "max_poses": max_poses,
                "shard_size": shard_size, "scale": scale, "density": density, "coacd": coacd, "max_units": max_units,
                "job": {k: v for k, v in dataclasses.asdict(cfg).items() if k != "code_version"}}
    settings = json.loads(json.dumps(settings))
    mpath = outp / "manifest.json"
    manifest = json.loads(mpath.read_text()) if mpath.exists() else {}
    if manifest and manifest.get("settings") != settings:
        raise ValueError(f"{outp} holds a dataset made with other settings (manifest.json); "
                         "use a new --out or the same options")
    manifest.update({"schema_version": SCHEMA_VERSION, "schema": [{"name": n, "type": t, "doc": d} for n, t, d in FIELDS],
                     "settings": settings, "code_version": cfg.code_version, "units": len(units),
                     "shards_total": len(shards), "skipped": skipped})
    manifest.setdefault("shards", {})
    manifest.setdefault("created", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
    todo = [i for i, s in enumerate(shards) if not _shard_done(outp / f"shard-{i:05d}.parquet", len(s))]
    n_workers = len(os.sched_getaffinity(0)) if workers is None else workers
    engine = f"ray {ray}" if ray else ("in-process" if n_workers == 0 else f"{n_workers} local processes")
    manifest["engine"] = engine
    cache = default_cache_dir(cache_dir)

    def save():
        manifest["updated"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        manifest["complete"] = all(_shard_done(outp / f"shard-{i:05d}.parquet", len(s)) for i, s in enumerate(shards))
        text = json.dumps(manifest, indent=1, default=str) + "\n"
        _atomic_write(mpath, lambda p: p.write_text(text))

    def done(res: dict) -> None:
        write_shard(outp, res["index"], res["rows"])
        manifest["shards"][f"shard-{res['index']:05d}.parquet"] = {
            "rows": len(res["rows"]), "seconds": round(res["seconds"], 3), "worker_rss_mib": round(res["rss_mib"], 1),
            "pid": res["pid"], "finished_unix": round(time.time(), 3)}
        save()

    save()
    t0 = time.perf_counter()
    n_todo = sum(len(shards[i]) for i in todo)
    restarts = 0
    with _Progress(progress, n_todo, len(units) - n_todo) as bar, _signals_raise():
        jobs = [(i, shards[i], {u.object_id: sources[u.object_id] for u in shards[i]}) for i in todo]
        if ray:
            if jobs:  # a finished dataset needs no cluster
                _run_ray(ray, jobs, cfg, cache, done, bar)
        elif n_workers == 0:
            for i, us, src in jobs:
                res = run_shard(i, us, src, cfg, setup=False)
                done(res)
                bar.advance(len(us))
        else:
            restarts = _run_local(n_workers, jobs, cfg, cache, done, bar) if jobs else 0
    wall = time.perf_counter() - t0
    manifest.setdefault("runs", []).append({"engine": engine, "units_run": n_todo, "wall_s": round(wall, 3),
                                            "worker_pool_restarts": restarts,
                                            "units_per_s": round(n_todo / wall, 4) if wall > 0 and n_todo else None,
                                            "loadavg": list(os.getloadavg())})
    save()
    if progress:
        _summary(outp, manifest)
    return manifest


def _run_local(n: int, jobs, cfg, cache, done, bar, retries: int = 3) -> int:
    """Run the jobs on a pool of n spawned processes; restart the pool when a worker dies.

    Returns the number of restarts; raises RuntimeError when shards are left after ``retries`` pools.
    """
    import concurrent.futures as cf
    import multiprocessing as mp

    pending = list(jobs)
    for attempt in range(retries):
        left = {j[0]: j for j in pending}
        ctx = mp.get_context("spawn")
        pool = cf.ProcessPoolExecutor(max_workers=min(n, len(pending)), mp_context=ctx, initializer=setup_worker,
                                      initargs=(cache, False, os.getpid()))
        try:
            futs = {pool.submit(run_shard, i, us, src, cfg, cache): i for i, us, src in pending}
            for f in cf.as_completed(futs):
                res = f.result()
                done(res)
                bar.advance(len(left.pop(res["index"])[1]))
        except cf.process.BrokenProcessPool:  # a worker died: restart the pool on what is left
            pool.shutdown(wait=True)
        except BaseException:  # a signal (_Stopped, KeyboardInterrupt) or an error: no worker outlives it
            _kill_pool(pool)
            raise
        else:
            pool.shutdown(wait=True)
        pending = list(left.values())
        if not pending:
            return attempt
    raise RuntimeError(f"{len(pending)} shard(s) failed {retries} times (workers died); rerun to resume")


def _kill_pool(pool) -> None:
    """Kill a process pool's workers now (running shards are lost; they rerun on resume)."""
    procs = list(getattr(pool, "_processes", {}).values())
    for p in procs:
        try:
            p.kill()
        except Exception:  # noqa: BLE001 - already gone
            pass
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        p.join(timeout=5)


class _Stopped(BaseException):
    """SIGINT, SIGTERM or SIGHUP arrived while a dataset ran; ``signum`` says which."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class _signals_raise:
    """While active (main thread only): SIGINT, SIGTERM and SIGHUP raise :class:`_Stopped` in the main
    thread, so that the engines' cleanup runs; the previous handlers come back on exit."""

    def __enter__(self):
        self.old = self.install()
        return self

    @classmethod
    def install(cls) -> dict:
        """Set the handlers (again: ``ray.init`` replaces SIGTERM's); returns the ones replaced."""
        import signal
        import threading

        old = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT, getattr(signal, "SIGHUP", None)):
                if sig is not None:
                    old[sig] = signal.signal(sig, cls._raise)
        return old

    deferred: list[int] | None = None
    """While a list (inside Ray's waits, which are C code: an exception raised there comes out as a
    SystemError), a signal is only recorded here and :meth:`check` raises it at the next chance."""

    @classmethod
    def _raise(cls, signum, _frame):
        if cls.deferred is not None:
            cls.deferred.append(signum)
            return
        raise _Stopped(signum)

    @classmethod
    def check(cls) -> None:
        """Raise a recorded signal (see :attr:`deferred`)."""
        if cls.deferred:
            raise _Stopped(cls.deferred[0])

    def __exit__(self, *exc):
        import signal

        for sig, h in self.old.items():
            signal.signal(sig, h)


def is_local_address(address: str | None) -> bool:
    """Whether a ``--ray`` address is this machine (``local``, or a loopback host).

    ``auto`` is not: it joins whatever cluster this machine belongs to, which may span others.

    Example:
      >>> [is_local_address(a) for a in ("local", "127.0.0.1:6379", "localhost:6379", "auto", "10.0.0.5:6379")]
      [True, True, True, False, False]
    """
    from scoopjax.io import is_loopback  # the one loopback rule

    if address in (None, "", "local"):
        return True
    return is_loopback(address.split("://")[-1].rsplit(":", 1)[0].strip("[]"))


_RAY_NOTED: set[str] = set()


def _ray_note(address: str) -> None:
    """Print Ray's security note once per address: :data:`RAY_NOTE` for a cluster elsewhere,
    :data:`RAY_LOCAL_NOTE` for the Ray ``--ray local`` starts (it too listens on every interface)."""
    if address in _RAY_NOTED:
        return
    _RAY_NOTED.add(address)
    if not is_local_address(address):
        note = RAY_NOTE.format(address=address)
    elif address == "local":
        note = RAY_LOCAL_NOTE.format(address=address)
    else:
        return  # a cluster already running on this machine's loopback: its owner chose its ports
    print(f"scoopjax dataset: note: {note}", file=sys.stderr, flush=True)


def _run_ray(address: str, jobs, cfg, cache, done, bar) -> None:
    try:
        import ray
    except ImportError:
        raise ValueError("--ray needs Ray: pip install 'scoopjax[ray]'") from None
    _ray_note(address)
    started_here = not ray.is_initialized()
    if started_here:
        try:
            ray.init(address=address, log_to_driver=False, include_dashboard=False)
        except BaseException:  # Ctrl-C (or an error) half-way: stop whatever it started
            ray.shutdown()
            raise
        _signals_raise.install()  # ray.init put its own SIGTERM handler (a bare exit) in place of ours
    task = ray.remote(num_cpus=1, max_retries=3)(run_shard)
    refs = {task.remote(i, us, src, cfg, cache): len(us) for i, us, src in jobs}
    _signals_raise.deferred = []
    try:
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1, timeout=0.5)  # wakes up for signals
            _signals_raise.check()
            for r in ready:
                done(ray.get(r))
                bar.advance(refs.pop(r))
    except BaseException:  # a signal or an error: cancel what is left, then let go of the cluster
        _signals_raise.deferred = None
        for r in refs:
            try:
                ray.cancel(r, force=True)
            except Exception:  # noqa: BLE001 - finished or already gone
                pass
        if started_here:
            ray.shutdown()  # also stops the processes of a Ray that ray.init started here
        raise
    finally:
        _signals_raise.deferred = None


class _Progress:
    """A rich progress bar (units, rate, elapsed, ETA), or nothing."""

    def __init__(self, show: bool, total: int, skipped: int):
        self.show, self.total, self.skipped, self.n, self.t0 = show, total, skipped, 0, time.perf_counter()

    def __enter__(self):
        if self.show:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.p = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                              TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
                              TimeRemainingColumn())
            self.p.__enter__()
            self.task = self.p.add_task(f"units ({self.skipped} done before)", total=self.total, rate="")
        return self

    def advance(self, k: int) -> None:
        self.n += k
        if self.show:
            rate = self.n / max(time.perf_counter() - self.t0, 1e-9)
            self.p.update(self.task, advance=k, rate=f"{rate:.2f} units/s")

    def __exit__(self, *exc):
        if self.show:
            self.p.__exit__(*exc)


def _summary(out: pathlib.Path, manifest: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    t = read_dataset(out, ["unit_id", "status", "sim_success", "sim_executed", "grasp_found"]).to_pydict()
    n = len(t["unit_id"])
    tab = Table(title=f"dataset {out} ({manifest['engine']})")
    tab.add_column("what")
    tab.add_column("value", justify="right")
    st = t["status"]
    for s in ("ok", "planned", "no_grasp", "perception_failed", "sim_rejected", "error"):
        tab.add_row(f"rows: {s}", str(st.count(s)))
    succ = sum(1 for v in t["sim_success"] if v)
    execd = sum(1 for v in t["sim_executed"] if v)
    tab.add_row("rows", f"{n} of {manifest['units']} units")
    tab.add_row("grasp found", f"{sum(1 for v in t['grasp_found'] if v)}/{n}")
    tab.add_row("execution success", f"{succ}/{execd}")
    run = manifest["runs"][-1]
    tab.add_row("this run", f"{run['units_run']} units in {run['wall_s']:.1f} s"
                + (f" ({run['units_per_s']:.2f}/s)" if run["units_per_s"] else ""))
    tab.add_row("skipped meshes", str(len(manifest["skipped"])))
    Console().print(tab)


def default_cache_dir(cache_dir: str | os.PathLike | None = None) -> str | None:
    """The workers' compilation cache: ``cache_dir``, else the user's (``scoopjax.cache.cache_dir()``).

    Never the output folder: a dataset folder is often on a shared disk, and the cache holds
    programs that are executed. None when ``SCOOPJAX_CACHE_DIR=off`` and no folder is given.

    Example:
      >>> default_cache_dir("/tmp/c"), default_cache_dir("/tmp/out/.jax_cache") != default_cache_dir()
      ('/tmp/c', True)
    """
    from scoopjax import cache

    folder = pathlib.Path(cache_dir).expanduser() if cache_dir else cache.cache_dir()
    return None if folder is None else str(folder.resolve())


def build_parser() -> argparse.ArgumentParser:
    """The ``scoopjax dataset`` argument parser.

    Example:
      >>> a = build_parser().parse_args(["builtin", "--out", "ds", "--kinds", "table", "wall", "--ray", "auto"])
      >>> a.source, a.kinds, a.ray, a.perception
      ('builtin', ['table', 'wall'], 'auto', 'segment')
    """
    ap = argparse.ArgumentParser(prog="scoopjax dataset", description="Make (or resume) a scoop-grasp dataset.")
    ap.add_argument("source", help="'builtin', built-in names joined by commas, or a folder of .obj/.stl/.ply meshes")
    ap.add_argument("--out", required=True, help="dataset folder (Parquet shards + manifest.json)")
    ap.add_argument("--kinds", nargs="+", default=list(SCENE_KINDS), choices=SCENE_KINDS,
                    help="scene kinds (default all: table, wall, object = against the cracker box, box = in the open box)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per object, pose and scene kind")
    ap.add_argument("--poses", type=int, default=None, help="at most this many rest poses per object")
    ap.add_argument("--max-units", type=int, default=None, help="only the first N units")
    ap.add_argument("--perception", choices=("segment", "none"), default="segment",
                    help="segment the rendered view (default), or give the planner the view's object points and "
                         "the true planes (none)")
    ap.add_argument("--objective", choices=("fo1", "fo2"), default="fo2", help="planning objective (default fo2, the paper's)")
    ap.add_argument("--points", type=int, default=1024, help="planner points")
    ap.add_argument("--population", type=int, default=50, help="GA population (default 50)")
    ap.add_argument("--generations", type=int, default=10, help="GA generation cap")
    ap.add_argument("--min-generations", type=int, default=3, help="generations before the stall test (default 3)")
    ap.add_argument("--camera", nargs=2, type=int, default=(320, 240), metavar=("W", "H"), help="pixels")
    ap.add_argument("--noise-mm", type=float, default=1.8, help="depth noise σ at 1 m, mm")
    ap.add_argument("--no-sim", action="store_true", help="plan only; do not execute in MuJoCo")
    ap.add_argument("--verify", type=int, default=0, metavar="K",
                    help="sim-verified planning: execute the best of K candidates on the cloud model (default 0: off)")
    ap.add_argument("--verify-perturbations", type=int, default=4, metavar="M",
                    help="object-pose perturbations per candidate with --verify (default 4)")
    ap.add_argument("--scale", type=float, default=1.0, help="folder meshes: factor to metres (1e-3 for mm)")
    ap.add_argument("--density", type=float, default=DEFAULT_DENSITY, help="folder meshes: kg/m³")
    ap.add_argument("--coacd", action="store_true", help="folder meshes: CoACD convex parts, not the hull")
    ap.add_argument("--shard-size", type=int, default=8, help="units per Parquet shard")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default one per core; 0: in-process)")
    ap.add_argument("--ray", default=None, metavar="ADDRESS", help="run on a Ray cluster (address or 'auto')")
    ap.add_argument("--cache-dir", default=None,
                    help="JAX compilation cache of the workers (default the user's, as SCOOPJAX_CACHE_DIR; "
                         "used only when private to you)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``python -m scoopjax.workflows.dataset SOURCE --out DIR``: 0 done, 1 bad input, 3 shards left undone,
    128 + N stopped by signal N (130 Ctrl-C, 143 SIGTERM; every worker stopped, rerun to resume).

    Example:
      >>> import contextlib, sys
      >>> with contextlib.redirect_stderr(sys.stdout):
      ...     main(["teapot", "--out", "/tmp/never_made", "--quiet"])
      scoopjax dataset: error: unknown object 'teapot'; known objects: ...
      1
    """
    a = build_parser().parse_args(argv)
    if a.workers == 0 and not a.ray:  # this process plans: one device and the shared cache, as a worker
        setup_worker(default_cache_dir(a.cache_dir))
    try:
        cfg = JobConfig(objective=a.objective, n_points=a.points, population=a.population,
                        max_generations=a.generations, min_generations=a.min_generations, perception=a.perception,
                        camera=tuple(a.camera), noise_sigma_1m=a.noise_mm * 1e-3, simulate=not a.no_sim,
                        verify=a.verify, verify_perturbations=a.verify_perturbations)
        cfg.planner_configs()
        m = run(a.source, a.out, cfg=cfg, kinds=a.kinds, seeds=a.seeds, max_poses=a.poses, shard_size=a.shard_size,
                workers=a.workers, ray=a.ray, scale=a.scale, density=a.density, progress=not a.quiet,
                max_units=a.max_units, cache_dir=a.cache_dir, coacd=a.coacd)
    except ValueError as e:
        print(f"scoopjax dataset: error: {e}", file=sys.stderr)
        return 1
    except RuntimeError as e:
        print(f"scoopjax dataset: {e}", file=sys.stderr)
        return 3
    except (_Stopped, KeyboardInterrupt) as e:
        import signal

        signum = e.signum if isinstance(e, _Stopped) else int(signal.SIGINT)
        print(f"scoopjax dataset: stopped by {signal.Signals(signum).name}; every worker stopped, the finished "
              f"shards are in {a.out} (rerun the same command to resume)", file=sys.stderr)
        return EXIT_SIGNAL + signum
    return 0 if m.get("complete") else 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
