"""A slow, readable, independent NumPy (float64) reference of the scoopjax grasp model.

Written from the words of ``docs/model.md`` and the module docstring of
``scoopjax/model/contact.py`` only; it imports nothing from scoopjax except (optionally) the
``HandParams`` instance the caller passes, from which it reads the dimensions as plain floats.
Everything here is float64, metres and radians; the grasp matrix is built in ``length_unit``
(1 mm by default, SynGrasp's unit).

Pieces, each written directly rather than for speed:

* frames: the plane frame P from a normal, H at the pre-grasp pose, U = H pitched by α;
* forward kinematics as a product of homogeneous transforms (dovetail rotation about −x, then one
  rotation per flexion joint about the flexion-plane normal, then a translation along the link);
* 3D point–segment, segment–segment, point–box and point–half-strip distances;
* feasibility, the closing loop (plain loops over sweeps, fingers and links; the innermost loop
  over object points is a NumPy vector operation), support and palm contacts;
* SynGrasp's G̃ (6 × 6n) and selection matrix H, G = G̃ Hᵀ, and GII by SVD;
* the footprint: a fine raster of the continuous morphological closing of the projected points
  (exact disc dilation at cell centres, erosion by a Euclidean distance transform).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy import ndimage, spatial

RANK_RTOL = 1e-9
"""G counts as rank-deficient when σmin ≤ RANK_RTOL · σmax (float64 SVD noise is ~1e-15)."""
FOOTPRINT_CELL_M = 0.125e-3
"""Reference raster cell (m): 8–11× finer than the JAX raster; halving it changes the areas of
the test objects by < 0.2 %, so this is the converged closing for the tolerances used."""


# ----------------------------------------------------------------------------------------------
# Dimensions
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Dims:
    """The SSG's dimensions as float64 numbers (m, rad); see the table in ``docs/model.md``."""

    scoop_length: float = 0.160
    scoop_half_width: float = 0.055
    palm_depth: float = 0.020
    palm_half_width: float = 0.060
    palm_height: float = 0.100
    finger_base_y: float = 0.050
    finger_base_z: float = 0.085
    phalanx_length: float = 0.045  # 4 x 45 mm = 180 mm fingers, longer than the scoop (issue 26)
    finger_radius: float = 0.008
    finger_yield_depth: float = 0.003  # the soft-finger feasibility rule (docs/model.md)
    flex_max: float = math.radians(60.0)
    n_phalanges: int = 4

    @classmethod
    def from_hand(cls, hand: Any) -> "Dims":
        """Read the dimensions of a ``scoopjax.model.hand.HandParams`` (or anything with those fields)."""
        names = [f.name for f in dataclasses.fields(cls)]
        vals = {k: float(np.asarray(getattr(hand, k))) for k in names if k != "n_phalanges"}
        return cls(**vals, n_phalanges=int(hand.n_phalanges))

    @property
    def scoop_area(self) -> float:
        """A_tot (m²)."""
        return self.scoop_length * 2.0 * self.scoop_half_width


# ----------------------------------------------------------------------------------------------
# Rotations, transforms, frames
# ----------------------------------------------------------------------------------------------


def rot_x(a: float) -> np.ndarray:
    """(3, 3) right-handed rotation by ``a`` about +x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """(3, 3) right-handed rotation by ``a`` about +y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """(3, 3) right-handed rotation by ``a`` about +z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def homogeneous(R: np.ndarray | None = None, t: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) transform [R t; 0 1]."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = np.asarray(t, float)
    return T


def apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to points (..., 3)."""
    return p @ T[:3, :3].T + T[:3, 3]


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    R, t = T[:3, :3], T[:3, 3]
    return homogeneous(R.T, -R.T @ t)


