"""A user's mesh in physics: convex decomposition (CoACD, cached) and a :class:`SimScene` on a table.

MuJoCo collides convex shapes only, so a mesh is split into convex parts by CoACD (Wei et al.,
*Approximate convex decomposition for 3D meshes with collision-aware concavity and tree search*,
SIGGRAPH 2022; ``pip install "scoopjax[mesh]"``). The parts are cached per mesh content, scale and
settings in ``scoopjax.cache.coacd_dir()`` (``$SCOOPJAX_CACHE_DIR/coacd`` when that variable names
a folder), so a mesh is decomposed once. A decomposition takes seconds to minutes
(:func:`coacd_estimate_s`; measured in ``benchmarks/bench_coacd.py``): ``collision="hull"`` skips
it (the convex hull: instant, but it fills concavities), and ``budget_s`` bounds it (CoACD runs in
a child process that is stopped past the budget, then the convex hull is used, with one line
saying so).

Frames: the plan was made in the mesh file's frame with some sliding-plane normal n. The simulator
needs gravity along −z, so :func:`scene_from_mesh` returns the scene together with ``T_sim_file``,
the rigid motion that turns n into +z and puts the mesh's lowest point (along n) on the table
z = 0; :func:`transform_plan` moves a plan by it. Host-side NumPy, SI units.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from scoopjax.sim.scene import SimScene
from scoopjax.spatial import quat_wxyz, rotation_to_z

DEFAULT_DENSITY = 500.0
"""Density (kg/m³) used when neither a mass nor a density is given (a light household object;
the command line says when it uses it)."""
MAX_PART_VERTICES = 64
"""Vertex limit of each convex part (MJX collides hulls of ≤ 100 vertices)."""
COLLISIONS = ("coacd", "hull")
"""How a mesh becomes physics: ``coacd`` (convex parts, tight for a concave object) or ``hull``
(the mesh's convex hull: instant, but it fills concavities: a mug's opening, a bowl's hollow)."""
COACD_BUDGET_S = 60.0
"""The command line's default time budget of one CoACD decomposition (s); past it the convex hull
is used (the API's default is no budget)."""
PROGRESS_EVERY_S = 10.0
"""Seconds between the progress lines of a decomposition with a budget."""
COACD_FIT = (7.71, 0.00262)
"""``(a, b)`` of the estimate ``a + b * faces`` (s) of :func:`coacd_estimate_s` for a watertight
mesh, fitted by least squares to the watertight runs of ``benchmarks/results/bench_coacd.json``
(this module's settings, a shared 2-core VM)."""
COACD_OPEN_MESH_S = 600.0
"""The estimate for a mesh with holes (not watertight), a measured lower bound (s): a 912-face
open torus ran past a 600 s budget in ``benchmarks/bench_coacd.py --budget 600`` (its watertight
original: 8–13 s), and all three open meshes of ``bench_coacd.json`` (240–912 faces) passed 150 s."""


def _cache_root() -> Path:
    from scoopjax import cache

    return cache.coacd_dir()  # the one home of the cache locations (inside $SCOOPJAX_CACHE_DIR when set)


def coacd_estimate_s(n_faces: int, watertight: bool = True) -> float:
    """Expected seconds of one CoACD decomposition of a concave mesh with ``n_faces`` faces.

    A watertight mesh: the least-squares line :data:`COACD_FIT` through the times measured by
    ``benchmarks/bench_coacd.py`` with this module's settings on a shared 2-core VM; CoACD's time
    depends on the shape more than on the face count (its tree search), so this is the order of
    magnitude, not a promise. A mesh with holes: :data:`COACD_OPEN_MESH_S`, a measured lower bound.

    Args:
      n_faces: the mesh's face count.
      watertight: whether the mesh is closed (``trimesh.Trimesh.is_watertight``).

    Returns:
      Seconds (at least 1).

    Example:
      >>> coacd_estimate_s(1920) >= coacd_estimate_s(256) >= 1.0, coacd_estimate_s(912, watertight=False)
      (True, 600.0)
    """
    if not watertight:
        return COACD_OPEN_MESH_S
    a, b = COACD_FIT
    return max(1.0, a + b * float(n_faces))


def convex_parts(mesh: Any, *, threshold: float = 0.05, max_parts: int = 16, cache: bool = True,
                 collision: str = "coacd", budget_s: float | None = None,
                 progress: Callable[[str], None] | None = None, label: str = "the mesh") -> list[np.ndarray]:
    """Convex parts of a mesh by CoACD (cached per mesh content and settings), or its convex hull.

    Args:
      mesh: a ``trimesh.Trimesh`` (m, any frame).
      threshold: CoACD's concavity threshold (smaller: more, tighter parts).
      max_parts: most parts (merged down to this).
      cache: read and write the decomposition cache.
      collision: ``"coacd"`` (convex parts) or ``"hull"`` (one part: the convex hull, no CoACD).
      budget_s: most seconds for CoACD (s); it then runs in a child process, stopped past the
        budget, and the convex hull is returned instead (one line through ``progress``, else a
        warning; nothing cached). None: no budget (CoACD runs in this process).
      progress: called with one line before CoACD (faces and expected seconds), every
        :data:`PROGRESS_EVERY_S` while it runs (with a budget) and on a fallback to the hull.
      label: the mesh's name in those lines.

    Returns:
      List of (V_i, 3) float64 vertex arrays in the mesh's frame (m), V_i ≤ ``MAX_PART_VERTICES``.

    Raises:
      ValueError: an unknown ``collision``, a non-positive budget, CoACD not installed (the
        message gives the install line) or failing.

    Example:
      >>> import trimesh
      >>> parts = convex_parts(trimesh.creation.box((0.04, 0.06, 0.02)), cache=False)  # a convex mesh: one part
      >>> len(parts), parts[0].max(0).round(3).tolist()
      (1, [0.02, 0.03, 0.01])
      >>> ring = trimesh.creation.annulus(0.03, 0.04, 0.05, sections=16)  # concave; its hull is a 16-gon prism
      >>> [len(p) for p in convex_parts(ring, collision="hull")]
      [32]
    """
    import trimesh

    if collision not in COLLISIONS:
        raise ValueError(f"collision {collision!r}: give one of {', '.join(COLLISIONS)}")
    if budget_s is not None and not budget_s > 0:
        raise ValueError(f"CoACD budget {budget_s} s: give a positive number of seconds (inf: no budget)")
    if budget_s is not None and math.isinf(budget_s):
        budget_s = None
    v = np.asarray(mesh.vertices, np.float64)
    f = np.asarray(mesh.faces, np.int64)
    if collision == "hull":
        return [_limit(np.asarray(trimesh.Trimesh(v, f, process=False).convex_hull.vertices, np.float64))]
    h = hashlib.sha256(v.tobytes() + f.tobytes() + repr((threshold, max_parts, MAX_PART_VERTICES)).encode())
    path = _cache_root() / f"{h.hexdigest()[:32]}.npz"
    if cache and path.exists():
        try:
            with np.load(path) as z:
                return [z[k] for k in sorted(z.files, key=lambda s: int(s[1:]))]
        except (OSError, ValueError, KeyError):
            pass  # a damaged entry: decompose again
    hull = trimesh.Trimesh(v, f, process=False).convex_hull
    tm = trimesh.Trimesh(v, f)
    if abs(hull.volume - abs(tm.volume)) <= 1e-3 * hull.volume:
        parts = [np.asarray(hull.vertices, np.float64)]  # already convex
    else:
        closed = bool(tm.is_watertight)
        expected = coacd_estimate_s(len(f), closed)
        if progress is not None:
            progress(f"decomposing {label} ({len(f)} faces{'' if closed else ', not watertight'}) into convex parts "
                     f"with CoACD: ~{expected:.0f} s expected{'' if closed else ' or more'}"
                     + (f", budget {budget_s:g} s" if budget_s is not None else "") + " (cached after the first time)")
        if budget_s is None:
            try:
                import coacd
            except ImportError:
                raise ValueError(_NO_COACD) from None
            coacd.set_log_level("error")
            try:
                res = coacd.run_coacd(coacd.Mesh(v, f), threshold=threshold, max_convex_hull=max_parts,
                                      max_ch_vertex=MAX_PART_VERTICES, decimate=True, seed=0)
            except Exception as e:  # noqa: BLE001 - CoACD raises RuntimeError on bad meshes
                raise ValueError(f"CoACD could not decompose the mesh ({type(e).__name__}: {e})") from None
            raw = [np.asarray(pv, np.float64) for pv, _ in res]
        else:
            raw = _coacd_in_child(v, f, threshold, max_parts, budget_s, progress, expected)
            if raw is None:
                msg = (f"CoACD passed its {budget_s:g} s budget on {label} ({len(f)} faces); using its convex hull, "
                       "which fills concave parts (more time: --coacd-budget S / budget_s; none: --collision hull)")
                if progress is not None:
                    progress(msg)
                else:
                    warnings.warn(msg, stacklevel=2)
                return [_limit(np.asarray(hull.vertices, np.float64))]
        parts = [p for p in raw if len(p) >= 4]
    parts = [_limit(p) for p in parts]
    if cache:
        from scoopjax import io

        try:
            with io.atomic_path(path) as tmp, open(tmp, "wb") as fh:
                np.savez(fh, **{f"p{i}": p for i, p in enumerate(parts)})
        except OSError:
            pass  # no cache: decompose again next time
    return parts


_NO_COACD = 'convex decomposition needs CoACD: pip install "scoopjax[mesh]" (or use the convex hull: --collision hull)'

_WORKER = r"""
import ctypes, os, signal, sys
if sys.platform.startswith("linux"):  # die with the parent, however it ends
    try:
        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
if os.getppid() != int(sys.argv[3]):
    os._exit(1)
import numpy as np
try:
    import coacd
except ImportError:
    sys.exit(3)
z = np.load(sys.argv[1])
coacd.set_log_level("error")
res = coacd.run_coacd(coacd.Mesh(z["v"], z["f"]), threshold=float(z["threshold"]), max_convex_hull=int(z["max_parts"]),
                      max_ch_vertex=int(z["max_ch_vertex"]), decimate=True, seed=0)
np.savez(sys.argv[2], *[np.asarray(pv, np.float64) for pv, _ in res])
"""
"""The child process of a decomposition with a budget: only NumPy and CoACD (no JAX), killed with its parent."""


def _coacd_in_child(v: np.ndarray, f: np.ndarray, threshold: float, max_parts: int, budget_s: float,
                    progress: Callable[[str], None] | None, expected_s: float) -> list[np.ndarray] | None:
    """CoACD's raw parts from a child process, or None when it ran past ``budget_s`` (then killed)."""
    with tempfile.TemporaryDirectory(prefix="scoopjax_coacd_") as d:
        inp, out, err = Path(d) / "in.npz", Path(d) / "out.npz", Path(d) / "err.txt"
        np.savez(inp, v=v, f=f, threshold=threshold, max_parts=max_parts, max_ch_vertex=MAX_PART_VERTICES)
        with open(err, "wb") as fe:
            proc = subprocess.Popen([sys.executable, "-c", _WORKER, str(inp), str(out), str(os.getpid())],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=fe)
        t0, tick = time.monotonic(), PROGRESS_EVERY_S
        try:
            while proc.poll() is None:
                left = budget_s - (time.monotonic() - t0)
                if left <= 0:
                    return None
                try:
                    proc.wait(timeout=min(0.25, left))
                except subprocess.TimeoutExpired:
                    pass
                if progress is not None and proc.returncode is None and time.monotonic() - t0 >= tick:
                    progress(f"  CoACD: {tick:.0f} s (expected ~{expected_s:.0f} s, budget {budget_s:g} s)")
                    tick += PROGRESS_EVERY_S
        finally:
            if proc.poll() is None:  # past the budget, Ctrl-C or an error here: stop the child
                proc.kill()
                proc.wait()
        if proc.returncode == 3:
            raise ValueError(_NO_COACD)
        if proc.returncode != 0:
            last = err.read_text(errors="replace").strip().splitlines()[-1:] or [f"exit status {proc.returncode}"]
            raise ValueError(f"CoACD could not decompose the mesh ({last[0]})")
        with np.load(out) as z:
            return [np.asarray(z[k], np.float64) for k in sorted(z.files, key=lambda s: int(s.rsplit("_", 1)[1]))]


def _limit(p: np.ndarray) -> np.ndarray:
    """A part's hull vertices, subsampled to at most ``MAX_PART_VERTICES`` (farthest-point order)."""
    import trimesh

    hv = np.asarray(trimesh.Trimesh(p).convex_hull.vertices, np.float64) if len(p) > 4 else p
    if len(hv) <= MAX_PART_VERTICES:
        return hv
    keep = [int(np.argmax(np.linalg.norm(hv - hv.mean(0), axis=1)))]
    d = np.linalg.norm(hv - hv[keep[0]], axis=1)
    while len(keep) < MAX_PART_VERTICES:
        i = int(np.argmax(d))
        keep.append(i)
        d = np.minimum(d, np.linalg.norm(hv - hv[i], axis=1))
    return hv[keep]


def load_mesh(path: str | os.PathLike, scale: float = 1.0, *, max_extent: float | None = None):
    """Read a mesh file as one ``trimesh.Trimesh`` in metres (scenes are concatenated).

    The file is checked before it is read (``io.check_input_size``, the face count of its header:
    ``io.check_mesh_faces``) and after (the face count, finite vertices, its size against the hand:
    ``io.check_extent``, whose message names the ``--scale`` that fits a file in mm or cm).

    Args:
      path: ``.obj``, ``.stl``, ``.ply`` (with faces), ``.off`` or ``.glb``.
      scale: coordinate factor (1e-3 for a file in mm).
      max_extent: the largest accepted bounding-box side after scaling (m); default
        ``io.MAX_EXTENT_M``, what the hand can hold.

    Returns:
      The mesh, scaled.

    Raises:
      ValueError: unreadable files, files without faces, too large (bytes or faces), non-finite
        vertices, an object larger than ``max_extent`` (a file in mm read as metres), with the path.

    Example:
      >>> import os, tempfile, trimesh
      >>> with tempfile.TemporaryDirectory() as d:
      ...     _ = trimesh.creation.box((40, 60, 20)).export(os.path.join(d, "b.stl"))  # mm
      ...     m = load_mesh(os.path.join(d, "b.stl"), scale=1e-3)
      >>> m.extents.round(3).tolist()
      [0.04, 0.06, 0.02]
      >>> with tempfile.TemporaryDirectory() as d:  # the same file read as metres: 60 m across
      ...     _ = trimesh.creation.box((40, 60, 20)).export(os.path.join(d, "b.stl"))
      ...     load_mesh(os.path.join(d, "b.stl"))
      Traceback (most recent call last):
      ...
      ValueError: ...b.stl: the object is 60 m across, more than the hand can hold (0.3 m); ... --scale 0.001 would make it 0.06 m)
    """
    import trimesh

    from scoopjax import io

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such mesh file")
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be positive, got {scale}")
    io.check_input_size(p, "mesh")  # from its size, before it is read
    n_head = io.header_face_count(p)
    if n_head == 0:
        raise ValueError(f"{p}: has no faces; physics needs a mesh (a point cloud cannot be simulated)")
    if n_head is not None:
        io.check_mesh_faces(n_head, p)
    try:
        geom = trimesh.load(p, process=False)
    except Exception as e:  # noqa: BLE001 - reader errors
        raise ValueError(f"{p}: not a readable mesh ({type(e).__name__}: {e})") from None
    if isinstance(geom, trimesh.Scene):
        geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
    if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
        raise ValueError(f"{p}: has no faces; physics needs a mesh (a point cloud cannot be simulated)")
    io.check_mesh_faces(len(geom.faces), p)  # formats whose header does not say (GLB, ASCII STL)
    v = np.asarray(geom.vertices, np.float64) * scale
    if not np.isfinite(v).all():
        bad = int((~np.isfinite(v)).any(axis=1).sum())
        raise ValueError(f"{p}: {bad} of {len(v)} vertices are not finite (inf or NaN); fix or re-export the mesh")
    io.check_extent(v, p, io.MAX_EXTENT_M if max_extent is None else max_extent)
    return trimesh.Trimesh(v, geom.faces, process=True)


def scene_from_mesh(mesh: Any, *, mass: float | None = None, density: float | None = None,
                    plane_normal: Any = (0.0, 0.0, 1.0), name: str = "mesh",
                    **parts_kw: Any) -> tuple[SimScene, np.ndarray]:
    """A :class:`SimScene` of a mesh resting on the table, and the motion from the file's frame.

    Args:
      mesh: a ``trimesh.Trimesh`` in the file's frame (m), e.g. from :func:`load_mesh`.
      mass: object mass (kg); or
      density: (kg/m³) times the mesh's volume (its convex parts' when it is not watertight);
        neither: :data:`DEFAULT_DENSITY`.
      plane_normal: (3,) the sliding-plane normal of the plan, in the file's frame.
      name: a label.
      **parts_kw: forwarded to :func:`convex_parts` (``threshold``, ``max_parts``, ``cache``).

    Returns:
      ``(scene, T_sim_file)``: the scene (table z = 0, object frame = the file's frame placed by
      ``T_sim_file``) and the (4, 4) rigid motion from the file's frame to the simulator's world.

    Raises:
      ValueError: both mass and density, a non-positive one, or a failed decomposition.

    Example:
      >>> import trimesh
      >>> box = trimesh.creation.box((0.04, 0.06, 0.02))
      >>> sc, T = scene_from_mesh(box, density=1000.0, plane_normal=[0, 1, 0], cache=False)  # y up
      >>> round(sc.mass, 4), abs(round(float(sc.world_vertices()[:, 2].min()), 6)), T[:3, :3].round(6)[2].tolist()
      (0.048, 0.0, [0.0, 1.0, 0.0])
    """
    import trimesh

    if mass is not None and density is not None:
        raise ValueError("give a mass or a density, not both")
    for label, v in (("mass", mass), ("density", density)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"{label} must be positive, got {v}")
    parts = convex_parts(mesh, **parts_kw)
    if mass is None:
        vol = abs(float(mesh.volume)) if mesh.is_watertight else sum(trimesh.Trimesh(p).convex_hull.volume for p in parts)
        mass = (DEFAULT_DENSITY if density is None else density) * vol
    R = rotation_to_z(plane_normal)
    allv = np.concatenate(parts) @ R.T
    T = np.eye(4)
    T[:3, :3] = R
    T[2, 3] = -float(allv[:, 2].min())
    sc = SimScene(tuple(parts), float(mass), T[:3, 3].copy(), quat_wxyz(R), name=name)
    return sc, T


def transform_plan(plan: Mapping[str, Any], T: Any) -> dict[str, Any]:
    """A plan JSON dict moved by the rigid motion ``T`` (poses, normal, centre and contacts).

    Args:
      plan: ``Plan.to_dict()`` output (or any dict with ``T_world_hand`` and ``plane_normal``).
      T: (4, 4) rigid motion, e.g. ``T_sim_file`` of :func:`scene_from_mesh`.

    Returns:
      A new dict; ``x`` is unchanged (it is relative to the plane).

    Example:
      >>> T = np.eye(4); T[2, 3] = 0.5
      >>> transform_plan({"T_world_hand": np.eye(4).tolist(), "plane_normal": [0, 0, 1]}, T)["T_world_hand"][2][3]
      0.5
    """
    T = np.asarray(T, np.float64)
    R = T[:3, :3]
    out = dict(plan)
    out["T_world_hand"] = (T @ np.asarray(plan["T_world_hand"], np.float64)).tolist()
    out["plane_normal"] = (R @ np.asarray(plan["plane_normal"], np.float64)).tolist()
    for key in ("object_center_m",):
        if key in plan:
            out[key] = (R @ np.asarray(plan[key], np.float64) + T[:3, 3]).tolist()
    if plan.get("contact_points_m"):
        out["contact_points_m"] = (np.asarray(plan["contact_points_m"], np.float64) @ R.T + T[:3, 3]).tolist()
    return out
