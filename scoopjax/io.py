"""Files (host-side): reading point clouds and meshes, writing JSON atomically.

Clouds: ``.ply`` (vertices; a PLY with faces is treated as a mesh), ``.pcd`` (ASCII or binary,
x y z fields), ``.xyz`` / ``.txt`` / ``.csv`` (first three columns), ``.npy`` ((M, 3)). Meshes:
``.obj``, ``.stl``, ``.ply`` with faces, sampled uniformly on the surface. Values are taken as
metres; ``scale`` converts (e.g. 1e-3 for a file in millimetres).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz", ".txt", ".csv", ".npy")
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")


def _read_pcd(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    head_end = raw.find(b"DATA")
    if head_end < 0:
        raise ValueError(f"{path}: not a PCD file (no DATA line)")
    line_end = raw.find(b"\n", head_end)
    header = raw[:line_end].decode("ascii", "replace").splitlines()
    meta: dict[str, list[str]] = {}
    for line in header:
        parts = line.strip().split()
        if parts and not parts[0].startswith("#"):
            meta[parts[0].upper()] = parts[1:]
    fields = meta.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(fields):
        raise ValueError(f"{path}: PCD has no x y z fields (fields: {fields})")
    mode = meta["DATA"][0].lower()
    n = int(meta.get("POINTS", meta.get("WIDTH", ["0"]))[0])
    body = raw[line_end + 1 :]
    if mode == "ascii":
        arr = np.loadtxt(body.decode().splitlines(), ndmin=2)
    elif mode == "binary":
        sizes = [int(s) for s in meta["SIZE"]]
        types = meta["TYPE"]
        counts = [int(c) for c in meta.get("COUNT", ["1"] * len(fields))]
        kind = {("F", 4): "f4", ("F", 8): "f8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4",
                ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4"}
        dt = np.dtype([(f, "<" + kind[(t, s)], (c,)) if c > 1 else (f, "<" + kind[(t, s)])
                       for f, t, s, c in zip(fields, types, sizes, counts)])
        rec = np.frombuffer(body[: n * dt.itemsize], dtype=dt, count=n)
        return np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)
    else:
        raise ValueError(f"{path}: PCD DATA {mode!r} is not supported (use ascii or binary)")
    idx = [fields.index(c) for c in "xyz"]
    return arr[:, idx].astype(np.float64)


def load_points(path: str | os.PathLike, *, n_samples: int = 4096, scale: float = 1.0, seed: int = 0) -> np.ndarray:
    """Read an object cloud, or sample a mesh's surface, as (M, 3) float64 points.

    Args:
      path: a cloud or mesh file (see the module docstring for formats).
      n_samples: points sampled on a mesh's surface.
      scale: factor applied to the coordinates (1e-3 for a file in mm).
      seed: seed of the surface sampling (meshes only).

    Returns:
      (M, 3) float64 points in the file's frame, multiplied by ``scale`` (metres when the file is
      in metres); M = ``n_samples`` for a mesh.

    Raises:
      ValueError: unreadable, empty or unsupported files, with the path in the message.

    Example:
      >>> import os, tempfile, numpy as np
      >>> tmp = tempfile.TemporaryDirectory()
      >>> path = os.path.join(tmp.name, "cube.xyz")
      >>> np.savetxt(path, [[0, 0, 0], [30, 0, 0], [0, 30, 10]])  # millimetres
      >>> load_points(path, scale=1e-3).tolist()
      [[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.0, 0.03, 0.01]]
      >>> load_points(path[:-4] + ".doc")
      Traceback (most recent call last):
      ...
      ValueError: ...cube.doc: no such file
      >>> tmp.cleanup()
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such file")
    suf = p.suffix.lower()
    try:
        if suf == ".npy":
            pts = np.load(p, allow_pickle=False)
        elif suf == ".pcd":
            pts = _read_pcd(p)
        elif suf in (".xyz", ".txt", ".csv"):
            pts = np.loadtxt(p, delimiter="," if suf == ".csv" else None, ndmin=2)[:, :3]
        elif suf in MESH_SUFFIXES:
            import trimesh

            geom = trimesh.load(p, process=False)
            if isinstance(geom, trimesh.Scene):
                geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
            if isinstance(geom, trimesh.Trimesh) and len(geom.faces) > 0:
                pts, _ = trimesh.sample.sample_surface(geom, n_samples, seed=seed)
            else:
                pts = np.asarray(geom.vertices)
        else:
            raise ValueError(
                f"{p}: unsupported file type {suf!r}; use one of {sorted(set(CLOUD_SUFFIXES + MESH_SUFFIXES))}"
            )
    except ValueError:
        raise
    except Exception as e:  # parse errors of the underlying readers
        raise ValueError(f"{p}: could not read ({type(e).__name__}: {e})") from None
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"{p}: expected (M, 3) points, got shape {pts.shape}")
    return pts * scale


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` atomically (temporary file in the same folder, rename).

    Readers never see a half-written file; missing parent folders are created.

    Args:
      path: the file to write (replaced if it exists).
      data: anything ``json.dump`` accepts (convert arrays with ``.tolist()`` first).

    Example:
      >>> import json, os, tempfile
      >>> tmp = tempfile.TemporaryDirectory()
      >>> path = Path(tmp.name) / "out" / "plan.json"
      >>> write_json(path, {"fitness": 0.5, "x": [0.1, 0.2]})
      >>> json.loads(path.read_text())["fitness"], os.listdir(path.parent)  # no temporary left
      (0.5, ['plan.json'])
      >>> tmp.cleanup()
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=p.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=2)
            f.write("\n")
        os.replace(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
