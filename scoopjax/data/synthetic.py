"""Synthetic point clouds and RGB-D-like scenes of the paper's objects (host-side numpy).

* ``sample_cloud``: points on an object's surface, all of it or only what a viewpoint sees, with
  Kinect-v2-like depth noise and outliers.
* Scenes (``table_scene``, ``wall_scene``, ``object_scene``, ``box_scene``): the setups of the
  paper's Experiments 1, 2, 3a and 3b as convex bodies with ground-truth labels and candidate
  sliding planes.
* ``render`` / ``render_depth`` / ``backproject``: a pinhole depth camera (640 × 480 by default,
  Kinect v2 depth field of view) and the organised scene cloud with per-pixel labels.

Frames and units: metres. The world frame is the table frame: the table top is z = 0, +z up.
Cameras use the OpenCV convention (x right, y down, z forward); depth is the camera-frame z.

The camera (``scoopjax.data.camera.Camera``: OpenCV axes, Kinect v2 optics) and its ray casting
live in ``scoopjax.data.camera``; the geometry of the bodies, unions of convex parts (half-spaces,
first hits, surface samples), in ``scoopjax.data.convex``. A 640 × 480 scene renders in about
0.1–0.2 s on 2 CPU cores and needs no optional dependency.

Randomness: the first argument is a ``jax.random`` key; host code turns it into a numpy
``Generator`` with ``np.random.default_rng(np.asarray(jax.random.key_data(key)))`` (raw uint32
keys are used as they are), so equal keys give equal clouds.

Example:
  >>> import jax
  >>> from scoopjax.data import synthetic as scene
  >>> spec = scene.table_scene("apple")
  >>> from scoopjax.data.camera import Camera
  >>> cloud = scene.render(jax.random.key(0), spec, camera=Camera.kinect(spec.eye, spec.look_at, 160, 120))
  >>> cloud.points.shape, bool((cloud.labels == scene.Label.TARGET).sum() > 50)
  ((120, 160, 3), True)
"""

from __future__ import annotations

import dataclasses
import enum
import math

import jax
import jax.numpy as jnp
import numpy as np
import trimesh

from scoopjax.data import convex
from scoopjax.data import objects as _objects
from scoopjax.data.camera import Camera, cast_grid

# ----------------------------------------------------------------------------------------------
# Types
# ----------------------------------------------------------------------------------------------


class Label(enum.IntEnum):
    """Ground-truth label of a scene point: what the camera ray hit.

    Example:
      >>> int(Label.TARGET), Label(2).name
      (4, 'WALL')
    """

    NONE = 0
    """No return (the ray hit nothing within range)."""
    TABLE = 1
    WALL = 2
    OTHER = 3
    """Another object (Experiment 3a's cracker box) or the open box of Experiment 3b."""
    TARGET = 4
    """The object to grasp."""


