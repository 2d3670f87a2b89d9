"""The simulated depth camera: a pinhole model with Kinect v2 optics, and its ray casting.

:class:`Camera` is a pinhole camera at a world pose (OpenCV axes: x right, y down, z forward;
depth is the camera-frame z); :func:`cast_grid` casts its pixel rays against scene bodies made of
convex parts (``scoopjax.data.convex``) and returns the first hit of each. The scenes, the noise
and the back-projection to an organised cloud are ``scoopjax.data.synthetic``'s.

Frames and units: the world frame of the scene, metres; pixels for the intrinsics. A 640 × 480
scene renders in about 0.1–0.2 s on 2 CPU cores.

Example:
  >>> from scoopjax.data.camera import Camera
  >>> cam = Camera.kinect((0.0, -0.6, 0.5), (0.0, 0.0, 0.0), 160, 120)
  >>> cam.ray_directions().shape
  (120, 160, 3)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from scoopjax.data import convex


@dataclasses.dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole depth camera (OpenCV axes) at pose ``T_world_camera``.

    Example:
      >>> cam = Camera.kinect((0, -0.6, 0.5), (0, 0, 0), 64, 48)
      >>> cam.width, cam.height, cam.T_world_camera.shape
      (64, 48, (4, 4))
    """

    width: int
    height: int
    fx: float
    """Focal lengths and principal point, pixels."""
    fy: float
    cx: float
    cy: float
    T_world_camera: np.ndarray
    """(4, 4) camera pose in the world frame (metres)."""
    near: float = 0.5
    """Kinect v2 depth range, metres: returns outside [near, far] are dropped."""
    far: float = 4.5

    @classmethod
    def kinect(cls, eye, target, width: int = 640, height: int = 480,
               up=(0.0, 0.0, 1.0)) -> Camera:
        """A camera at ``eye`` (3,) looking at ``target`` (3,) (world, m), Kinect v2 depth optics.

        The horizontal field of view is the Kinect v2 depth camera's 70.6°, kept for any
        resolution; pixels are square.

        Example:
          >>> cam = Camera.kinect((0, -0.6, 0.5), (0, 0, 0))
          >>> round(cam.fx)
          452
        """
        eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
        z = target - eye
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-9:
            x = np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = np.stack([x, y, z], axis=1)
        T[:3, 3] = eye
        T.setflags(write=False)
        f = (width / 2) / math.tan(math.radians(70.6 / 2))
        return cls(width, height, f, f, (width - 1) / 2, (height - 1) / 2, T)

    @property
    def position(self) -> np.ndarray:
        """(3,) optical centre in the world frame, metres.

        Example:
          >>> Camera.kinect((0, -0.6, 0.5), (0, 0, 0), 64, 48).position.tolist()
          [0.0, -0.6, 0.5]
        """
        return np.asarray(self.T_world_camera[:3, 3])

    def ray_directions(self) -> np.ndarray:
        """(H, W, 3) world-frame ray directions scaled so that their camera-frame z is 1.

        Example:
          >>> Camera.kinect((0, 0, 1.0), (0, 0, 0), 4, 3).ray_directions().shape
          (3, 4, 3)
        """
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        d_cam = np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones(u.shape)], axis=-1)
        return d_cam @ self.T_world_camera[:3, :3].T

    def project(self, p_world: np.ndarray) -> np.ndarray:
        """(N, 3) world points → (N, 3) (u, v, depth) pixel coordinates and camera z (m).

        Example:
          >>> cam = Camera.kinect((0, 0, 1.0), (0, 0, 0), 64, 48)
          >>> np.round(cam.project(np.zeros((1, 3))), 2).tolist()  # the principal point, 1 m away
          [[31.5, 23.5, 1.0]]
        """
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        pc = (np.asarray(p_world) - t) @ R
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.stack([self.fx * pc[:, 0] / z + self.cx, self.fy * pc[:, 1] / z + self.cy, z], axis=1)


def cast_grid(camera: Camera, bodies) -> tuple[np.ndarray, np.ndarray]:
    """First hit of every pixel ray: (H, W) depth (inf on a miss) and (H, W) uint8 labels.

    Each convex part is cast only against the pixels of its projected bounding box (all pixels
    when a vertex lies behind the camera); the depth is the ray parameter of rays scaled to
    camera-frame z = 1, that is the camera-frame z (m).

    Args:
      camera: the camera.
      bodies: objects with ``parts`` (convex ``trimesh.Trimesh`` hulls, world frame, m) and an
        integer ``label`` (``scoopjax.data.synthetic.Body``).

    Example:
      >>> import types, trimesh
      >>> cube = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
      >>> z, lab = cast_grid(Camera.kinect((0, 0, 1.0), (0, 0, 0), 8, 6), [types.SimpleNamespace(parts=[cube], label=4)])
      >>> round(float(z[3, 4]), 6), int(lab[3, 4]), bool(np.isinf(z[0, 0]))
      (0.9, 4, True)
    """
    H, W = camera.height, camera.width
    dirs = camera.ray_directions().reshape(-1, 3)
    o = camera.position
    best = np.full(H * W, np.inf)
    label = np.zeros(H * W, dtype=np.uint8)
    for body in bodies:
        for A, b, V in convex.halfspaces_world(body.parts):
            uvz = camera.project(V)
            if np.all(uvz[:, 2] > 1e-6):
                u0 = max(int(np.floor(uvz[:, 0].min())) - 1, 0)
                u1 = min(int(np.ceil(uvz[:, 0].max())) + 2, W)
                v0 = max(int(np.floor(uvz[:, 1].min())) - 1, 0)
                v1 = min(int(np.ceil(uvz[:, 1].max())) + 2, H)
                if u0 >= u1 or v0 >= v1:
                    continue
                idx = (np.arange(v0, v1)[:, None] * W + np.arange(u0, u1)[None, :]).ravel()
            else:
                idx = np.arange(H * W)
            t = convex.ray_hull(o, dirs[idx], A, b)
            closer = t < best[idx]
            best[idx[closer]] = t[closer]
            label[idx[closer]] = int(body.label)
    return best.reshape(H, W), label.reshape(H, W)
