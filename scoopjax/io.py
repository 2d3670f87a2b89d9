"""Files (host-side): reading point clouds and meshes, writing JSON atomically.

Clouds: ``.ply`` (vertices; a PLY with faces is treated as a mesh), ``.pcd`` (as Open3D and PCL
write it: ``DATA ascii``, ``binary`` or ``binary_compressed``, x y z fields; rows with NaN, the
invalid pixels of organised clouds, are dropped), ``.xyz`` / ``.txt`` / ``.csv`` (first three
columns, or the columns named x y z in a header line), ``.npy`` ((M, 3)). Meshes: ``.obj``,
``.stl``, ``.ply`` with faces, ``.off``, ``.glb``, sampled uniformly on the surface. Values are
taken as metres; ``scale`` converts (e.g. 1e-3 for a file in millimetres).

Every error is a one-line ``ValueError`` that starts with the file's path and says what is wrong
(and, where it can, what to do); no reader's warning text reaches the user. Files are written
atomically (temporary file, rename) with mode 0644 less the umask, like any ordinary file.

Input limits (:func:`check_input_size`, the one size check of every reader, run on the file's
size before its content is read): a cloud or mesh file at most :data:`MAX_INPUT_MB` ``["cloud"]``
MiB, a plan JSON ``["plan"]``, an image ``["image"]``; a PCD's header (its point count) and its
compressed data's unpacked size are held to the same bound before anything is unpacked; a mesh
at most :data:`MAX_MESH_FACES` faces (counted from the header where the format has one, before
parsing; so no mesh over the limit reaches CoACD). ``SCOOPJAX_MAX_INPUT_MB=N`` and
``SCOOPJAX_MAX_FACES=N`` raise (or lower) them for every kind. Values that are not finite (+inf,
NaN) are refused with their count and first row; only a PCD's NaN rows (the invalid pixels of an
organised cloud) are dropped.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import struct
import tempfile
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from scoopjax.lzf import lzf_decompress

CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz", ".txt", ".csv", ".npy")
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")
SUFFIXES = tuple(sorted(set(CLOUD_SUFFIXES + MESH_SUFFIXES)))
"""Every suffix :func:`load_points` reads."""
MAX_INPUT_MB = {"cloud": 256, "mesh": 256, "plan": 16, "image": 64}
"""Largest input file (MiB) by kind. 256 MiB holds 11 M float64 points or a 5 M-face binary mesh,
far more than an object needs (the planner resamples to 1024 points); a plan JSON is ~10 kB
(~100 kB with ``--top-k`` candidates); a 1920 × 1080 16-bit depth image is 4 MiB.
``$SCOOPJAX_MAX_INPUT_MB`` replaces every limit."""
MAX_MESH_FACES = 1_000_000
"""Most faces of a mesh (``$SCOOPJAX_MAX_FACES`` replaces it): the finest YCB scans
(``google_512k``, 5.1e5 faces) pass; a 10 M-face mesh, which CoACD's manifold preprocessing and
trimesh hold in several GB, is refused with a hint to simplify it."""
ENV_MAX_MB = "SCOOPJAX_MAX_INPUT_MB"
"""Environment variable that replaces :data:`MAX_INPUT_MB` (MiB, every kind)."""
ENV_MAX_FACES = "SCOOPJAX_MAX_FACES"
"""Environment variable that replaces :data:`MAX_MESH_FACES`."""
MAX_EXTENT_M = 0.3
"""Largest object extent (m) :func:`check_extent` accepts: about twice the scoop's 160 mm; larger
clouds are almost always in the wrong unit (or a whole scene)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Give a finished temporary file ordinary permissions (0644 less the umask) and rename it.

    ``tempfile.mkstemp`` creates files readable by their owner only (0600); a plan, picture or
    trajectory is meant to be read by others (a robot driver running as another user).

    Args:
      tmp: the temporary file, in the same folder as ``path``.
      path: the final name (replaced atomically if it exists).

    Example:
      >>> import os, stat, tempfile
      >>> d = tempfile.TemporaryDirectory()
      >>> fd, tmp = tempfile.mkstemp(dir=d.name); os.close(fd)
      >>> publish(tmp, os.path.join(d.name, "out.txt"))
      >>> stat.S_IMODE(os.stat(os.path.join(d.name, "out.txt")).st_mode) == 0o644 & ~_umask()
      True
      >>> d.cleanup()
    """
    os.chmod(tmp, 0o644 & ~_umask())
    os.replace(tmp, path)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary file beside ``path`` to write; on success it becomes ``path`` atomically.

    The one way scoopjax writes a file: readers never see a half-written one, missing parent
    folders are created, the file gets mode 0644 less the umask (:func:`publish`), and on an
    error the temporary file is removed and ``path`` left as it was.

    Args:
      path: the final name (replaced if it exists).

    Yields:
      The temporary file's path (an empty file, same folder, hidden name ending ``.tmp``).

    Example:
      >>> import os, tempfile
      >>> tmp = tempfile.TemporaryDirectory()
      >>> with atomic_path(Path(tmp.name) / "sub" / "blob.bin") as t:
      ...     _ = t.write_bytes(b"abc")
      >>> os.listdir(Path(tmp.name) / "sub"), (Path(tmp.name) / "sub" / "blob.bin").read_bytes()
      (['blob.bin'], b'abc')
      >>> tmp.cleanup()
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        publish(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _env_number(name: str, default: float) -> float:
    value = os.environ.get(name, "").strip()
    if not value:
        return default
    try:
        v = float(value)
    except ValueError:
        raise ValueError(f"${name}={value!r}: give a positive number") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"${name}={value!r}: give a positive number")
    return v


def max_input_bytes(kind: str = "cloud") -> int:
    """The size limit (bytes) of an input file of ``kind`` (``cloud``, ``mesh``, ``plan``, ``image``).

    ``$SCOOPJAX_MAX_INPUT_MB`` (MiB) replaces :data:`MAX_INPUT_MB` for every kind.

    Example:
      >>> max_input_bytes("plan") == MAX_INPUT_MB["plan"] * 2**20 or bool(os.environ.get(ENV_MAX_MB))
      True
    """
    if kind not in MAX_INPUT_MB:
        raise ValueError(f"unknown input kind {kind!r}; one of {sorted(MAX_INPUT_MB)}")
    return int(_env_number(ENV_MAX_MB, MAX_INPUT_MB[kind]) * 2**20)


def max_mesh_faces() -> int:
    """The face limit of a mesh: :data:`MAX_MESH_FACES`, or ``$SCOOPJAX_MAX_FACES``.

    Example:
      >>> max_mesh_faces() == MAX_MESH_FACES or bool(os.environ.get(ENV_MAX_FACES))
      True
    """
    return int(_env_number(ENV_MAX_FACES, MAX_MESH_FACES))


def _mib(n: float) -> str:
    return f"{n / 2**20:.3g} MiB"


def check_input_size(path: str | os.PathLike, kind: str = "cloud", max_bytes: int | None = None) -> int:
    """Refuse an input file larger than its limit, from its size alone (nothing is read).

    The one size check of every file reader (clouds, meshes, plan JSON, images): call it first.

    Args:
      path: the input file.
      kind: ``cloud``, ``mesh``, ``plan`` or ``image`` (:data:`MAX_INPUT_MB`).
      max_bytes: the limit in bytes (default :func:`max_input_bytes` of ``kind``).

    Returns:
      The file's size in bytes.

    Raises:
      ValueError: no such file, or larger than the limit; one line naming the file, its size, the
        limit and how to raise it.

    Example:
      >>> import tempfile
      >>> with tempfile.NamedTemporaryFile(suffix=".json") as f:
      ...     _ = f.write(b"x" * 2048); f.flush()
      ...     check_input_size(f.name, "plan")
      ...     check_input_size(f.name, "plan", max_bytes=1024)
      Traceback (most recent call last):
      ...
      ValueError: ...json: the plan file is 0.00195 MiB, more than the limit of 0.000977 MiB (...)
    """
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise ValueError(f"{p}: no such file") from None
    except OSError as e:
        raise ValueError(f"{p}: cannot read ({e.strerror or e})") from None
    limit = max_input_bytes(kind) if max_bytes is None else int(max_bytes)
    if size > limit:
        raise ValueError(f"{p}: the {kind} file is {_mib(size)}, more than the limit of {_mib(limit)} "
                         f"(io.MAX_INPUT_MB; if the file is right, raise it with {ENV_MAX_MB}=N)")
    return size


def check_mesh_faces(n_faces: int, path: str | os.PathLike, max_faces: int | None = None) -> None:
    """Refuse a mesh with more faces than :func:`max_mesh_faces` (before CoACD or sampling).

    Args:
      n_faces: the mesh's face count (from its header, or after loading).
      path: the file (for the message).
      max_faces: the limit (default :func:`max_mesh_faces`).

    Raises:
      ValueError: one line with the count, the limit and the fix.

    Example:
      >>> check_mesh_faces(12, "cube.obj")
      >>> check_mesh_faces(2_000_000, "scan.ply", max_faces=1_000_000)
      Traceback (most recent call last):
      ...
      ValueError: scan.ply: the mesh has 2000000 faces, more than the limit of 1000000 (simplify it, e.g. Blender's Decimate or trimesh's simplify_quadric_decimation, or raise SCOOPJAX_MAX_FACES=N)
    """
    limit = max_mesh_faces() if max_faces is None else int(max_faces)
    if n_faces > limit:
        raise ValueError(f"{path}: the mesh has {n_faces} faces, more than the limit of {limit} (simplify it, e.g. "
                         f"Blender's Decimate or trimesh's simplify_quadric_decimation, or raise {ENV_MAX_FACES}=N)")


def header_face_count(path: str | os.PathLike) -> int | None:
    """A mesh file's face count read from its header (binary STL, PLY, OFF) or by counting ``f``
    lines (OBJ) without parsing the mesh; None when the format does not say (GLB, ASCII STL).

    Example:
      >>> import tempfile, trimesh
      >>> with tempfile.TemporaryDirectory() as d:
      ...     [header_face_count(trimesh.creation.box().export(f"{d}/b.{s}") and f"{d}/b.{s}") for s in ("stl", "ply", "off", "obj")]
      [12, 12, 12, 12]
    """
    p = Path(path)
    suf = p.suffix.lower()
    try:
        with open(p, "rb") as f:
            if suf == ".stl":
                head = f.read(84)
                if len(head) == 84 and not head[:5].lower().startswith(b"solid"):
                    return struct.unpack("<I", head[80:84])[0]
                if len(head) == 84:  # "solid" may still start a binary STL: trust the size if it matches
                    n = struct.unpack("<I", head[80:84])[0]
                    if 84 + 50 * n == p.stat().st_size:
                        return n
                return None
            if suf == ".ply":
                head = f.read(65536).split(b"end_header", 1)[0].decode("ascii", "replace")
                m = re.search(r"^\s*element\s+face\s+(\d+)", head, re.MULTILINE)
                return int(m.group(1)) if m else 0
            if suf == ".off":
                lines = [ln.strip() for ln in f.read(65536).decode("ascii", "replace").splitlines()]
                lines = [ln for ln in lines if ln and not ln.startswith("#")]
                if not lines:
                    return None
                first = lines[0][3:].split() if lines[0].upper().startswith("OFF") else []
                counts = first if len(first) >= 2 else (lines[1].split() if len(lines) > 1 else [])
                return int(counts[1]) if len(counts) >= 2 else None
            if suf == ".obj":
                data = f.read()
                return data.count(b"\nf ") + data.count(b"\nf\t") + int(data.startswith((b"f ", b"f\t")))
    except (OSError, ValueError, struct.error):
        return None
    return None


_PCD_KIND = {("F", 4): "f4", ("F", 8): "f8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8",
             ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8"}


def _read_pcd(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    head_end = raw.find(b"\nDATA") + 1 if not raw.startswith(b"DATA") else 0
    if head_end <= 0 and not raw.startswith(b"DATA"):
        raise ValueError(f"{path}: not a PCD file (no DATA line in the header)")
    line_end = raw.find(b"\n", head_end)
    line_end = len(raw) if line_end < 0 else line_end
    header = raw[:line_end].decode("ascii", "replace").splitlines()
    meta: dict[str, list[str]] = {}
    for line in header:
        parts = line.strip().split()
        if parts and not parts[0].startswith("#"):
            meta[parts[0].upper()] = parts[1:]
    fields = meta.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(fields):
        raise ValueError(f"{path}: PCD has no x y z fields (fields: {' '.join(fields) or 'none'})")
    mode = meta["DATA"][0].lower() if meta.get("DATA") else ""
    try:
        n = int(meta.get("POINTS", [None])[0] or int(meta["WIDTH"][0]) * int(meta.get("HEIGHT", ["1"])[0]))
    except (KeyError, ValueError):
        raise ValueError(f"{path}: PCD header lacks a valid POINTS (or WIDTH/HEIGHT) line") from None
    body = raw[line_end + 1 :]
    if n < 0 or n * 3 * 4 > max_input_bytes("cloud"):
        raise ValueError(f"{path}: the PCD header claims {n} points, more than the input limit allows "
                         f"({_mib(max_input_bytes('cloud'))} of x y z; raise it with {ENV_MAX_MB}=N)")
    if mode == "ascii":
        rows = [r.split() for r in body.decode("ascii", "replace").splitlines() if r.strip()]
        idx = [fields.index(c) for c in "xyz"]
        try:
            arr = np.array([[float(r[i]) for i in idx] for r in rows], dtype=np.float64).reshape(-1, 3)
        except (ValueError, IndexError):
            raise ValueError(f"{path}: PCD ascii data has a row that is not {len(fields)} numbers") from None
        return arr
    if mode not in ("binary", "binary_compressed"):
        raise ValueError(f"{path}: PCD DATA {mode or '(missing)'!r} is not supported (ascii, binary, binary_compressed)")
    try:
        sizes = [int(v) for v in meta["SIZE"]]
        types = [t.upper() for t in meta["TYPE"]]
        counts = [int(c) for c in meta.get("COUNT", ["1"] * len(fields))]
    except KeyError as e:
        raise ValueError(f"{path}: PCD header has a bad or missing SIZE/TYPE ({e})") from None
    if not (len(sizes) == len(types) == len(counts) == len(fields)):
        raise ValueError(f"{path}: PCD header's FIELDS, SIZE, TYPE and COUNT differ in length")
    try:
        kinds = ["<" + _PCD_KIND[(t, sz)] for t, sz in zip(types, sizes, strict=True)]
    except KeyError as e:
        raise ValueError(f"{path}: PCD header has a bad or missing SIZE/TYPE ({e})") from None
    cols: dict[str, np.ndarray] = {}
    if mode == "binary":  # row-major records
        dt = np.dtype([(f"f{i}", k, (c,)) if c > 1 else (f"f{i}", k) for i, (k, c) in enumerate(zip(kinds, counts, strict=True))])
        if len(body) < n * dt.itemsize:
            raise ValueError(f"{path}: PCD binary data is truncated ({len(body)} bytes for {n} points of {dt.itemsize})")
        rec = np.frombuffer(body[: n * dt.itemsize], dtype=dt, count=n)
        for c in "xyz":
            cols[c] = rec[f"f{fields.index(c)}"]
    else:  # binary_compressed: two uint32 sizes, then LZF of the field-major (column) layout
        if len(body) < 8:
            raise ValueError(f"{path}: PCD binary_compressed data is truncated")
        csize, usize = struct.unpack("<II", body[:8])
        if usize > max_input_bytes("cloud"):
            raise ValueError(f"{path}: the PCD's compressed data unpacks to {_mib(usize)}, more than the limit of "
                             f"{_mib(max_input_bytes('cloud'))} (raise it with {ENV_MAX_MB}=N)")
        try:
            flat = lzf_decompress(body[8 : 8 + csize], usize)
        except (ValueError, IndexError) as e:
            raise ValueError(f"{path}: PCD binary_compressed data is corrupt ({e})") from None
        off = 0
        for f, k, sz, c in zip(fields, kinds, sizes, counts, strict=True):
            nbytes = n * sz * c
            if f in "xyz" and len(f) == 1:
                cols[f] = np.frombuffer(flat[off : off + nbytes], dtype=k, count=n * c)[::c]
            off += nbytes
        if off > len(flat):
            raise ValueError(f"{path}: PCD binary_compressed data is shorter than its header says")
    return np.stack([cols["x"], cols["y"], cols["z"]], axis=1).astype(np.float64)


def _read_table(path: Path, delimiter: str | None) -> np.ndarray:
    """Rows of numbers, skipping one header line (x y z columns picked by name when it has them)."""
    lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    split = (lambda ln: [t.strip() for t in ln.split(delimiter)]) if delimiter else (lambda ln: ln.split())
    cols = [0, 1, 2]
    if lines:
        head = split(lines[0])
        try:
            [float(t) for t in head[:3]]
        except ValueError:  # a header line
            names = [h.strip().strip('"').lower() for h in head]
            if {"x", "y", "z"} <= set(names):
                cols = [names.index(c) for c in "xyz"]
            lines = lines[1:]
    rows = []
    for i, ln in enumerate(lines):
        t = split(ln)
        try:
            rows.append([float(t[c]) for c in cols])
        except (ValueError, IndexError):
            raise ValueError(f"{path}: line {i + 1} is not three numbers: {ln[:60]!r}") from None
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def _one_line(e: Exception) -> str:
    msg = re.sub(r"\s+", " ", str(e)).strip() or type(e).__name__
    return msg if len(msg) <= 160 else msg[:157] + "..."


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
      ValueError: unreadable, empty, corrupt or unsupported files and folders, in one line that
        starts with the path.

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
      >>> with open(os.path.join(tmp.name, "pts.csv"), "w") as f:
      ...     _ = f.write("id,x,y,z\\n7,0.01,0.02,0.03\\n")
      >>> load_points(os.path.join(tmp.name, "pts.csv")).tolist()  # header: columns by name
      [[0.01, 0.02, 0.03]]
      >>> tmp.cleanup()
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such file")
    if p.is_dir():
        raise ValueError(f"{p}: is a folder, not a cloud or mesh file (the command line plans every file in a folder)")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"{p}: scale must be a positive number, got {scale}")
    suf = p.suffix.lower()
    if suf not in SUFFIXES:
        raise ValueError(f"{p}: unsupported file type {suf or '(no suffix)'!r}; use one of {list(SUFFIXES)}")
    is_mesh = suf in MESH_SUFFIXES
    if check_input_size(p, "mesh" if is_mesh and suf != ".ply" else "cloud") == 0:
        raise ValueError(f"{p}: the file is empty")
    if is_mesh:
        n_faces = header_face_count(p)
        if n_faces is not None:
            check_mesh_faces(n_faces, p)
    try:
        with warnings.catch_warnings():  # readers' warnings (numpy's empty-file one, trimesh's) stay inside
            warnings.simplefilter("ignore")
            pts = _read(p, suf, n_samples, seed)
    except ValueError as e:
        msg = _one_line(e)
        raise ValueError(msg if msg.startswith(str(p)) else f"{p}: not a readable {suf[1:].upper()} file ({msg})") from None
    except Exception as e:  # parse errors of the underlying readers (UnicodeDecodeError, struct.error, ...)
        raise ValueError(f"{p}: not a readable {suf[1:].upper()} file ({type(e).__name__}: {_one_line(e)})") from None
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{p}: expected (M, 3) points, got an array of shape {pts.shape}")
    if suf == ".pcd":
        pts = pts[~np.isnan(pts).any(axis=1)]  # organised clouds mark invalid pixels with NaN
    if len(pts) == 0:
        raise ValueError(f"{p}: holds no points")
    check_finite(pts, p)
    return pts * scale


def check_finite(points: Any, path: str | os.PathLike) -> None:
    """Refuse points with +inf, -inf or NaN coordinates, naming how many and the first row.

    Args:
      points: (M, 3) points.
      path: the file they came from (for the message).

    Raises:
      ValueError: one line: the count of bad rows, which values, the first bad row.

    Example:
      >>> check_finite(np.array([[0.0, 0, 0], [np.inf, 0, 0], [0, np.nan, 1]]), "cloud.xyz")
      Traceback (most recent call last):
      ...
      ValueError: cloud.xyz: 2 of 3 points have non-finite coordinates (1 +inf, 1 nan; the first is row 1: [inf, 0.0, 0.0]); remove those rows from the file
    """
    pts = np.asarray(points, np.float64)
    bad = ~np.isfinite(pts).all(axis=1)
    if not bad.any():
        return
    vals = pts[bad]
    kinds = [(int(np.isposinf(vals).any(axis=1).sum()), "+inf"), (int(np.isneginf(vals).any(axis=1).sum()), "-inf"),
             (int(np.isnan(vals).any(axis=1).sum()), "nan")]
    what = ", ".join(f"{k} {name}" for k, name in kinds if k)
    i = int(np.flatnonzero(bad)[0])
    raise ValueError(f"{path}: {int(bad.sum())} of {len(pts)} points have non-finite coordinates ({what}; the first is "
                     f"row {i}: {pts[i].tolist()}); remove those rows from the file")


def _read(p: Path, suf: str, n_samples: int, seed: int) -> np.ndarray:
    if suf == ".npy":
        return np.load(p, allow_pickle=False)
    if suf == ".pcd":
        return _read_pcd(p)
    if suf in (".xyz", ".txt", ".csv"):
        return _read_table(p, "," if suf == ".csv" else None)
    import trimesh

    geom = trimesh.load(p, process=False)
    if isinstance(geom, trimesh.Scene):
        if not geom.geometry:
            raise ValueError(f"{p}: holds no geometry")
        geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
    if isinstance(geom, trimesh.Trimesh) and len(geom.faces) > 0:
        check_mesh_faces(len(geom.faces), p)  # formats whose header does not count them (GLB, ASCII STL)
        if not np.isfinite(geom.vertices).all():
            check_finite(geom.vertices, p)
        pts, _ = trimesh.sample.sample_surface(geom, n_samples, seed=seed)
        return pts
    return np.asarray(geom.vertices)


def check_extent(points: Any, path: str | os.PathLike, max_extent: float = MAX_EXTENT_M,
                 limit_is: str = "the hand can hold") -> None:
    """Refuse a cloud larger than the hand can hold, naming ``--scale`` (host-side).

    Args:
      points: (M, 3) points after scaling (m).
      path: the file they came from (for the message).
      max_extent: the largest accepted bounding-box side (m).
      limit_is: what the limit is, for the message (``plan`` passes a unit mix-up limit: a real
        object between the hand's size and that gets "no grasp: larger than the hand", exit 3).

    Raises:
      ValueError: the largest side exceeds ``max_extent``; the message gives the ``--scale``
        that would make a file in mm or cm fit.

    Example:
      >>> check_extent(np.array([[0.0, 0, 0], [0.1, 0, 0]]), "mug.ply")  # 10 cm: fine
      >>> check_extent(np.array([[0.0, 0, 0], [1.65, 0, 0]]), "duck.obj")
      Traceback (most recent call last):
      ...
      ValueError: duck.obj: the object is 1.65 m across, more than the hand can hold (0.3 m); if the file is not in metres give --scale (1e-3 for millimetres, 1e-2 for centimetres; here --scale 0.1 would make it 0.165 m)
    """
    pts = np.asarray(points, np.float64)
    ext = float((pts.max(0) - pts.min(0)).max()) if len(pts) else 0.0
    if ext > max_extent:
        raise ValueError(
            f"{path}: the object is {ext:.3g} m across, more than {limit_is} ({max_extent:g} m); if the file "
            f"is not in metres give --scale (1e-3 for millimetres, 1e-2 for centimetres; {scale_hint(ext, min(max_extent, MAX_EXTENT_M))})"
        )


def scale_hint(extent: float, limit: float = MAX_EXTENT_M) -> str:
    """The ``--scale`` (a power of ten) that would bring an object ``extent`` m across within ``limit``
    (m; default the hand's size).

    Example:
      >>> scale_hint(1.65), scale_hint(165.0)
      ('here --scale 0.1 would make it 0.165 m', 'here --scale 0.001 would make it 0.165 m')
    """
    k = 10.0 ** np.ceil(np.log10(float(extent) / float(limit)))
    return f"here --scale {1 / k:g} would make it {float(extent) / k:.3g} m"


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` atomically (temporary file in the same folder, rename).

    Readers never see a half-written file; missing parent folders are created; the file gets
    mode 0644 less the umask (not ``mkstemp``'s 0600).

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
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


def is_loopback(host: str) -> bool:
    """Whether ``host`` reaches this machine only (127.0.0.0/8, ::1, ``localhost``).

    Example:
      >>> [is_loopback(h) for h in ("127.0.0.1", "127.0.0.2", "::1", "localhost", "0.0.0.0", "192.168.1.5")]
      [True, True, True, True, False, False]
    """
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
