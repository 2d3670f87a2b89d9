"""Plausibility of a grasp target: is it an object the SSG could hold, on the plane it slides on?

The one home of the rule every front door applies before planning (``scoopjax.workflows.pipeline``, the
``grasp`` command, and ``scoopjax.plan`` when the caller gives the plane's offset): a target
that is not an object on the chosen plane gets an honest "no grasp" with the reason instead of a
plan of junk (issue 27: floor blobs, 34-point fragments and a 0.4 m two-object blob came back
GRASP FOUND; a bowl was "grasped" against a wall that does not touch it).

The thresholds come from the hand's dimensions (``scoopjax.model.hand.HandParams``), not from
the scenes:

* **too few points**: fewer than ``scoopjax.model.cloud.MIN_POINTS`` (the planner's own floor);
* **too small**: largest extent below a finger's diameter (2 · ``finger_radius``): nothing for
  two fingers to close on;
* **too flat**: height above the plane below ``finger_radius``: a finger capsule resting on the
  scoop passes over it (a blob of the floor or table, not an object);
* **larger than the hand**: longest extent along the plane above ``scoop_length`` + the fingers'
  reach past the scoop (``n_phalanges`` · ``phalanx_length``: 0.34 m), or the other in-plane
  extent above the finger span, the distance between the open fingertips
  (2 · (``finger_base_y`` + reach), reach = ``n_phalanges`` · ``phalanx_length`` +
  ``finger_radius``: 0.48 m). The paper's largest objects (the 159 mm metal bowl, the 182 mm
  pasta pack, the 250 mm chips can) pass;
* **exceeds the scoop**: the footprint's narrowest width on the plane (:func:`narrowest_width`)
  is longer than ``scoop_length`` (160 mm): whichever way γ turns the hand, the object overhangs
  the scoop's tip, past where the closing fingers meet the scoop, so the scoop cannot carry it
  (a 200 mm cube). The paper's widest object, the 159 mm metal bowl, fits;
* **not touching the plane**: the target's robust lowest point (2nd percentile) along the normal
  lies more than ``finger_base_z`` above the plane (nothing of it between the scoop and the
  finger joints), or the segmentation found no contact with it (``Plane.touches`` False). At
  the front door, with no contact evidence, the limit is perception's hidden-contact tolerance
  (``ContactConfig.contact_tol``, 30 mm);
* **cut by the plane**: the 2nd percentile lies more than ``finger_radius`` behind the plane (the
  plane passes through the target: a box rim below a tall object's top).

Frames and units: world frame, metres.

Example:
  >>> import numpy as np
  >>> rng = np.random.default_rng(0)
  >>> box = rng.uniform([-0.03, -0.03, 0.0], [0.03, 0.03, 0.06], (500, 3))  # 6 cm on z = 0
  >>> check_points(box, [0, 0, 1], 0.0) is None
  True
  >>> check_points(box * [4, 1, 1], [0, 0, 1], 0.0)  # 0.24 m x 6 cm: fits the scoop across
  >>> check_points(box * [8, 1, 1], [0, 0, 1], 0.0)  # 0.48 m long
  'larger than the hand: 0.47 m along the plane (the scoop and fingers reach 0.34 m)'
  >>> check_points(box * [4, 4, 1], [0, 0, 1], 0.0)[:64]  # 0.24 m square
  'exceeds the scoop: 234 mm across its narrowest side on the plane'
"""

from __future__ import annotations

import numpy as np

__all__ = ["NoGrasp", "check_front_door", "check_points", "check_target", "narrowest_width"]


class NoGrasp(ValueError):
    """The target is not an object the hand could grasp on this plane; ``reason`` says why.

    A ``ValueError`` so that callers that treat bad input as such keep working; the ``grasp``
    command reports it as "no grasp found" (exit 3).

    Example:
      >>> str(NoGrasp("too flat"))
      'no grasp: too flat'
    """

    def __init__(self, reason: str):
        super().__init__(f"no grasp: {reason}")
        self.reason = reason