@dataclasses.dataclass(frozen=True)
class DepthNoise:
    """Kinect-v2-like depth noise: σ(z) = ``sigma_1m`` · (z / 1 m)² along the ray, plus outliers.

    Khoshelham & Elberink (2012) and Fankhauser et al. (2015) report axial noise of about
    1.5–2 mm at 1 m that grows with distance; the quadratic law is this module's choice.

    Example:
      >>> DepthNoise(sigma_1m=0.002, outlier_fraction=0.05).outlier_fraction
      0.05
    """

    sigma_1m: float = 0.0018
    """Standard deviation of the depth error at 1 m, metres."""
    outlier_fraction: float = 0.0
    """Fraction of valid pixels whose depth is replaced by a gross error."""
    outlier_range_m: float = 0.2
    """Gross errors are uniform in ±this, metres, along the ray."""

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Depth standard deviation (m) at depth ``z`` (m).

        Example:
          >>> DepthNoise(sigma_1m=0.002).sigma(np.array([1.0, 2.0])).tolist()
          [0.002, 0.008]
        """
        return self.sigma_1m * np.square(z)


@dataclasses.dataclass(frozen=True, eq=False)
class Body:
    """A scene body: convex parts in the world frame with one ground-truth label.

    Example:
      >>> b = table_scene("apple").bodies[0]
      >>> b.name, b.label.name, len(b.parts)
      ('table', 'TABLE', 1)
    """

    name: str
    label: Label
    parts: tuple[trimesh.Trimesh, ...]
    """Convex hulls, world frame, metres."""


@dataclasses.dataclass(frozen=True)
class TruePlane:
    """A ground-truth candidate sliding plane: points x on it satisfy normal · x = offset.

    Example:
      >>> wall = wall_scene("apple").planes[1]
      >>> wall.name, wall.normal, wall.offset, wall.touches
      ('wall', (0.0, -1.0, 0.0), -0.25, True)
    """

    name: str
    label: Label
    normal: tuple[float, float, float]
    """Unit normal (world), pointing out of the surface toward the free side."""
    offset: float
    """normal · x on the plane, metres."""
    touches: bool
    """Whether the target object touches this plane."""


@dataclasses.dataclass(frozen=True, eq=False)
class SceneSpec:
    """A synthetic scene: bodies, the target's pose, ground-truth planes and a default view.

    Example:
      >>> spec = object_scene("candy_tube")
      >>> spec.kind, spec.target, [b.name for b in spec.bodies]
      ('object', 'candy_tube', ['table', 'cracker_box', 'candy_tube'])
    """

    kind: str
    """"table", "wall", "object" or "box"."""
    target: str
    """Object name of the target."""
    T_world_object: np.ndarray
    """(4, 4) pose of the target's own frame in the world frame."""
    bodies: tuple[Body, ...]
    planes: tuple[TruePlane, ...]
    eye: tuple[float, float, float]
    """Default camera position (world, m)."""
    look_at: tuple[float, float, float]
    """Default camera target (world, m): the target object's centre."""

    def camera(self, width: int = 640, height: int = 480) -> Camera:
        """The default Kinect-like camera of this scene at the given resolution.

        Example:
          >>> cam = table_scene("apple").camera(160, 120)
          >>> cam.width, cam.height
          (160, 120)
        """
        return Camera.kinect(self.eye, self.look_at, width, height)


@dataclasses.dataclass(frozen=True, eq=False)
class SceneCloud:
    """A rendered depth frame and its organised, back-projected cloud with ground truth.

    Example:
      >>> import jax
      >>> spec = table_scene("apple")
      >>> c = render(jax.random.key(0), spec, spec.camera(64, 48))
      >>> c.depth.shape, c.points.shape, c.labels.dtype.name
      ((48, 64), (48, 64, 3), 'uint8')
    """

    depth: np.ndarray
    """(H, W) camera-frame depth, metres; NaN where there is no return."""
    points: np.ndarray
    """(H, W, 3) world-frame points, metres; NaN where there is no return."""
    labels: np.ndarray
    """(H, W) uint8 ``Label`` of the surface each pixel's ray hit (before noise)."""
    outlier: np.ndarray
    """(H, W) bool: the pixel's depth is a gross error."""
    camera: Camera

    @property
    def viewpoint(self) -> np.ndarray:
        """(3,) camera position, world frame, metres.

        Example:
          >>> import jax
          >>> spec = table_scene("apple")
          >>> c = render(jax.random.key(0), spec, spec.camera(32, 24))
          >>> bool(np.allclose(c.viewpoint, spec.eye))
          True
        """
        return self.camera.position


# ----------------------------------------------------------------------------------------------
# Host-side helpers
# ----------------------------------------------------------------------------------------------


def _rng(key) -> np.random.Generator:
    """A numpy Generator seeded from a jax.random key (typed or raw uint32)."""
    key = jnp.asarray(key) if not isinstance(key, jax.Array) else key
    data = jax.random.key_data(key) if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else key
    return np.random.default_rng(np.asarray(data, dtype=np.uint32).ravel())


def _resolve(name_or_mesh):
    """(parts or None, mesh, Object or None) for a name, an Object or a trimesh."""
    if isinstance(name_or_mesh, str):
        o = _objects.load(name_or_mesh)
        return o.parts, o.mesh, o
    if isinstance(name_or_mesh, _objects.Object):
        return name_or_mesh.parts, name_or_mesh.mesh, name_or_mesh
    if isinstance(name_or_mesh, trimesh.Trimesh):
        return None, name_or_mesh, None
    raise TypeError(f"expected an object name, an Object or a trimesh.Trimesh, got {type(name_or_mesh).__name__}")


