"""Host-side frames and rotations: one home for quaternion and pose conversions (NumPy, float64).

Conventions used across scoopjax (the same as MuJoCo's):

* A quaternion is a unit Hamilton quaternion in (w, x, y, z) order; ``q`` and ``-q`` are the same
  rotation, and :func:`quat_wxyz` returns the one with w ≥ 0.
* A rotation matrix ``R_a_b`` maps frame b's axes into frame a (columns are b's axes in a); a pose
  ``T_a_b`` is the 4 × 4 rigid transform with ``R_a_b`` and b's origin in a (metres).

These are host helpers (NumPy, no JAX); the traced model uses ``scoopjax.model.geometry``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of (..., 4) unit quaternions (w, x, y, z), MuJoCo's order.

    Example:
      >>> import numpy as np
      >>> R = quat_matrix(np.array([np.cos(0.25), 0.0, 0.0, np.sin(0.25)]))  # 0.5 rad about z
      >>> np.allclose(R, [[np.cos(0.5), -np.sin(0.5), 0], [np.sin(0.5), np.cos(0.5), 0], [0, 0, 1]])
      True
    """
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R



def quat_wxyz(R: Any) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w ≥ 0 (Shepperd's method).

    Args:
      R: (3, 3) rotation matrix.

    Returns:
      (4,) float64 (w, x, y, z).

    Example:
      >>> c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
      >>> quat_wxyz([[c, -s, 0], [s, c, 0], [0, 0, 1]]).round(6).tolist()  # 45° about z
      [0.92388, 0.0, 0.0, 0.382683]
    """
    m = np.asarray(R, np.float64)
    t = np.trace(m)
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-300))
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q = np.asarray(q) / np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def pose_dict(T: Any) -> dict[str, list]:
    """A 4 × 4 pose as JSON fields: ``position_m``, ``quaternion_wxyz`` and ``T_world_hand``.

    Args:
      T: (4, 4) rigid transform (m).

    Returns:
      dict of lists of floats.

    Example:
      >>> T = np.eye(4); T[:3, 3] = [0.1, 0.0, 0.02]
      >>> d = pose_dict(T); d["position_m"], d["quaternion_wxyz"]
      ([0.1, 0.0, 0.02], [1.0, 0.0, 0.0, 0.0])
    """
    T = np.asarray(T, np.float64)
    return {
        "position_m": T[:3, 3].tolist(),
        "quaternion_wxyz": quat_wxyz(T[:3, :3]).tolist(),
        "T_world_hand": T.tolist(),
    }