def narrowest_width(points, normal, n_directions: int = 180) -> float:
    """The narrowest width of a footprint on the plane of ``normal``: the least extent (1st to 99th
    percentile, robust to stray points) over ``n_directions`` in-plane directions (m).

    Args:
      points: (M, 3) points (m); only their components along the plane count.
      normal: (3,) unit normal of the plane.
      n_directions: directions sampled over [0, π) (a 1° grid by default).

    Returns:
      The width (m): for a w × l rectangle, w (to within the percentile trim and the grid).

    Example:
      >>> import numpy as np
      >>> rect = np.random.default_rng(0).uniform([-0.1, -0.03, 0.0], [0.1, 0.03, 0.05], (4000, 3))
      >>> round(narrowest_width(rect, [0, 0, 1]), 2)  # 200 mm x 60 mm: 60 mm, less the 1 % trims
      0.06
    """
    n = np.asarray(normal, dtype=float).reshape(3)
    n = n / np.linalg.norm(n)
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    t = np.linspace(0.0, np.pi, int(n_directions), endpoint=False)
    dirs = np.cos(t)[:, None] * a + np.sin(t)[:, None] * b  # (D, 3) in the plane
    proj = dirs @ P.T  # (D, M): one contiguous row per direction (the fast layout for percentile)
    lo, hi = np.percentile(proj, [1, 99], axis=1)
    return float(np.min(hi - lo))


def check_points(points, normal, offset: float, hand=None, *, min_points: int | None = None,
                 max_gap: float | None = None) -> str | None:
    """Why these object points cannot be grasped sliding on the plane n·p = offset, or None.

    Args:
      points: (M, 3) the target's points (m, world).
      normal: (3,) the plane's normal, out of the surface toward the object.
      offset: the plane's offset c of n·p = c (m).
      hand: ``HandParams`` (default ``HandParams()``).
      min_points: the fewest points (default ``scoopjax.model.cloud.MIN_POINTS``).
      max_gap: the largest robust gap between the plane and the target's lowest points (m;
        default ``finger_base_z``, the backstop behind the segmentation's own contact test; the
        front door, which has no contact evidence, passes the contact tolerance).

    Returns:
      A one-line reason, or None when the target is plausible.

    Example:
      >>> import numpy as np
      >>> blob = np.c_[np.random.default_rng(1).uniform(-0.05, 0.05, (400, 2)), np.full(400, 0.002)]
      >>> check_points(blob, [0, 0, 1], 0.0)
      'too flat: 2 mm above the plane (a finger of radius 8 mm passes over it): not an object'
    """
    from scoopjax.model import cloud as cloud_lib
    from scoopjax.model.hand import HandParams

    h = HandParams() if hand is None else hand
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    P = P[np.all(np.isfinite(P), axis=1)]
    need = cloud_lib.MIN_POINTS if min_points is None else max(int(min_points), cloud_lib.MIN_POINTS)
    if len(P) < need:
        return f"too few points: {len(P)} (at least {need}): a fragment, not an object"
    n = np.asarray(normal, dtype=float).reshape(3)
    n = n / np.linalg.norm(n)
    s = P @ n - float(offset)
    lo, hi = np.percentile(s, [2, 98])
    r = float(h.finger_radius)
    if max_gap is None and lo > float(h.finger_base_z):
        return (f"not touching the plane: its lowest point is {lo * 1e3:.0f} mm above it (above the finger joints, "
                f"{float(h.finger_base_z) * 1e3:.0f} mm)")
    if max_gap is not None and lo > float(max_gap):
        return (f"not touching the plane: its lowest point is {lo * 1e3:.0f} mm above it (more than the "
                f"{float(max_gap) * 1e3:.0f} mm contact tolerance): the scoop would slide under it; give the plane "
                "the object rests on or leans against")
    if lo < -r:
        return f"cut by the plane: {-lo * 1e3:.0f} mm of it lies behind the plane (a plane through the object)"
    if hi - max(lo, 0.0) < r:
        return (f"too flat: {max(hi, 0.0) * 1e3:.0f} mm above the plane (a finger of radius {r * 1e3:.0f} mm passes "
                "over it): not an object")
    q = P - P.mean(0)
    q_in = q - np.outer(q @ n, n)  # the footprint on the plane
    _, _, vt = np.linalg.svd(q_in, full_matrices=False)
    e = [float(np.percentile(q_in @ v, 99) - np.percentile(q_in @ v, 1)) for v in vt[:2]]
    reach = float(h.scoop_length) + int(h.n_phalanges) * float(h.phalanx_length)
    narrow = narrowest_width(q_in, n)
    if narrow > float(h.scoop_length):
        return (f"exceeds the scoop: {narrow * 1e3:.0f} mm across its narrowest side on the plane, longer than the "
                f"{float(h.scoop_length) * 1e3:.0f} mm scoop whichever way the hand turns (it would overhang the tip, "
                "past where the fingers close)")
    if e[0] > reach:
        return f"larger than the hand: {e[0]:.2f} m along the plane (the scoop and fingers reach {reach:.2f} m)"
    span = 2.0 * (float(h.finger_base_y) + int(h.n_phalanges) * float(h.phalanx_length) + r)
    if e[1] > span:
        return f"larger than the hand: {e[1]:.2f} m across (more than the {span:.2f} m between the open fingertips)"
    size = max(e[0], float(hi - min(lo, 0.0)))
    if size < 2 * r:
        return f"too small: {size * 1e3:.0f} mm (less than a finger's {2 * r * 1e3:.0f} mm diameter)"
    return None