def _pose_matrix(pose, obj) -> np.ndarray:
    """(4, 4) T_world_object from None, a rest-pose name or a (4, 4) array."""
    if pose is None:
        return np.eye(4)
    if isinstance(pose, str):
        if obj is None or pose not in obj.rest_poses:
            known = "" if obj is None else f"; known: {', '.join(obj.rest_poses)}"
            raise ValueError(f"unknown rest pose {pose!r}{known}")
        return np.asarray(obj.rest_poses[pose], dtype=float)
    T = np.asarray(pose, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"pose must be a (4, 4) transform, got shape {T.shape}")
    return T


def _add_noise(rng, pts: np.ndarray, eye: np.ndarray | None, noise: DepthNoise | None) -> np.ndarray:
    """Depth noise along the rays from ``eye`` (or isotropic without an eye) plus outliers."""
    if noise is None:
        return pts
    if eye is None:
        out = pts + rng.normal(0.0, noise.sigma_1m, size=pts.shape)
        bad = rng.random(len(pts)) < noise.outlier_fraction
        out[bad] += rng.uniform(-noise.outlier_range_m, noise.outlier_range_m, size=(int(bad.sum()), 3))
        return out
    ray = pts - eye
    dist = np.linalg.norm(ray, axis=1)
    u = ray / dist[:, None]
    new = dist + rng.normal(size=len(pts)) * noise.sigma(dist)
    bad = rng.random(len(pts)) < noise.outlier_fraction
    new[bad] = dist[bad] + rng.uniform(-noise.outlier_range_m, noise.outlier_range_m, size=int(bad.sum()))
    return eye + u * new[:, None]


# ----------------------------------------------------------------------------------------------
# Public API: clouds of one object
# ----------------------------------------------------------------------------------------------


def sample_cloud(key, name_or_mesh, n: int, pose=None, view=None, noise: DepthNoise | None = None) -> np.ndarray:
    """Points on an object's surface: all of it, or only what a viewpoint sees.

    Full-surface samples are uniform over the boundary of the union of the object's convex parts
    (or over a plain mesh's triangles). With ``view`` each point is kept only when the straight
    ray from the viewpoint reaches it before any other surface (ray casting), so the samples are
    uniform over the visible surface. Noise, when given, is along the ray (``DepthNoise.sigma``
    of the distance) with a view, isotropic with σ = ``sigma_1m`` without.

    Args:
      key: a ``jax.random`` key (converted to a numpy Generator on the host).
      name_or_mesh: an object name (``objects.names()``), an ``objects.Object`` or a closed
        ``trimesh.Trimesh`` in its own frame (metres).
      n: number of points.
      pose: None (the rest pose), the name of a rest pose, or a (4, 4) ``T_world_object``.
      view: None, a (3,) world-frame viewpoint (metres) or a ``Camera`` (its position is used).
      noise: None for exact points, or a ``DepthNoise``.

    Returns:
      (n, 3) float64 points in the world frame, metres.

    Raises:
      ValueError: if ``n`` < 1, the pose is unknown, or the viewpoint sees too little of the object.

    Example:
      >>> import jax
      >>> p = sample_cloud(jax.random.key(0), "apple", 500, view=(0.0, -0.6, 0.5))
      >>> p.shape, bool(p[:, 1].mean() < 0)
      ((500, 3), True)
    """
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    rng = _rng(key)
    parts, mesh, obj = _resolve(name_or_mesh)
    T = _pose_matrix(pose, obj)

    def draw(m):
        if parts is not None:
            return convex.transform(convex.union_surface_samples(rng, parts, m), T)
        p, _ = trimesh.sample.sample_surface(mesh, m, seed=int(rng.integers(2**31)))
        return convex.transform(np.asarray(p), T)

    if view is None:
        return _add_noise(rng, draw(n), None, noise)
    eye = view.position if isinstance(view, Camera) else np.asarray(view, dtype=float).reshape(3)
    wparts = convex.moved(parts, T) if parts is not None else None
    if wparts is not None and any(np.all(A @ eye <= b) for A, b, _ in convex.halfspaces_world(wparts)):
        raise ValueError(f"the viewpoint {eye.tolist()} lies inside the object")
    wtris = None if parts is not None else convex.transform(np.asarray(mesh.triangles).reshape(-1, 3), T).reshape(-1, 3, 3)
    got, have = [], 0
    for _ in range(20):
        cand = draw(max(3 * (n - have), 256))
        d = cand - eye
        t = convex.first_hit(eye, d, wparts) if wparts is not None else convex.first_hit_triangles(eye, d, wtris)
        vis = t >= 1.0 - 1e-6  # nothing in front of the point along the segment eye → point
        got.append(cand[vis])
        have += int(vis.sum())
        if have >= n:
            break
    if have < n:
        raise ValueError(f"the viewpoint {eye.tolist()} sees too little of the object ({have} of {n} points)")
    return _add_noise(rng, np.concatenate(got)[:n], eye, noise)


