"""Host-side frames and rotations: one home for quaternion and pose conversions (NumPy, float64).

Conventions used across scoopjax (the same as MuJoCo's):

* A quaternion is a unit Hamilton quaternion in (w, x, y, z) order; ``q`` and ``-q`` are the same
  rotation, and :func:`quat_wxyz` returns the one with w ≥ 0.
* A rotation matrix ``R_a_b`` maps frame b's axes into frame a (columns are b's axes in a); a pose
  ``T_a_b`` is the 4 × 4 rigid transform with ``R_a_b`` and b's origin in a (metres).

These are host helpers (NumPy, float64, no JAX; SciPy and MuJoCo imported where used); the traced
model uses ``scoopjax.model.geometry``. Where two helpers compute the same rotation by different
arithmetic (:func:`quat_matrix` and :func:`quat_to_matrix`, :func:`quat_wxyz` and
:func:`mujoco_quat`), each caller keeps the one it always used, so its results stay bit-identical.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of (..., 4) unit quaternions (w, x, y, z), MuJoCo's order.

    The quaternions are not normalised here (divide by the norm first, or use
    :func:`quat_to_matrix`, for one that may not be unit).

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


def quat_to_matrix(q: Any) -> np.ndarray:
    """(..., 3, 3) rotation matrices of (..., 4) non-zero quaternions (w, x, y, z), normalised first.

    SciPy's ``Rotation.from_quat(q, scalar_first=True).as_matrix()`` (the same arithmetic): for a
    quaternion that may not be unit (a user's JSON, a file). :func:`quat_matrix` is the formula for
    quaternions that are unit already (simulator sensors), without the normalisation.

    Args:
      q: (4,) or (N, 4) quaternions, scalar first.

    Returns:
      (3, 3) or (N, 3, 3) float64.

    Example:
      >>> quat_to_matrix([2.0, 0.0, 0.0, 0.0]).tolist()  # not unit: normalised
      [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(np.asarray(q, float), scalar_first=True).as_matrix()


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


def mujoco_quat(R: Any) -> np.ndarray:
    """MuJoCo's unit quaternion (w, x, y, z) of a rotation matrix (``mju_mat2Quat``), the MJCF's.

    The same rotation as :func:`quat_wxyz`, by MuJoCo's arithmetic and without its w ≥ 0 choice:
    what the simulator's MJCF writes for a frame.

    Args:
      R: (3, 3) rotation matrix.

    Returns:
      (4,) float64 (w, x, y, z).

    Example:
      >>> mujoco_quat(np.diag([1.0, -1.0, -1.0])).round(6).tolist()  # half a turn about x
      [0.0, 1.0, 0.0, 0.0]
    """
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).ravel())
    return q


def quat_about_z(angle: float) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about +z.

    Example:
      >>> quat_about_z(math.pi).round(6).tolist()
      [0.0, 0.0, 0.0, 1.0]
    """
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def quat_z_to(n: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of the shortest rotation taking +z to the unit vector ``n``.

    Args:
      n: (3,) unit vector.

    Returns:
      (4,) float64 (w, x, y, z); for n = −z, the half turn about x.

    Example:
      >>> (quat_matrix(quat_z_to(np.array([1.0, 0.0, 0.0]))) @ [0, 0, 1]).round(12).tolist()
      [1.0, 0.0, 0.0]
    """
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    if c < -1.0 + 1e-12:  # n = −z: a half turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([1.0 + c, *np.cross(z, n)])
    return q / np.linalg.norm(q)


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


def quat_mul(p: Any, q: Any) -> np.ndarray:
    """(4,) Hamilton product p ⊗ q of unit quaternions (w, x, y, z) (MuJoCo's ``mju_mulQuat``).

    ``quat_matrix(quat_mul(p, q)) == quat_matrix(p) @ quat_matrix(q)``: q's rotation, then p's about
    the fixed axes (e.g. p a yaw about world z applied to a body's orientation q).

    Example:
      >>> quat_mul(quat_about_z(0.25), quat_about_z(0.5)).round(12).tolist() == quat_about_z(0.75).round(12).tolist()
      True
    """
    import mujoco

    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(p, dtype=float), np.asarray(q, dtype=float))
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of (..., 3) arrays; the same arithmetic as ``np.cross``, without its overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def quat_rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (..., 3) vectors by the inverse of (..., 4) unit quaternions (w, x, y, z).

    Args:
      q: (..., 4) unit quaternions of frame b in frame a (``R_a_b``).
      v: (..., 3) vectors in a.

    Returns:
      (..., 3) the vectors in b, ``R_a_b.T @ v``.

    Example:
      >>> quat_rotate_inv(quat_about_z(math.pi / 2)[None], np.array([[1.0, 0.0, 0.0]])).round(12).tolist()
      [[0.0, -1.0, 0.0]]
    """
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * _cross(-u, v)
    return v + w * t + _cross(-u, t)


def rotation_angle(q0: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angles (rad) of the rotations from unit quaternion ``q0`` (4,) to each of ``q`` (..., 4) (w, x, y, z).

    Example:
      >>> q90 = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
      >>> round(float(np.degrees(rotation_angle(np.array([1.0, 0, 0, 0]), q90))), 6)
      90.0
    """
    dot = np.abs(np.asarray(q, float) @ np.asarray(q0, float))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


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
