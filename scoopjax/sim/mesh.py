"""A user's mesh in physics: convex decomposition (CoACD, cached) and a :class:`SimScene` on a table.

MuJoCo collides convex shapes only, so a mesh is split into convex parts by CoACD (Wei et al.,
*Approximate convex decomposition for 3D meshes with collision-aware concavity and tree search*,
SIGGRAPH 2022; ``pip install "scoopjax[mesh]"``). The parts are cached per mesh content, scale and
settings in ``scoopjax.cache.coacd_dir()`` (``$SCOOPJAX_CACHE_DIR/coacd`` when that variable names
a folder), so a mesh is decomposed once; a decomposition takes ~5–60 s.

Frames: the plan was made in the mesh file's frame with some sliding-plane normal n. The simulator
needs gravity along −z, so :func:`scene_from_mesh` returns the scene together with ``T_sim_file``,
the rigid motion that turns n into +z and puts the mesh's lowest point (along n) on the table
z = 0; :func:`transform_plan` moves a plan by it. Host-side NumPy, SI units.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from scoopjax.sim.scene import SimScene

DEFAULT_DENSITY = 500.0
"""Density (kg/m³) used when neither a mass nor a density is given (a light household object;
the command line says when it uses it)."""
MAX_PART_VERTICES = 64
"""Vertex limit of each convex part (MJX collides hulls of ≤ 100 vertices)."""


def _cache_root() -> Path:
    from scoopjax import cache

    return cache.coacd_dir()  # the one home of the cache locations (inside $SCOOPJAX_CACHE_DIR when set)


def rotation_to_z(n: Any) -> np.ndarray:
    """(3, 3) the smallest rotation taking the unit vector ``n`` to +z (Rodrigues).

    Args:
      n: (3,) direction (normalised here).

    Returns:
      (3, 3) float64 rotation R with R @ n = (0, 0, 1).

    Example:
      >>> (rotation_to_z([0, 1, 0]) @ [0, 1, 0]).round(12).tolist()
      [0.0, 0.0, 1.0]
    """
    a = np.asarray(n, np.float64)
    a = a / np.linalg.norm(a)
    z = np.array([0.0, 0.0, 1.0])
    c = float(a @ z)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half a turn about x
    v = np.cross(a, z)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def convex_parts(mesh: Any, *, threshold: float = 0.05, max_parts: int = 16, cache: bool = True) -> list[np.ndarray]:
    """Convex parts of a mesh by CoACD, cached per mesh content and settings.

    Args:
      mesh: a ``trimesh.Trimesh`` (m, any frame).
      threshold: CoACD's concavity threshold (smaller: more, tighter parts).
      max_parts: most parts (merged down to this).
      cache: read and write the decomposition cache.

    Returns:
      List of (V_i, 3) float64 vertex arrays in the mesh's frame (m), V_i ≤ ``MAX_PART_VERTICES``.

    Raises:
      ValueError: CoACD is not installed (the message gives the install line) or fails.

    Example:
      >>> import trimesh
      >>> parts = convex_parts(trimesh.creation.box((0.04, 0.06, 0.02)), cache=False)  # a convex mesh: one part
      >>> len(parts), parts[0].max(0).round(3).tolist()
      (1, [0.02, 0.03, 0.01])
    """
    import trimesh

    v = np.asarray(mesh.vertices, np.float64)
    f = np.asarray(mesh.faces, np.int64)
    h = hashlib.sha256(v.tobytes() + f.tobytes() + repr((threshold, max_parts, MAX_PART_VERTICES)).encode())
    path = _cache_root() / f"{h.hexdigest()[:32]}.npz"
    if cache and path.exists():
        try:
            with np.load(path) as z:
                return [z[k] for k in sorted(z.files, key=lambda s: int(s[1:]))]
        except (OSError, ValueError, KeyError):
            pass  # a damaged entry: decompose again
    hull = trimesh.Trimesh(v, f, process=False).convex_hull
    if abs(hull.volume - abs(trimesh.Trimesh(v, f).volume)) <= 1e-3 * hull.volume:
        parts = [np.asarray(hull.vertices, np.float64)]  # already convex
    else:
        try:
            import coacd
        except ImportError:
            raise ValueError('convex decomposition needs CoACD: pip install "scoopjax[mesh]"') from None
        coacd.set_log_level("error")
        try:
            res = coacd.run_coacd(coacd.Mesh(v, f), threshold=threshold, max_convex_hull=max_parts,
                                  max_ch_vertex=MAX_PART_VERTICES, decimate=True, seed=0)
        except Exception as e:  # noqa: BLE001 - CoACD raises RuntimeError on bad meshes
            raise ValueError(f"CoACD could not decompose the mesh ({type(e).__name__}: {e})") from None
        parts = [np.asarray(pv, np.float64) for pv, _ in res if len(pv) >= 4]
    parts = [_limit(p) for p in parts]
    if cache:
        from scoopjax import io

        try:
            with io.atomic_path(path) as tmp, open(tmp, "wb") as fh:
                np.savez(fh, **{f"p{i}": p for i, p in enumerate(parts)})
        except OSError:
            pass  # no cache: decompose again next time
    return parts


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


def load_mesh(path: str | os.PathLike, scale: float = 1.0):
    """Read a mesh file as one ``trimesh.Trimesh`` in metres (scenes are concatenated).

    Args:
      path: ``.obj``, ``.stl``, ``.ply`` (with faces), ``.off`` or ``.glb``.
      scale: coordinate factor (1e-3 for a file in mm).

    Returns:
      The mesh, scaled.

    Raises:
      ValueError: unreadable files and files without faces, with the path.

    Example:
      >>> import os, tempfile, trimesh
      >>> with tempfile.TemporaryDirectory() as d:
      ...     _ = trimesh.creation.box((40, 60, 20)).export(os.path.join(d, "b.stl"))  # mm
      ...     m = load_mesh(os.path.join(d, "b.stl"), scale=1e-3)
      >>> m.extents.round(3).tolist()
      [0.04, 0.06, 0.02]
    """
    import trimesh

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such mesh file")
    try:
        geom = trimesh.load(p, process=False)
    except Exception as e:  # noqa: BLE001 - reader errors
        raise ValueError(f"{p}: not a readable mesh ({type(e).__name__}: {e})") from None
    if isinstance(geom, trimesh.Scene):
        geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
    if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
        raise ValueError(f"{p}: has no faces; physics needs a mesh (a point cloud cannot be simulated)")
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be positive, got {scale}")
    return trimesh.Trimesh(np.asarray(geom.vertices, np.float64) * scale, geom.faces, process=True)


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
    from scoopjax.trajectory import quat_wxyz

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