def check_target(seg, plane, hand=None) -> str | None:
    """Why the segmentation's target cannot be grasped on ``plane``, or None (see the module docstring).

    Args:
      seg: a ``scoopjax.perception.types.Segmentation``.
      plane: one of ``seg.planes`` (its ``normal``, ``offset``, ``touches``, ``gap``, ``kind``).
      hand: ``HandParams`` (default).

    Returns:
      A one-line reason, or None.

    Example:
      >>> import dataclasses
      >>> from scoopjax.perception.types import Plane, Segmentation
      >>> box = np.random.default_rng(0).uniform([-0.03, -0.03, 0.0], [0.03, 0.03, 0.06], (500, 3))  # 6 cm on z = 0
      >>> seg = Segmentation((), np.full(500, -1), np.ones(500, bool), np.full(500, -1), box, np.zeros(3))
      >>> table = Plane(np.array([0.0, 0.0, 1.0]), 0.0, 5000, 50, 0.0, True, "table")
      >>> check_target(seg, table) is None
      True
      >>> check_target(seg, dataclasses.replace(table, touches=False, gap=0.04))
      'the table plane does not touch the target (robust gap 40 mm, no contact evidence): pick a plane it rests on or leans against'
    """
    why = check_points(seg.object_cloud, plane.normal, plane.offset, hand)
    if why is not None:
        return why
    if not plane.touches:
        return (f"the {plane.kind} plane does not touch the target (robust gap {plane.gap * 1e3:.0f} mm, no contact "
                "evidence): pick a plane it rests on or leans against")
    return None


def check_front_door(cloud, normal, offset=None, hand=None) -> None:
    """The hook of ``scoopjax.plan`` (a cloud, not a prepared Problem): raise :class:`NoGrasp`
    for a target larger than the hand or the scoop, too small or flat, or not touching the plane.

    ``offset`` None is the planner's default plane, through the lowest point along the normal
    (the target then touches it by construction). With no segmentation's contact evidence, "not
    touching" is a robust gap above the contact tolerance perception allows for a hidden contact
    (``ContactConfig.contact_tol``, 30 mm): a plane 5 cm below the object is no plane it rests on.

    Inputs the planner validates itself (not an (M, 3) finite array, too few points, points below
    the plane) pass through untouched, so that its own messages stay the ones users see.

    Example:
      >>> import numpy as np
      >>> check_front_door("not an array", [0, 0, 1], 0.0)  # left to the planner's own checks
      >>> check_front_door(np.random.default_rng(0).uniform(0, 0.05, (100, 3)) + [0, 0, 0.3], [0, 0, 1], 0.0)
      Traceback (most recent call last):
      ...
      scoopjax.perception.plausibility.NoGrasp: no grasp: not touching the plane: its lowest point is 301 mm above it (more than the 30 mm contact tolerance): the scoop would slide under it; give the plane the object rests on or leans against
    """
    try:
        P = np.asarray(cloud, dtype=float)
        n = np.asarray(normal, dtype=float).reshape(3)
        c = None if offset is None else float(offset)
    except (TypeError, ValueError):
        return
    if P.ndim != 2 or P.shape[1:] != (3,) or len(P) == 0 or not np.all(np.isfinite(P)) \
            or (c is not None and not np.isfinite(c)) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
        return
    from scoopjax.perception.config import ContactConfig

    if c is None:
        c = float(np.min(P @ (n / np.linalg.norm(n))))
    why = check_points(P, n, c, hand, max_gap=ContactConfig().contact_tol)
    if why is not None and not why.startswith(("too few points", "cut by the plane")):
        raise NoGrasp(why)