# ----------------------------------------------------------------------------------------------
# Scenes
# ----------------------------------------------------------------------------------------------

TABLE_SIZE = (1.2, 0.9, 0.04)
"""Table extent (x, y, thickness), metres; its top is z = 0 and it is centred on the origin."""
WALL_Y = 0.25
"""The wall's front face is the plane y = WALL_Y (normal −y); it is 1.2 m wide and 0.6 m tall."""
OPEN_BOX_INNER = (0.36, 0.40, 0.14)
"""Inner length (x), width (y) and height (z) of Experiment 3b's open box, metres. The slide runs
along y toward the far wall, so y must hold the object (up to 153 mm along the slide), the scoop
(160 mm), the start gap (15 mm), the palm (20 mm) and the palm's corners turned by |γ| ≤ 30°
(60 mm · sin 30° = 30 mm): 378 mm; 0.40 m leaves a margin. The first release's 0.28 m put the hand
outside the near wall in 5 of 9 trials."""
OPEN_BOX_WALL = 0.01
"""Wall and bottom thickness of the open box, metres; the inner floor is z = OPEN_BOX_WALL."""


def _box_mesh(lo, hi) -> trimesh.Trimesh:
    """Axis-aligned box between corners ``lo`` and ``hi`` (m)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m = trimesh.creation.box(extents=hi - lo)
    m.apply_translation((lo + hi) / 2)
    return m


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _place_target(name: str, pose, yaw: float, z0: float, y_max: float | None, x: float = 0.0):
    """T_world_object and world parts of the target: resting on z = z0, optionally max y = y_max."""
    obj = _objects.load(name)
    T = _rz(yaw) @ _pose_matrix(pose if pose is not None else "default", obj)
    V = convex.transform(np.asarray(obj.mesh.vertices), T)
    lo, hi = V.min(0), V.max(0)
    shift = np.array([x - (lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, z0 - lo[2]])
    if y_max is not None:
        shift[1] = y_max - hi[1]
    T[:3, 3] += shift
    T.setflags(write=False)
    parts = convex.moved(obj.parts, T)
    V = V + shift
    centre = tuple(float(c) for c in (V.min(0) + V.max(0)) / 2)
    return T, parts, centre


def _table() -> Body:
    sx, sy, t = TABLE_SIZE
    return Body("table", Label.TABLE, (_box_mesh((-sx / 2, -sy / 2, -t), (sx / 2, sy / 2, 0.0)),))


def _default_eye(centre, dy=-0.6, dz=0.5):
    return (centre[0], centre[1] + dy, centre[2] + dz)


def table_scene(name: str, pose=None, yaw: float = 0.0) -> SceneSpec:
    """Experiment 1: the object alone on a table.

    Args:
      name: target object name.
      pose: rest-pose name or (4, 4) transform of the object (default rest pose).
      yaw: extra rotation of the object about +z, rad.

    Returns:
      A ``SceneSpec`` with the table as the only (touching) candidate plane.

    Example:
      >>> [p.name for p in table_scene("banana").planes]
      ['table']
    """
    T, parts, c = _place_target(name, pose, yaw, 0.0, None)
    bodies = (_table(), Body(name, Label.TARGET, parts))
    planes = (TruePlane("table", Label.TABLE, (0.0, 0.0, 1.0), 0.0, True),)
    return SceneSpec("table", name, T, bodies, planes, _default_eye(c), c)


def wall_scene(name: str, gap: float = 0.0, pose=None, yaw: float = 0.0) -> SceneSpec:
    """Experiment 2: the object on the table against (or ``gap`` metres away from) a wall.

    The wall's front face is the plane y = ``WALL_Y`` with normal −y; the object's largest y is
    ``WALL_Y − gap``.

    Example:
      >>> [p.touches for p in wall_scene("apple", gap=0.05).planes]
      [True, False]
    """
    T, parts, c = _place_target(name, pose, yaw, 0.0, WALL_Y - gap)
    wall = Body("wall", Label.WALL, (_box_mesh((-0.6, WALL_Y, -TABLE_SIZE[2]), (0.6, WALL_Y + 0.04, 0.6)),))
    bodies = (_table(), wall, Body(name, Label.TARGET, parts))
    planes = (TruePlane("table", Label.TABLE, (0.0, 0.0, 1.0), 0.0, True),
              TruePlane("wall", Label.WALL, (0.0, -1.0, 0.0), -WALL_Y, gap <= 1e-9))
    return SceneSpec("wall", name, T, bodies, planes, _default_eye(c, -0.55, 0.55), c)


def object_scene(name: str, other: str = "cracker_box", gap: float = 0.0, pose=None,
                 yaw: float = 0.0) -> SceneSpec:
    """Experiment 3a: the object on the table against the face of another object.

    The other object (the cracker box, standing) is centred at x = 0 with its −y face on the
    plane y = 0.03; the target's largest y is 0.03 − ``gap``.

    Example:
      >>> [p.name for p in object_scene("candy_tube").planes]
      ['table', 'cracker_box']
    """
    face_y = 0.03
    o = _objects.load(other)
    lo = o.mesh.bounds[0]
    To = np.eye(4)
    To[:3, 3] = [0.0, face_y - lo[1], 0.0]
    T, parts, c = _place_target(name, pose, yaw, 0.0, face_y - gap)
    bodies = (_table(), Body(other, Label.OTHER, convex.moved(o.parts, To)), Body(name, Label.TARGET, parts))
    planes = (TruePlane("table", Label.TABLE, (0.0, 0.0, 1.0), 0.0, True),
              TruePlane(other, Label.OTHER, (0.0, -1.0, 0.0), -face_y, gap <= 1e-9))
    return SceneSpec("object", name, T, bodies, planes, _default_eye(c, -0.6, 0.45), c)


def box_scene(name: str, gap: float = 0.0, pose=None, yaw: float = 0.0,
              inner: tuple[float, float, float] | None = None) -> SceneSpec:
    """Experiment 3b: the object inside an open box, against the box's far (+y) inner wall.

    The open box has inner size ``inner`` (lx, ly, height; m; None: ``OPEN_BOX_INNER``) and walls
    ``OPEN_BOX_WALL`` thick; it stands
    on the table centred on the origin. Candidate planes: the inner floor and the four inner
    walls (only the floor and the far wall touch the target when ``gap`` is 0) and the table
    (not touched).

    Example:
      >>> sum(p.touches for p in box_scene("gelatin_box").planes)
      2
    """
    lx, ly, h = OPEN_BOX_INNER if inner is None else inner
    w = OPEN_BOX_WALL
    X, Y = lx / 2, ly / 2
    walls = (
        _box_mesh((-X - w, -Y - w, 0.0), (X + w, Y + w, w)),  # bottom
        _box_mesh((-X - w, Y, w), (X + w, Y + w, w + h)),  # far (+y)
        _box_mesh((-X - w, -Y - w, w), (X + w, -Y, w + h)),  # near (−y)
        _box_mesh((X, -Y, w), (X + w, Y, w + h)),  # +x
        _box_mesh((-X - w, -Y, w), (-X, Y, w + h)),  # −x
    )
    T, parts, c = _place_target(name, pose, yaw, w, Y - gap)
    bodies = (_table(), Body("open_box", Label.OTHER, walls), Body(name, Label.TARGET, parts))
    planes = (
        TruePlane("box_floor", Label.OTHER, (0.0, 0.0, 1.0), w, True),
        TruePlane("box_far_wall", Label.OTHER, (0.0, -1.0, 0.0), -Y, gap <= 1e-9),
        TruePlane("box_near_wall", Label.OTHER, (0.0, 1.0, 0.0), -Y, False),
        TruePlane("box_right_wall", Label.OTHER, (-1.0, 0.0, 0.0), -X, False),
        TruePlane("box_left_wall", Label.OTHER, (1.0, 0.0, 0.0), -X, False),
        TruePlane("table", Label.TABLE, (0.0, 0.0, 1.0), 0.0, False),
    )
    return SceneSpec("box", name, T, bodies, planes, _default_eye(c, -0.45, 0.7), c)


# ----------------------------------------------------------------------------------------------
# Rendering
# ----------------------------------------------------------------------------------------------


def render_depth(key, spec: SceneSpec, camera: Camera | None = None,
                 noise: DepthNoise | None = DepthNoise()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depth image of a scene from a pinhole camera, with labels and the outlier mask.

    Args:
      key: a ``jax.random`` key for the noise.
      spec: the scene.
      camera: the camera (default: ``spec.camera()``, 640 × 480).
      noise: depth noise and outliers (None for an exact image).

    Returns:
      depth (H, W) camera-frame z in metres, NaN where nothing is hit within
      [camera.near, camera.far]; labels (H, W) uint8 ``Label`` of what each ray hit (NONE for no
      return); outlier (H, W) bool.

    Example:
      >>> import jax
      >>> spec = table_scene("apple")
      >>> d, lab, out = render_depth(jax.random.key(1), spec, spec.camera(64, 48))
      >>> d.shape, int(lab.max())
      ((48, 64), 4)
    """
    camera = spec.camera() if camera is None else camera
    rng = _rng(key)
    z, labels = cast_grid(camera, spec.bodies)
    valid = np.isfinite(z) & (z >= camera.near) & (z <= camera.far)
    labels = np.where(valid, labels, 0).astype(np.uint8)
    outlier = np.zeros(z.shape, dtype=bool)
    if noise is not None:
        zv = z[valid]
        zv = zv + rng.normal(size=zv.shape) * noise.sigma(zv)
        bad = rng.random(zv.shape) < noise.outlier_fraction
        zv[bad] += rng.uniform(-noise.outlier_range_m, noise.outlier_range_m, size=int(bad.sum()))
        z = z.copy()
        z[valid] = zv
        outlier[valid] = bad
    depth = np.where(valid, z, np.nan)
    return depth, labels, outlier


