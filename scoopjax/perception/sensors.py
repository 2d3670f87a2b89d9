"""Inputs a robot has: depth images, pinhole intrinsics, RGB and camera poses, to clouds.

Host-side NumPy readers that turn what an RGB-D camera gives into the organised (H, W, 3) cloud
``scoopjax.perception.segment.segment`` takes:

* :func:`load_depth`: a 16-bit PNG (``depth_scale`` units per metre, 1000 for millimetres) or a
  ``.npy`` (float: metres; integer: units / ``depth_scale``), 0 / NaN / inf = no return;
* :func:`load_intrinsics`: fx fy cx cy from a JSON or YAML file: plain keys (``fx fy cx cy``,
  also ``x_offset`` / ``y_offset``), a ``K`` (3 × 3 or 9 numbers, ROS ``CameraInfo``) or ``P``
  (3 × 4 or 12), or the ``camera_matrix: {data: [...]}`` of a ROS calibration YAML; an optional
  ``depth_scale`` key is returned too;
* :func:`load_pose`: a 4 × 4 camera-to-world transform in JSON (a list of rows, or under ``T``);
* :func:`depth_to_points`: back-projection, x = (u − cx) z / fx, y = (v − cy) z / fy, in the
  camera's optical frame (x right, y down, z forward), then into the world by the pose;
* :func:`load_capture`: all of it at once, a :class:`Capture`;
* :func:`load_organised`: a ``.npy`` cloud; :func:`crop`: a world box around the workspace.

ROS 1 and ROS 2 bags are read by ``scoopjax.perception.rosbag``.

Every error is one ``ValueError`` line naming the input and the fix. Files are size-checked
before they are read (``scoopjax.io.check_input_size``).

Frames and units: pixels for intrinsics; metres for depth and points; the world frame is the
pose's (the camera frame without a pose).

Example:
  >>> import numpy as np
  >>> K = Intrinsics(fx=500.0, fy=500.0, cx=1.5, cy=1.0, width=4, height=3)
  >>> P = depth_to_points(np.full((3, 4), 2.0), K)
  >>> P.shape, P[1, 1].tolist()  # pixel (u=1, v=1): half a pixel left of cx, on the row of cy
  ((3, 4, 3), [-0.002, 0.0, 2.0])
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Capture", "Intrinsics", "crop", "depth_to_points", "load_capture", "load_depth", "load_intrinsics", "load_organised",
           "load_pose", "load_rgb"]


@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a depth image (pixels); distortion is assumed already removed.

    Example:
      >>> Intrinsics(600.0, 600.0, 319.5, 239.5).K.tolist()[0]
      [600.0, 0.0, 319.5]
    """

    fx: float
    """Focal length along u (pixels)."""
    fy: float
    """Focal length along v (pixels)."""
    cx: float
    """Principal point u (pixels; u = 0 is the centre of the first column)."""
    cy: float
    """Principal point v (pixels)."""
    width: int | None = None
    """Image width the intrinsics are for (pixels), if the file says."""
    height: int | None = None
    """Image height (pixels), if the file says."""

    @property
    def K(self) -> np.ndarray:
        """(3, 3) camera matrix.

        Example:
          >>> Intrinsics(1.0, 2.0, 3.0, 4.0).K[1].tolist()
          [0.0, 2.0, 4.0]
        """
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclasses.dataclass(frozen=True, eq=False)
class Capture:
    """One RGB-D frame made ready for segmentation.

    Example:
      >>> import numpy as np
      >>> c = Capture(np.zeros((2, 2, 3)), np.zeros(3), np.ones((2, 2)), Intrinsics(1.0, 1.0, 0.5, 0.5))
      >>> c.shape, c.rgb is None
      ((2, 2), True)
    """

    points: np.ndarray
    """(H, W, 3) organised cloud in the world frame (m), NaN where the depth has no return."""
    viewpoint: np.ndarray
    """(3,) camera centre in the world frame (m)."""
    depth: np.ndarray
    """(H, W) depth along the optical axis (m), NaN where no return."""
    intrinsics: Intrinsics
    """The pinhole intrinsics used."""
    rgb: np.ndarray | None = None
    """Optional (H, W, 3) uint8 colour image of the same pixels."""
    T_world_camera: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    """(4, 4) camera (optical frame: x right, y down, z forward) to world."""

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the image.

        Example:
          >>> import numpy as np
          >>> Capture(np.zeros((3, 5, 3)), np.zeros(3), np.ones((3, 5)), Intrinsics(1, 1, 0, 0)).shape
          (3, 5)
        """
        return tuple(self.depth.shape)

    @property
    def axis(self) -> np.ndarray:
        """(3,) optical axis (camera +z) in the world frame.

        Example:
          >>> import numpy as np
          >>> Capture(np.zeros((1, 1, 3)), np.zeros(3), np.ones((1, 1)), Intrinsics(1, 1, 0, 0)).axis.tolist()
          [0.0, 0.0, 1.0]
        """
        return np.asarray(self.T_world_camera, float)[:3, 2]

    def pixel_point(self, u: int, v: int) -> np.ndarray:
        """The world point of pixel (u, v) (column, row), NaN when it has no depth.

        Raises:
          ValueError: the pixel is outside the image.

        Example:
          >>> import numpy as np
          >>> P = np.arange(12.0).reshape(2, 2, 3)
          >>> Capture(P, np.zeros(3), np.ones((2, 2)), Intrinsics(1, 1, 0, 0)).pixel_point(1, 0).tolist()
          [3.0, 4.0, 5.0]
        """
        H, W = self.shape
        if not (0 <= int(u) < W and 0 <= int(v) < H):
            raise ValueError(f"target pixel ({u}, {v}) is outside the {W} x {H} image: give U in [0, {W - 1}], "
                             f"V in [0, {H - 1}]")
        return self.points[int(v), int(u)]


def _check_file(path, kind: str) -> Path:
    p = Path(path)
    from scoopjax import io

    io.check_input_size(p, kind)
    if p.is_dir():
        raise ValueError(f"{p}: is a folder; give the file")
    return p


def load_depth(path, depth_scale: float | None = None) -> np.ndarray:
    """(H, W) depth in metres from a 16-bit PNG or a ``.npy``; NaN where there is no return.

    Args:
      path: ``.png`` (8/16-bit grey, values in units of 1 / ``depth_scale`` m) or ``.npy`` ((H, W);
        float values are metres unless ``depth_scale`` is given, integer ones need it).
      depth_scale: units per metre (1000: millimetres; 10000: 0.1 mm); default 1000 for a PNG.

    Returns:
      (H, W) float64 metres; 0, negative, NaN and inf become NaN.

    Raises:
      ValueError: unreadable file, not a single-channel image, a bad scale, or no valid pixel.

    Example:
      >>> import numpy as np, tempfile, os
      >>> with tempfile.TemporaryDirectory() as d:
      ...     np.save(os.path.join(d, "d.npy"), np.array([[1000, 0], [1500, 2000]], np.uint16))
      ...     load_depth(os.path.join(d, "d.npy"), 1000).tolist()
      [[1.0, nan], [1.5, 2.0]]
    """
    p = _check_file(path, "image")
    if depth_scale is not None and not (np.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"--depth-scale must be a positive number of depth units per metre (1000 for millimetres), "
                         f"got {depth_scale}")
    suf = p.suffix.lower()
    try:
        if suf == ".npy":
            D = np.load(p, allow_pickle=False)
        elif suf in (".png", ".tif", ".tiff"):
            from PIL import Image

            with Image.open(p) as im:
                D = np.array(im)
        else:
            raise ValueError(f"{p}: unsupported depth file {suf or '(no suffix)'!r}; give a 16-bit .png or a .npy")
    except ValueError:
        raise
    except Exception as e:  # PIL's and numpy's parse errors
        raise ValueError(f"{p}: not a readable depth image ({type(e).__name__}: {e})") from None
    D = np.asarray(D)
    if D.ndim == 3 and D.shape[-1] == 1:
        D = D[..., 0]
    if D.ndim != 2:
        raise ValueError(f"{p}: a depth image must be one channel (H, W), got shape {D.shape} "
                         "(an RGB file? give the depth image; the colour goes to --rgb)")
    if np.issubdtype(D.dtype, np.integer) or D.dtype == bool:
        if depth_scale is None:
            if suf == ".npy":
                raise ValueError(f"{p}: integer depth needs --depth-scale (units per metre, 1000 for millimetres)")
            depth_scale = 1000.0
        Z = D.astype(np.float64) / float(depth_scale)
    else:
        Z = D.astype(np.float64) / (1.0 if depth_scale is None else float(depth_scale))
    Z = np.where(np.isfinite(Z) & (Z > 0), Z, np.nan)
    if not np.isfinite(Z).any():
        raise ValueError(f"{p}: the depth image has no valid pixel (all 0, NaN or negative)")
    return Z


def _as_float(v, name, p) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{p}: intrinsics field {name} must be a number, got {v!r}") from None
    if not np.isfinite(f):
        raise ValueError(f"{p}: intrinsics field {name} must be finite, got {v!r}")
    return f


def _matrix(v) -> np.ndarray:
    if isinstance(v, dict):
        v = v.get("data", v.get("k", v.get("K")))
    return np.asarray(v, dtype=float).reshape(-1)


def load_intrinsics(path) -> tuple[Intrinsics, float | None]:
    """Pinhole intrinsics (and an optional depth scale) from a JSON or YAML file.

    Accepted layouts (keys case-insensitive, searched at the top level and under ``intrinsics`` /
    ``camera_info`` / ``depth``): ``fx fy cx cy`` (also ``x_offset y_offset`` for cx cy, ``ppx
    ppy`` as librealsense names them), ``K`` / ``k`` / ``camera_matrix`` / ``intrinsic_matrix``
    (3 × 3 or 9 numbers, or ``{data: [...]}``), or ``P`` / ``projection_matrix`` (3 × 4 or 12);
    ``width`` / ``height`` (or ``img_width`` / ``img_height``, ``image_width`` / ``image_height``)
    and ``depth_scale`` (units per metre) when present.

    Args:
      path: ``.json``, ``.yaml`` or ``.yml`` file.

    Returns:
      ``(Intrinsics, depth_scale or None)``.

    Raises:
      ValueError: unreadable file, missing or non-positive focal lengths, one line naming the file.

    Example:
      >>> import json, tempfile, os
      >>> with tempfile.TemporaryDirectory() as d:
      ...     f = os.path.join(d, "info.json")
      ...     _ = open(f, "w").write(json.dumps({"K": [615, 0, 320, 0, 615, 240, 0, 0, 1], "width": 640}))
      ...     load_intrinsics(f)
      (Intrinsics(fx=615.0, fy=615.0, cx=320.0, cy=240.0, width=640, height=None), None)
    """
    p = _check_file(path, "plan")
    suf = p.suffix.lower()
    try:
        text = p.read_text()
        if suf in (".yaml", ".yml"):
            try:
                import yaml
            except ImportError:
                raise ValueError(f"{p}: reading YAML needs PyYAML (pip install pyyaml, or scoopjax[ros]); "
                                 "or give the intrinsics as JSON") from None
            data = yaml.safe_load(text)
        elif suf == ".json":
            data = json.loads(text)
        else:
            raise ValueError(f"{p}: unsupported intrinsics file {suf or '(no suffix)'!r}; give .json or .yaml")
    except ValueError:
        raise
    except Exception as e:
        raise ValueError(f"{p}: not readable intrinsics ({type(e).__name__}: {e})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{p}: intrinsics must be a mapping with fx fy cx cy or K, got {type(data).__name__}")
    flat: dict[str, Any] = {}
    for scope in (data, data.get("intrinsics"), data.get("camera_info"), data.get("depth")):
        if isinstance(scope, dict):
            for k, v in scope.items():
                flat.setdefault(str(k).lower(), v)
    names = {"cx": ("cx", "x_offset", "ppx"), "cy": ("cy", "y_offset", "ppy")}
    fx = flat.get("fx")
    fy = flat.get("fy")
    cx = next((flat[k] for k in names["cx"] if k in flat), None)
    cy = next((flat[k] for k in names["cy"] if k in flat), None)
    if fx is None or fy is None or cx is None or cy is None:
        M = None
        for key in ("k", "camera_matrix", "intrinsic_matrix", "p", "projection_matrix"):
            if key in flat:
                try:
                    M = _matrix(flat[key])
                except (TypeError, ValueError):
                    raise ValueError(f"{p}: intrinsics field {key} must be 9 (K) or 12 (P) numbers") from None
                if M.size not in (9, 12):
                    raise ValueError(f"{p}: intrinsics field {key} has {M.size} numbers; K needs 9, P 12")
                break
        if M is None:
            raise ValueError(f"{p}: no intrinsics found: give fx fy cx cy (pixels), or a K / P matrix "
                             "(ROS CameraInfo fields)")
        cols = 3 if M.size == 9 else 4
        fx, fy, cx, cy = M[0], M[cols + 1], M[2], M[cols + 2]
    fx, fy = _as_float(fx, "fx", p), _as_float(fy, "fy", p)
    cx, cy = _as_float(cx, "cx", p), _as_float(cy, "cy", p)
    if fx <= 0 or fy <= 0:
        raise ValueError(f"{p}: focal lengths must be positive pixels, got fx={fx:g}, fy={fy:g}")
    w = next((flat[k] for k in ("width", "img_width", "image_width") if k in flat), None)
    h = next((flat[k] for k in ("height", "img_height", "image_height") if k in flat), None)
    scale = flat.get("depth_scale")
    scale = None if scale is None else _as_float(scale, "depth_scale", p)
    if scale is not None and scale <= 0:
        raise ValueError(f"{p}: depth_scale must be positive depth units per metre, got {scale:g}")
    return Intrinsics(fx, fy, cx, cy, None if w is None else int(w), None if h is None else int(h)), scale


def load_pose(path) -> np.ndarray:
    """(4, 4) camera-to-world transform from JSON (a list of 4 rows, 16 numbers, or under ``T`` /
    ``T_world_camera`` / ``pose``); the camera frame is the optical one (x right, y down, z forward).

    Raises:
      ValueError: not 16 finite numbers, a last row other than 0 0 0 1, or a rotation that is not
        orthonormal with determinant +1 (within 1e-3).

    Example:
      >>> import json, tempfile, os
      >>> with tempfile.TemporaryDirectory() as d:
      ...     f = os.path.join(d, "T.json")
      ...     _ = open(f, "w").write(json.dumps({"T": [[1, 0, 0, 0.1], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]]}))
      ...     load_pose(f)[:3, 3].tolist()
      [0.1, 0.0, 1.0]
    """
    p = _check_file(path, "plan")
    try:
        data = json.loads(p.read_text())
    except Exception as e:
        raise ValueError(f"{p}: not a readable camera pose JSON ({type(e).__name__}: {e})") from None
    if isinstance(data, dict):
        data = next((data[k] for k in ("T_world_camera", "T", "pose", "matrix") if k in data), None)
    try:
        T = np.asarray(data, dtype=float).reshape(4, 4)
    except (TypeError, ValueError):
        raise ValueError(f"{p}: a camera pose must be a 4 x 4 matrix (16 numbers, camera to world)") from None
    R = T[:3, :3]
    if not np.all(np.isfinite(T)) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise ValueError(f"{p}: a camera pose must be finite with last row 0 0 0 1")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-3) or np.linalg.det(R) < 0:
        raise ValueError(f"{p}: the camera pose's rotation is not a rotation (orthonormal, det +1 within 1e-3); "
                         "give camera-to-world, metres")
    return T


def load_rgb(path, shape: tuple[int, int] | None = None) -> np.ndarray:
    """(H, W, 3) uint8 colour image (PNG/JPEG), checked against the depth's (H, W).

    Example:
      >>> import numpy as np, tempfile, os
      >>> from PIL import Image
      >>> with tempfile.TemporaryDirectory() as d:
      ...     Image.fromarray(np.zeros((2, 3, 3), np.uint8)).save(os.path.join(d, "c.png"))
      ...     load_rgb(os.path.join(d, "c.png"), (2, 3)).shape
      (2, 3, 3)
    """
    p = _check_file(path, "image")
    try:
        from PIL import Image

        with Image.open(p) as im:
            C = np.array(im.convert("RGB"))
    except Exception as e:
        raise ValueError(f"{p}: not a readable colour image ({type(e).__name__}: {e})") from None
    if shape is not None and C.shape[:2] != tuple(shape):
        raise ValueError(f"{p}: the colour image is {C.shape[1]} x {C.shape[0]}, the depth {shape[1]} x {shape[0]}: "
                         "give a colour image registered to the depth (same size)")
    return C


def depth_to_points(depth: np.ndarray, intrinsics: Intrinsics, T_world_camera: np.ndarray | None = None) -> np.ndarray:
    """Back-project an (H, W) depth image (m) to an (H, W, 3) cloud, world frame (NaN where no depth).

    Args:
      depth: (H, W) depth along the optical axis (m), NaN = no return.
      intrinsics: the pinhole intrinsics (pixels).
      T_world_camera: optional (4, 4) camera-to-world (default identity: the optical frame).

    Returns:
      (H, W, 3) float64 points (m).

    Example:
      >>> K = Intrinsics(100.0, 100.0, 0.0, 0.0)
      >>> depth_to_points(np.array([[1.0, 2.0]]), K)[0, 1].tolist()
      [0.02, 0.0, 2.0]
    """
    Z = np.asarray(depth, dtype=float)
    H, W = Z.shape
    K = intrinsics
    if K.width is not None and K.height is not None and (K.width, K.height) != (W, H):
        raise ValueError(f"the intrinsics are for {K.width} x {K.height} images, the depth is {W} x {H}: give the "
                         "depth camera's intrinsics at this resolution")
    u = np.arange(W, dtype=float)[None, :]
    v = np.arange(H, dtype=float)[:, None]
    P = np.stack([(u - K.cx) * Z / K.fx, (v - K.cy) * Z / K.fy, Z], axis=-1)
    if T_world_camera is not None:
        T = np.asarray(T_world_camera, dtype=float)
        P = P @ T[:3, :3].T + T[:3, 3]
    return P


def load_capture(depth, intrinsics, *, depth_scale: float | None = None, rgb=None, camera_pose=None) -> Capture:
    """A :class:`Capture` from files (or arrays): depth + intrinsics, optional RGB and pose.

    Args:
      depth: depth file (``.png`` / ``.npy``) or an (H, W) array in metres.
      intrinsics: intrinsics file (JSON / YAML) or an :class:`Intrinsics`.
      depth_scale: depth units per metre (default: the intrinsics file's ``depth_scale``, else
        1000 for a PNG, metres for a float ``.npy``).
      rgb: optional colour file or (H, W, 3) array.
      camera_pose: optional pose file or (4, 4) camera-to-world array.

    Returns:
      The :class:`Capture`.

    Example:
      >>> c = load_capture(np.full((4, 6), 0.8), Intrinsics(300.0, 300.0, 2.5, 1.5))
      >>> c.points.shape, c.viewpoint.tolist()
      ((4, 6, 3), [0.0, 0.0, 0.0])
    """
    if isinstance(intrinsics, Intrinsics):
        K, file_scale = intrinsics, None
    else:
        K, file_scale = load_intrinsics(intrinsics)
    scale = depth_scale if depth_scale is not None else file_scale
    if isinstance(depth, (str, Path)):
        Z = load_depth(depth, scale)
    else:
        Z = np.asarray(depth, dtype=float)
        if Z.ndim != 2:
            raise ValueError(f"depth must be an (H, W) array, got shape {Z.shape}")
        Z = np.where(np.isfinite(Z) & (Z > 0), Z, np.nan)
    T = np.eye(4)
    if camera_pose is not None:
        T = load_pose(camera_pose) if isinstance(camera_pose, (str, Path)) else np.asarray(camera_pose, float)
    C = None
    if rgb is not None:
        C = load_rgb(rgb, Z.shape) if isinstance(rgb, (str, Path)) else np.asarray(rgb)
    P = depth_to_points(Z, K, T)
    return Capture(P, T[:3, 3].copy(), Z, K, C, T)


def load_organised(path) -> np.ndarray:
    """A ``.npy`` cloud: an organised (H, W, 3) array (NaN = no return) or (N, 3) points, metres.

    Raises:
      ValueError: not a numeric (H, W, 3) / (N, 3) array, or infinite values.

    Example:
      >>> import numpy as np, tempfile, os
      >>> with tempfile.TemporaryDirectory() as d:
      ...     np.save(os.path.join(d, "c.npy"), np.zeros((4, 5, 3)))
      ...     load_organised(os.path.join(d, "c.npy")).shape
      (4, 5, 3)
    """
    p = _check_file(path, "cloud")
    try:
        A = np.load(p, allow_pickle=False)
    except Exception as e:
        raise ValueError(f"{p}: not a readable .npy array ({type(e).__name__}: {e})") from None
    if not np.issubdtype(A.dtype, np.number) or A.shape[-1:] != (3,) or A.ndim not in (2, 3):
        raise ValueError(f"{p}: a cloud .npy must be (H, W, 3) organised or (N, 3) points in metres, got shape "
                         f"{A.shape} {A.dtype}")
    A = A.astype(np.float64)
    if np.isinf(A).any():
        raise ValueError(f"{p}: {int(np.isinf(A).any(-1).sum())} points are infinite; mark no-return pixels with NaN")
    return A


def crop(data, box) -> Capture | np.ndarray:
    """Keep only points inside a world box; the rest become NaN (organised) or are dropped ((N, 3)).

    Args:
      data: a :class:`Capture`, an (H, W, 3) or an (N, 3) array (m).
      box: (xmin, xmax, ymin, ymax, zmin, zmax) in the world frame (m).

    Returns:
      The same kind of input, cropped.

    Raises:
      ValueError: a box with a min above its max, or nothing left inside it.

    Example:
      >>> P = np.array([[0.0, 0, 0], [1.0, 0, 0]])
      >>> crop(P, (-0.5, 0.5, -1, 1, -1, 1)).tolist()
      [[0.0, 0.0, 0.0]]
    """
    b = np.asarray(box, dtype=float).reshape(3, 2)
    if not np.all(np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise ValueError(f"--workspace {' '.join(f'{v:g}' for v in b.ravel())}: give XMIN XMAX YMIN YMAX ZMIN ZMAX "
                         "with each min below its max (m, world frame)")
    P = data.points if isinstance(data, Capture) else np.asarray(data, dtype=float)
    with np.errstate(invalid="ignore"):
        inside = np.all((P >= b[:, 0]) & (P <= b[:, 1]), axis=-1)
    if not inside.any():
        raise ValueError(f"--workspace {' '.join(f'{v:g}' for v in b.ravel())}: no point of the scene lies inside it "
                         "(m, world frame; with no --camera-pose the world is the camera frame, z forward)")
    if P.ndim == 2:
        return P[inside]
    Q = np.where(inside[..., None], P, np.nan)
    if isinstance(data, Capture):
        return dataclasses.replace(data, points=Q, depth=np.where(inside, data.depth, np.nan))
    return Q