def plane_frame(normal: Any) -> np.ndarray:
    """(3, 3) R_world_plane from ``docs/model.md``: z = n; x = world x projected on the plane (world y
    when world x is nearly parallel to n); y = z × x. Columns are P's axes in the world."""
    z = np.asarray(normal, float)
    z = z / np.linalg.norm(z)
    ref = np.array([0.0, 1.0, 0.0]) if abs(z[0]) > 0.9 else np.array([1.0, 0.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclasses.dataclass
class PlaneCloud:
    """An object cloud in the plane frame P (docs/model.md: origin = centre projected on the plane)."""

    points: np.ndarray
    """(N, 3) object points in P (m)."""
    center: np.ndarray
    """(3,) object centre (centroid) in P (m)."""
    T_world_plane: np.ndarray
    """(4, 4) pose of P in the world."""


def to_plane_frame(cloud_world: np.ndarray, normal: Any) -> PlaneCloud:
    """Express a world cloud in P; the plane offset is the lowest point along n."""
    pts = np.asarray(cloud_world, float)
    R = plane_frame(normal)
    n = R[:, 2]
    center = pts.mean(axis=0)
    offset = (pts @ n).min()
    origin = center - (center @ n - offset) * n
    T = homogeneous(R, origin)
    return PlaneCloud(points=apply(invert(T), pts), center=apply(invert(T), center), T_world_plane=T)


def T_plane_hand(x: np.ndarray, dims: Dims) -> np.ndarray:
    """Pose of H in P: H's x axis is P's x rotated by γ about z, and P's origin (the centre's
    projection) lies at x_H = scoop centre + d on H's x axis, z_H = 0."""
    d, gamma = float(x[2]), float(x[3])
    R = rot_z(gamma)
    centre_in_h = np.array([0.5 * dims.scoop_length + d, 0.0, 0.0])
    # p_P = R p_H + t and the point centre_in_h maps to the origin of P.
    return homogeneous(R, -R @ centre_in_h)


def T_hand_upper(alpha: float) -> np.ndarray:
    """Pose of U (palm and fingers) in H: pitched by α about the hinge (H's y axis)."""
    return homogeneous(rot_y(alpha))


# ----------------------------------------------------------------------------------------------
# Forward kinematics
# ----------------------------------------------------------------------------------------------


def finger_joints_u(finger: int, theta: float, q: np.ndarray, dims: Dims) -> np.ndarray:
    """(n + 1, 3) base, flexion joints and tip of one finger in U (finger 0 right, 1 left).

    The dovetail frame is the base translated, then rotated by θ about −x (i.e. by −θ about +x);
    in it the straight finger points along +x and flexes toward −z, so each flexion joint is a
    rotation about its local +y (which turns +x toward −z), followed by the phalanx along +x.
    """
    side = -1.0 if finger == 0 else 1.0
    T = homogeneous(rot_x(-theta), (0.0, side * dims.finger_base_y, dims.finger_base_z))
    out = []
    for j in range(dims.n_phalanges):
        T = T @ homogeneous(rot_y(float(q[j])))
        out.append(T[:3, 3].copy())
        T = T @ homogeneous(None, (dims.phalanx_length, 0.0, 0.0))
    out.append(T[:3, 3].copy())
    return np.array(out)


def fingers_u(theta: np.ndarray, q: np.ndarray, dims: Dims) -> np.ndarray:
    """(2, n + 1, 3) joints of both fingers in U."""
    return np.stack([finger_joints_u(f, float(theta[f]), q[f], dims) for f in range(2)])


# ----------------------------------------------------------------------------------------------
# Distances
# ----------------------------------------------------------------------------------------------


def point_segment_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (N,) from points (N, 3) to the segment [a, b]."""
    ab = b - a
    L2 = ab @ ab
    t = np.zeros(len(p)) if L2 == 0.0 else np.clip((p - a) @ ab / L2, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def segment_segment_dist(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Distance between 3D segments [p1, q1] and [p2, q2].

    |p1 + s d1 − p2 − t d2|² is a convex quadratic on the square [0, 1]²: its minimum is the
    interior stationary point when that lies in the square, otherwise on an edge, where it is a
    point–segment distance from one segment's end point to the other segment.
    """
    d1, d2, w = q1 - p1, q2 - p2, p1 - p2
    cands = [
        point_segment_dist(p1[None], p2, q2)[0],
        point_segment_dist(q1[None], p2, q2)[0],
        point_segment_dist(p2[None], p1, q1)[0],
        point_segment_dist(q2[None], p1, q1)[0],
    ]
    A = np.array([[d1 @ d1, -(d1 @ d2)], [-(d1 @ d2), d2 @ d2]])
    rhs = np.array([-(d1 @ w), d2 @ w])
    if abs(np.linalg.det(A)) > 1e-18:
        s, t = np.linalg.solve(A, rhs)
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            cands.append(np.linalg.norm(w + s * d1 - t * d2))
    return float(min(cands))


def point_box_dist(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distances (N,) from points (N, 3) to the axis-aligned box [lo, hi] (0 inside)."""
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.linalg.norm(gap, axis=1)


def point_half_strip_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Distances (N,) from points to the half-strip {a + t (b − a) − s e : t ∈ [0, 1], s ≥ 0}.

    For fixed t, with u = p − a − t (b − a), the best s ≥ 0 is max(0, −u·e), which gives
    d²(t) = |u|² − min(0, u·e)²: convex and piecewise quadratic in t, with a break where
    u·e = 0. Its minimum over [0, 1] is at 0, 1, the break, or a stationary point of one of the
    two quadratic pieces, so evaluating d² at those candidates (clipped to [0, 1]) is exact.
    """
    e = e / np.linalg.norm(e)
    delta = b - a
    w = p - a  # (N, 3)

    def d2(t: np.ndarray) -> np.ndarray:
        u = w - t[:, None] * delta
        ue = u @ e
        return np.sum(u * u, axis=1) - np.minimum(ue, 0.0) ** 2

    cands = [np.zeros(len(p)), np.ones(len(p))]
    de = delta @ e
    if abs(de) > 1e-15:
        cands.append((w @ e) / de)  # the break u·e = 0
    if delta @ delta > 0:
        cands.append((w @ delta) / (delta @ delta))  # stationary point of |u|²
    delta_perp = delta - de * e
    if delta_perp @ delta_perp > 1e-30:
        w_perp = w - np.outer(w @ e, e)
        cands.append((w_perp @ delta_perp) / (delta_perp @ delta_perp))  # of |u⊥|²
    best = np.min([d2(np.clip(t, 0.0, 1.0)) for t in cands], axis=0)
    return np.sqrt(np.maximum(best, 0.0))


# ----------------------------------------------------------------------------------------------
# Feasibility and closing
# ----------------------------------------------------------------------------------------------


def palm_box(dims: Dims) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the palm box in U."""
    lo = np.array([-dims.palm_depth, -dims.palm_half_width, 0.0])
    hi = np.array([0.0, dims.palm_half_width, dims.palm_height])
    return lo, hi


AHEAD_COS = math.sqrt(0.5)
"""A plane is ahead of the fingers when its free-side normal n (in H) has n_x < −AHEAD_COS."""
PRECLOSE_GAP = 1e-3
"""Clearance (m) a pre-closed finger keeps from the planes ahead (the model's ``PRECLOSE_GAP``)."""


def _finger_h(f: int, theta: float, q: float, alpha: float, dims: Dims) -> np.ndarray:
    """(n + 1, 3) joints of finger f in H with every joint at flexion q."""
    return apply(T_hand_upper(alpha), finger_joints_u(f, theta, np.full(dims.n_phalanges, q), dims))


def preclose_q(x: np.ndarray, planes_h, dims: Dims, gap: float = PRECLOSE_GAP) -> np.ndarray:
    """(2,) each finger's pre-closed flexion: the smallest uniform flexion at which every joint
    lies at least r + gap on the free side of every plane ahead (n_x < −AHEAD_COS), found on a
    0.25° grid (scanning up from 0) and refined by 60 bisections; 0 when the straight finger
    clears them, flex_max when no flexion does."""
    ahead = [(np.asarray(n, float), float(c)) for n, c in planes_h if n[0] < -AHEAD_COS]
    out = np.zeros(2)
    if not ahead:
        return out
    r = dims.finger_radius

    def clear(f, q):
        j = _finger_h(f, float(x[f]), q, float(x[4]), dims)
        return min(float(np.min(j @ n - c)) for n, c in ahead) - r >= gap

    grid = np.linspace(0.0, dims.flex_max, int(round(math.degrees(dims.flex_max) * 4)) + 1)
    for f in range(2):
        ok = [clear(f, q) for q in grid]
        if ok[0]:
            continue
        if not any(ok):
            out[f] = dims.flex_max
            continue
        k = ok.index(True)
        lo, hi = grid[k - 1], grid[k]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if clear(f, mid) else (mid, hi)
        out[f] = hi
    return out


def feasible(x: np.ndarray, points_h: np.ndarray, dims: Dims, planes_h=(), q0: np.ndarray | None = None) -> bool:
    """The open hand reaches the pose: no point strictly inside the palm; none deeper than the
    yield depth inside a finger's approach sweep, i.e. within r − finger_yield_depth of the
    half-strip each link's axis sweeps along H's −x, the fingers held at their pre-closed flexion
    ``q0`` (2,) (default straight); and no corner of the scoop rectangle or of the palm box
    strictly on the blocked side of an obstacle plane (``planes_h``: (n, c) pairs in H, free
    where n·p ≥ c). The pre-closed posture's own collisions are :func:`close_hand`'s
    ``posture_ok``."""
    T_hu0 = T_hand_upper(float(x[4]))
    lo0, hi0 = palm_box(dims)
    palm_corners = [apply(T_hu0, np.array([a, b, c])) for a in (lo0[0], hi0[0])
                    for b in (lo0[1], hi0[1]) for c in (lo0[2], hi0[2])]
    L, w = dims.scoop_length, dims.scoop_half_width
    scoop_corners = [np.array([0.0, -w, 0.0]), np.array([L, -w, 0.0]), np.array([L, w, 0.0]), np.array([0.0, w, 0.0])]
    for n_h, c_h in planes_h:
        for corner in scoop_corners + palm_corners:
            if float(np.dot(n_h, corner)) - c_h < 0.0:
                return False
    T_hu = T_hand_upper(float(x[4]))
    p_u = apply(invert(T_hu), points_h)
    lo, hi = palm_box(dims)
    in_palm = np.all((p_u > lo) & (p_u < hi), axis=1)
    if in_palm.any():
        return False
    q0 = np.zeros(2) if q0 is None else np.asarray(q0, float)
    core = max(dims.finger_radius - dims.finger_yield_depth, 0.0)
    for f in range(2):
        j = _finger_h(f, float(x[f]), float(q0[f]), float(x[4]), dims)
        for k in range(dims.n_phalanges):
            dist = point_half_strip_dist(points_h, j[k], j[k + 1], np.array([1.0, 0.0, 0.0]))
            if np.any(dist < core):
                return False
    return True


@dataclasses.dataclass
class Closed:
    """Result of the reference closing loop (all in H)."""

    q: np.ndarray
    """(2, n) final flexion angles (rad)."""
    touch: np.ndarray
    """(2, n) bool: links that touched the object."""
    contact_index: np.ndarray
    """(2, n) int: index of each link's contact point (−1 if none)."""
    blocked: np.ndarray
    """(2, n) bool: links ever stopped by the plane, an obstacle, the palm or the other finger."""
    first_touch_sweep: np.ndarray
    """(2, n) int: the sweep (1-based) of each link's first touch (0 if none)."""
    q0: np.ndarray = None
    """(2, n) the pre-closed angles the closing started from (rad)."""
    posture_ok: bool = True
    """The starting posture (pre-closed or straight) meets no plane, obstacle, palm or other finger."""


def _link_blocked(
    joints_u: np.ndarray, T_hu: np.ndarray, planes_h: list[tuple[np.ndarray, float]], dims: Dims
) -> np.ndarray:
    """(n,) bool for one finger at trial angles: plane, extra obstacle planes, palm (not the
    other finger, which :func:`close_hand` checks pairwise)."""
    r = dims.finger_radius
    lo, hi = palm_box(dims)
    out = np.zeros(dims.n_phalanges, bool)
    joints_h = apply(T_hu, joints_u)
    for j in range(dims.n_phalanges):
        a_h, b_h = joints_h[j], joints_h[j + 1]
        if min(a_h[2], b_h[2]) < r:  # sliding plane z_H = 0
            out[j] = True
        for n_h, c_h in planes_h:  # extra obstacle planes, free where n·p ≥ c
            if min(n_h @ a_h - c_h, n_h @ b_h - c_h) < r:
                out[j] = True
        ts = (0.5, 0.75, 1.0) if j == 0 else (0.0, 0.25, 0.5, 0.75, 1.0)
        a_u, b_u = joints_u[j], joints_u[j + 1]
        samples = np.array([a_u + t * (b_u - a_u) for t in ts])
        if np.any(point_box_dist(samples, lo, hi) < r):
            out[j] = True
    return out


def close_hand(
    x: np.ndarray,
    points_h: np.ndarray,
    dims: Dims,
    step: float = 0.05,
    planes_h: list[tuple[np.ndarray, float]] | None = None,
) -> Closed:
    """Close both fingers with the rule of ``scoopjax/model/contact.py``'s docstring, literally.

    Args:
      x: (5,) decision vector (rad, m).
      points_h: (N, 3) object points in H (m).
      dims: hand dimensions.
      step: closing step (rad).
      planes_h: extra obstacle planes in H as (unit normal, offset) pairs, free where n·p ≥ c.
    """
    planes_h = planes_h or []
    n, r, qmax = dims.n_phalanges, dims.finger_radius, dims.flex_max
    theta = np.asarray(x[:2], float)
    T_hu = T_hand_upper(float(x[4]))
    p_u = apply(invert(T_hu), points_h)
    q = np.repeat(preclose_q(x, planes_h, dims)[:, None], n, axis=1)  # the pre-closed start (0: straight)
    q0 = q.copy()
    joints0 = [finger_joints_u(f, theta[f], q0[f], dims) for f in range(2)]
    posture_ok = not any(_link_blocked(joints0[f], T_hu, planes_h, dims).any() for f in range(2))
    for i in range(n):
        for k in range(n):
            if segment_segment_dist(joints0[0][i], joints0[0][i + 1], joints0[1][k], joints0[1][k + 1]) < 2.0 * r:
                posture_ok = False
    frozen = np.zeros((2, n), bool)
    touch = np.zeros((2, n), bool)
    blocked_ever = np.zeros((2, n), bool)
    cidx = -np.ones((2, n), int)
    first = np.zeros((2, n), int)
    n_sweeps = math.ceil(qmax / step - 1e-9)
    for sweep in range(1, n_sweeps + 1):
        # 1. Trial angles.
        q_try = q.copy()
        for f in range(2):
            for j in range(n):
                if not frozen[f, j] and q[f, j] < qmax:
                    q_try[f, j] = min(q[f, j] + step, qmax)
        # 2. Obstacles at the trial angles.
        joints = [finger_joints_u(f, theta[f], q_try[f], dims) for f in range(2)]
        blocked = np.stack([_link_blocked(joints[f], T_hu, planes_h, dims) for f in range(2)])
        for i in range(n):
            for k in range(n):
                dist = segment_segment_dist(joints[0][i], joints[0][i + 1], joints[1][k], joints[1][k + 1])
                if dist < 2.0 * r:
                    blocked[0, i] = blocked[1, k] = True
        blocked_ever |= blocked
        q_new = q_try.copy()
        for f in range(2):
            if blocked[f].any():
                top = int(np.max(np.nonzero(blocked[f])[0]))
                q_new[f, : top + 1] = q[f, : top + 1]
                frozen[f, : top + 1] = True
        q = q_new
        # 3. The object at the resulting angles.
        for f in range(2):
            joints_f = finger_joints_u(f, theta[f], q[f], dims)
            highest = -1
            for j in range(n):
                dist = point_segment_dist(p_u, joints_f[j], joints_f[j + 1])
                if np.any(dist < r):
                    highest = j
                    if not touch[f, j]:
                        touch[f, j] = True
                        cidx[f, j] = int(np.argmin(dist))
                        first[f, j] = sweep
            if highest >= 0:
                frozen[f, : highest + 1] = True
    return Closed(q=q, touch=touch, contact_index=cidx, blocked=blocked_ever, first_touch_sweep=first, q0=q0,
                  posture_ok=posture_ok)


def support_contact(points_h: np.ndarray, dims: Dims, margin: float = 0.003, *, footprint: bool = True,
                    gap: float = 0.03) -> np.ndarray | None:
    """The scoop's support contact (3,), or None.

    ``footprint`` (the default model): the object is its view extruded down to the sliding plane, so
    if it rests on the plane (lowest point within ``gap``) the points' shadows on the plane
    (x, y, 0) that fall on the scoop rectangle carry it; the contact is their mean. Otherwise: the
    mean of the points within ``margin`` above the scoop that lie over the rectangle.
    """
    x, y, z = points_h.T
    over = (x >= 0.0) & (x <= dims.scoop_length) & (np.abs(y) <= dims.scoop_half_width)
    if footprint:
        if z.min() > gap or not over.any():
            return None
        shadows = np.c_[x, y, np.zeros_like(z)]
        return shadows[over].mean(axis=0)
    on = (z <= margin) & over
    return points_h[on].mean(axis=0) if on.any() else None


def palm_contact(points_h: np.ndarray, x: np.ndarray, dims: Dims, margin: float = 0.003) -> int | None:
    """Index of the point closest to the palm's front face (x_U = 0 rectangle), if within margin."""
    p_u = apply(invert(T_hand_upper(float(x[4]))), points_h)
    face_lo = np.array([0.0, -dims.palm_half_width, 0.0])
    face_hi = np.array([0.0, dims.palm_half_width, dims.palm_height])
    dist = point_box_dist(p_u, face_lo, face_hi)  # the face is a degenerate box
    i = int(np.argmin(dist))
    return i if dist[i] <= margin else None


# ----------------------------------------------------------------------------------------------
# SynGrasp grasp matrix and GII
# ----------------------------------------------------------------------------------------------


def skew(r: np.ndarray) -> np.ndarray:
    """S(r) with S(r) f = r × f."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def grasp_matrix_full(points: np.ndarray, center: np.ndarray, length_unit: float = 1e-3) -> np.ndarray:
    """SynGrasp's G̃ (6 × 6n): [I … I | 0 … 0; S(r_1) … S(r_n) | I … I], r_i = (c_i − o)/unit."""
    n = len(points)
    Gt = np.zeros((6, 6 * n))
    for i in range(n):
        r = (points[i] - center) / length_unit
        Gt[0:3, 3 * i : 3 * i + 3] = np.eye(3)
        Gt[3:6, 3 * i : 3 * i + 3] = skew(r)
        Gt[3:6, 3 * n + 3 * i : 3 * n + 3 * i + 3] = np.eye(3)
    return Gt


def selection_matrix(types: list[str], normals: np.ndarray | None = None) -> np.ndarray:
    """SynGrasp's H: rows select the constrained components of each contact's 6 columns of G̃.

    "hard": the 3 force components; "soft": also the moment about the normal (a row n_iᵀ on the
    contact's moment columns); "complete": all 6.
    """
    n = len(types)
    rows = []
    for i, kind in enumerate(types):
        for k in range(3):
            row = np.zeros(6 * n)
            row[3 * i + k] = 1.0
            rows.append(row)
        if kind == "soft":
            row = np.zeros(6 * n)
            nrm = np.asarray(normals[i], float)
            row[3 * n + 3 * i : 3 * n + 3 * i + 3] = nrm / np.linalg.norm(nrm)
            rows.append(row)
        elif kind == "complete":
            for k in range(3):
                row = np.zeros(6 * n)
                row[3 * n + 3 * i + k] = 1.0
                rows.append(row)
        elif kind != "hard":
            raise ValueError(kind)
    return np.array(rows) if rows else np.zeros((0, 6 * n))


def grasp_matrix(
    points: np.ndarray,
    center: np.ndarray,
    types: list[str] | None = None,
    normals: np.ndarray | None = None,
    length_unit: float = 1e-3,
) -> np.ndarray:
    """G = G̃ Hᵀ (6 × m); all contacts hard finger unless ``types`` says otherwise."""
    points = np.asarray(points, float).reshape(-1, 3)
    types = types or ["hard"] * len(points)
    return grasp_matrix_full(points, np.asarray(center, float), length_unit) @ selection_matrix(types, normals).T


def singular_values(G: np.ndarray) -> np.ndarray:
    """(6,) singular values of G, descending, zero-padded when G has fewer than 6 columns."""
    s = np.linalg.svd(G, compute_uv=False) if G.size else np.zeros(0)
    return np.concatenate([s, np.zeros(6 - len(s))]) if len(s) < 6 else s


def gii(G: np.ndarray) -> float:
    """σmin/σmax over the 6 singular values; 0 when the rank is below 6 or there are no contacts."""
    s = singular_values(G)
    if s[0] <= 0.0 or s[5] <= RANK_RTOL * s[0]:
        return 0.0
    return float(s[5] / s[0])


# ----------------------------------------------------------------------------------------------
# Footprint
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Footprint:
    """Raster of the closed projection of the object on the plane, in P."""

    occupied: np.ndarray
    """(nx, ny) bool."""
    xs: np.ndarray
    """(nx,) cell-centre x in P (m)."""
    ys: np.ndarray
    """(ny,) cell-centre y in P (m)."""
    cell: float
    """Cell size (m)."""
    radius: float
    """Closing radius R (m)."""

    @property
    def occupied_xy(self) -> np.ndarray:
        """(M, 2) centres of the occupied cells in P (m)."""
        gx, gy = np.meshgrid(self.xs, self.ys, indexing="ij")
        return np.column_stack([gx[self.occupied], gy[self.occupied]])

    @property
    def area(self) -> float:
        """Total footprint area (m²)."""
        return float(self.occupied.sum()) * self.cell**2


def footprint(points_plane: np.ndarray, cell: float = FOOTPRINT_CELL_M) -> Footprint:
    """Morphological closing of the projected points with a disc of R = 2 × p99(NN distance).

    The dilation is exact at cell centres (a centre is in it when a projected point lies within
    R); the erosion keeps centres whose distance to the nearest centre outside the dilation is at
    least R + cell / 2 (the boundary lies on average half a cell inside that centre).
    """
    xy = np.asarray(points_plane, float)[:, :2]
    tree = spatial.cKDTree(xy)
    nn, _ = tree.query(xy, k=2)
    R = 2.0 * float(np.percentile(nn[:, 1], 99.0))
    lo, hi = xy.min(0) - 2 * R - 4 * cell, xy.max(0) + 2 * R + 4 * cell
    xs = np.arange(lo[0], hi[0], cell) + 0.5 * cell
    ys = np.arange(lo[1], hi[1], cell) + 0.5 * cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    dist, _ = tree.query(np.column_stack([gx.ravel(), gy.ravel()]), k=1, distance_upper_bound=R * 1.0001)
    dilated = (dist <= R).reshape(gx.shape)
    to_outside = ndimage.distance_transform_edt(dilated) * cell
    closed = to_outside >= R + 0.5 * cell
    return Footprint(occupied=closed, xs=xs, ys=ys, cell=cell, radius=R)


def area_ratio(x: np.ndarray, fp: Footprint, dims: Dims) -> float:
    """A_scoop / A_tot: footprint cells whose centre lies on the scoop rectangle at pose x."""
    T_hp = invert(T_plane_hand(x, dims))
    xy = fp.occupied_xy
    # The cells lie in the plane z = 0 of P, which is z = 0 of H: only the 2D part of T acts.
    c_h = xy @ T_hp[:2, :2].T + T_hp[:2, 3]
    on = (c_h[:, 0] >= 0) & (c_h[:, 0] <= dims.scoop_length) & (np.abs(c_h[:, 1]) <= dims.scoop_half_width)
    return float(on.sum()) * fp.cell**2 / dims.scoop_area


# ----------------------------------------------------------------------------------------------
# The whole model
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Evaluation:
    """Everything the reference computes for one x."""

    feasible: bool
    closed: Closed
    contacts_h: np.ndarray
    """(m, 3) the grasp's contact points in H: finger contacts (right links then left), support,
    palm (only those present)."""
    finger_contacts_h: np.ndarray
    """(2, n, 3) each link's contact in H (NaN where absent)."""
    has_support: bool
    has_palm: bool
    gii: float
    area_ratio: float
    fo1: float
    fo2: float
    T_plane_hand: np.ndarray


def evaluate(
    x: Any,
    cloud: PlaneCloud,
    fp: Footprint,
    dims: Dims,
    *,
    step: float = 0.05,
    margin: float = 0.003,
    length_unit: float = 1e-3,
    obstacles_plane: np.ndarray | None = None,
) -> Evaluation:
    """The model of ``docs/model.md`` at one x.

    Args:
      x: (5,) [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      cloud: the object in P (see :func:`to_plane_frame`).
      fp: its footprint (see :func:`footprint`).
      dims: hand dimensions.
      step: closing step (rad); margin: support/palm contact margin (m); length_unit: G's unit (m).
      obstacles_plane: optional (K, 4) planes [n, c] in P, free where n·p ≥ c.

    Returns:
      The :class:`Evaluation`. GII is 0 unless feasible and a finger touches; fo1 = GII and
      fo2 = GII + A_scoop/A_tot, both 0 when GII is 0 (docs/model.md, point 5).
    """
    x = np.asarray(x, float)
    T_ph = T_plane_hand(x, dims)
    T_hp = invert(T_ph)
    p_h = apply(T_hp, cloud.points)
    center_h = apply(T_hp, cloud.center)
    planes_h = []
    for row in [] if obstacles_plane is None else np.asarray(obstacles_plane, float):
        n_p, c_p = row[:3], row[3]
        # n·p_P ≥ c with p_P = R p_H + t  ⇔  (Rᵀ n)·p_H ≥ c − n·t
        planes_h.append((T_ph[:3, :3].T @ n_p, c_p - n_p @ T_ph[:3, 3]))
    closed = close_hand(x, p_h, dims, step, planes_h)
    ok = feasible(x, p_h, dims, planes_h, closed.q0[:, 0]) and closed.posture_ok
    fc = np.full((2, dims.n_phalanges, 3), np.nan)
    fc[closed.touch] = p_h[closed.contact_index[closed.touch]]
    contacts = [fc[f, j] for f in range(2) for j in range(dims.n_phalanges) if closed.touch[f, j]]
    sup = support_contact(p_h, dims, margin)
    palm = palm_contact(p_h, x, dims, margin)
    if sup is not None:
        contacts.append(sup)
    if palm is not None:
        contacts.append(p_h[palm])
    contacts_h = np.array(contacts).reshape(-1, 3)
    g = 0.0
    if ok and closed.touch.any():
        g = gii(grasp_matrix(contacts_h, center_h, length_unit=length_unit))
    a = area_ratio(x, fp, dims)
    fo1 = g
    fo2 = g + a if g > 0 else 0.0
    return Evaluation(
        feasible=ok,
        closed=closed,
        contacts_h=contacts_h,
        finger_contacts_h=fc,
        has_support=sup is not None,
        has_palm=palm is not None,
        gii=g,
        area_ratio=a,
        fo1=fo1,
        fo2=fo2,
        T_plane_hand=T_ph,
    )