def backproject(depth: np.ndarray, camera: Camera) -> np.ndarray:
    """(H, W) depth (m, NaN = no return) → (H, W, 3) world-frame points (m, NaN = no return).

    Example:
      >>> cam = Camera.kinect((0, 0, 1.0), (0, 0, 0), 4, 3)
      >>> bool(np.allclose(backproject(np.ones((3, 4)), cam)[..., 2], 0.0))
      True
    """
    depth = np.asarray(depth, dtype=float)
    if depth.shape != (camera.height, camera.width):
        raise ValueError(f"depth has shape {depth.shape}, camera expects {(camera.height, camera.width)}")
    return camera.position + camera.ray_directions() * depth[..., None]


def render(key, spec: SceneSpec, camera: Camera | None = None,
           noise: DepthNoise | None = DepthNoise()) -> SceneCloud:
    """Render a scene and back-project it: the organised scene cloud with ground truth.

    Args:
      key: a ``jax.random`` key for the noise.
      spec: the scene (``table_scene``, ``wall_scene``, ``object_scene``, ``box_scene``).
      camera: default ``spec.camera()`` (640 × 480, Kinect v2 optics).
      noise: ``DepthNoise`` (default σ = 1.8 mm at 1 m, no outliers) or None.

    Returns:
      A ``SceneCloud`` (depth, world points, labels, outlier mask, camera).

    Example:
      >>> import jax
      >>> spec = wall_scene("apple")
      >>> c = render(jax.random.key(0), spec, spec.camera(80, 60))
      >>> sorted(set(np.unique(c.labels).tolist()) - {0})
      [1, 2, 4]
    """
    camera = spec.camera() if camera is None else camera
    depth, labels, outlier = render_depth(key, spec, camera, noise)
    return SceneCloud(depth, backproject(depth, camera), labels, outlier, camera)
