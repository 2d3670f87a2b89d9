"""Contact evidence and kinds of the detected planes for the scene segmentation.

Host-side numpy helpers of ``scoopjax.perception.segment`` (step 5, "Candidates"): for every plane, whether
the target touches it and why ("visible", "support", "hidden side" from the target's back
completed by circles fitted to its slices across ``up``, or "extent"), and what the plane is
(table, wall, box floor, box wall, object face, other). :func:`evidence` is the stage
``scoopjax.perception.segment`` calls (public, so no module reaches into another's private
names); the rest is this module's own. ``scoopjax.perception.segment`` is the entry point users call.

Frames and units: the input cloud's frame, metres; ``up`` a unit anti-gravity direction.

Example:
  >>> from scoopjax.perception import plane_evidence
  >>> square = np.array([[0.0, 0], [1, 0], [0, 1], [1, 1]])
  >>> plane_evidence._hull_contains(square, np.array([[0.5, 0.5], [2.0, 0.5]])).tolist()
  [True, False]
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from scoopjax.model import geometry
from scoopjax.perception.planes import frame_along, subsample
from scoopjax.perception.types import Plane


def _fit_circle(q: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic least-squares circle (centre (2,), radius) through (K, 2) points."""
    A = np.c_[2 * q, np.ones(len(q))]
    sol, *_ = np.linalg.lstsq(A, np.sum(q * q, axis=1), rcond=None)
    c = sol[:2]
    return c, float(np.sqrt(max(sol[2] + c @ c, 0.0)))


def _hidden_side(O: np.ndarray, up: np.ndarray, cfg) -> np.ndarray:
    """(V, 3) points completing the target's unseen side: in each slice across ``up`` whose points
    fit a circle well over a wide enough arc, the circle's uncovered 10° bins (round objects are round
    behind too). Slices that fit no circle (flat faces, irregular shapes) add nothing."""
    if len(O) < cfg.hidden_side.circle_min_points:
        return np.zeros((0, 3))
    F = frame_along(up, O)
    h = O @ up
    q = O @ F.T
    b = np.floor((h - h.min()) / cfg.hidden_side.slice_height).astype(int)
    order = np.argsort(b, kind="stable")
    cuts = np.flatnonzero(np.diff(b[order])) + 1
    out = []
    bins = np.arange(36)
    ang = (bins + 0.5) * np.pi / 18
    for sl in np.split(order, cuts):
        if len(sl) < cfg.hidden_side.circle_min_points:
            continue
        qs = q[sl]
        c, R = _fit_circle(qs)
        for _ in range(2):
            r = np.abs(np.linalg.norm(qs - c, axis=1) - R)
            inl = r < cfg.hidden_side.circle_tol
            if inl.sum() < cfg.hidden_side.circle_min_points:
                break
            c, R = _fit_circle(qs[inl])
        r = np.abs(np.linalg.norm(qs - c, axis=1) - R)
        inl = r < cfg.hidden_side.circle_tol
        if (inl.sum() < max(cfg.hidden_side.circle_min_points, cfg.hidden_side.circle_min_inliers * len(sl))
                or not 0.005 < R < cfg.target.max_object_extent / 2
                or np.sqrt(np.mean(r[inl] ** 2)) > cfg.hidden_side.circle_rms):
            continue
        a = np.arctan2(qs[inl, 1] - c[1], qs[inl, 0] - c[0])
        seen = np.zeros(36, dtype=bool)
        seen[(np.floor((a % (2 * np.pi)) / (np.pi / 18)).astype(int)) % 36] = True
        if 10.0 * seen.sum() < cfg.hidden_side.circle_min_arc_deg:
            continue
        hid = ang[~seen]
        pts2 = c + R * np.c_[np.cos(hid), np.sin(hid)]
        hz = float(np.median(h[sl]))
        out.append(pts2 @ F + hz * up)
    return np.concatenate(out) if out else np.zeros((0, 3))


def _hull_contains(pts2: np.ndarray, query2: np.ndarray) -> np.ndarray:
    """(Q,) whether each (Q, 2) point lies in the convex hull of (K, 2) points."""
    if len(pts2) < 4 or not len(query2):
        return np.zeros(len(query2), dtype=bool)
    try:
        eq = ConvexHull(pts2).equations  # (F, 3): a · x + b ≤ 0 inside
    except Exception:  # degenerate (collinear) extent
        return np.zeros(len(query2), dtype=bool)
    return np.all(query2 @ eq[:, :2].T + eq[:, 2] <= 1e-9, axis=1)


def evidence(rng, P, O, group, models, up, cfg):
    """The detected planes with their contact evidence and kinds, and the ``up`` direction used.

    Args:
      rng: the seeded generator; P: (N, 3) points (m); O: (M, 3) the target's points;
      group: (N,) plane index or −1; models: [(normal, offset), ...]; up: optional (3,)
      anti-gravity direction (default: from the planes the target touches); cfg: tolerances.

    Returns:
      ``([(model index, Plane), ...] in detection order, (3,) unit up)``.

    Example:
      >>> from scoopjax.perception.planes import rng_from
      >>> from scoopjax.perception.config import SegmentConfig
      >>> g, s = np.linspace(-0.2, 0.2, 41), np.linspace(-0.03, 0.03, 7)
      >>> table = np.stack(np.meshgrid(g, g, [0.0]), -1).reshape(-1, 3)
      >>> side = np.stack(np.meshgrid(s, [-0.03], s + 0.03), -1).reshape(-1, 3)  # a face standing on it
      >>> P = np.concatenate([table, side])
      >>> group = np.r_[np.zeros(len(table), int), -np.ones(len(side), int)]
      >>> planes, up = evidence(rng_from(0), P, side, group, [(np.array([0.0, 0, 1]), 0.0)], None, SegmentConfig())
      >>> [(k, p.kind, p.touches) for k, p in planes], up.tolist()
      ([(0, 'table', True)], [0.0, 0.0, 1.0])
    """
    kept = [k for k in range(len(models)) if np.sum(group == k) >= cfg.clusters.min_cluster_points]
    Osub = O[subsample(rng, np.arange(len(O)), 2000)]
    rows = []
    for k in kept:
        n, d = models[k]
        pts = P[group == k]
        pts = pts if len(pts) <= 20_000 else pts[rng.choice(len(pts), 20_000, replace=False)]
        s = O @ n - d
        near = np.flatnonzero(np.abs(s) < cfg.contact.contact_tol)
        cp = 0
        if len(near):
            dist, _ = cKDTree(pts).query(O[near], distance_upper_bound=cfg.contact.support_radius)
            cp = int(np.isfinite(dist).sum())
        gap = float(np.percentile(s, 2)) if len(s) else float("inf")
        F = geometry.plane_axes_np(n)
        sub = pts[subsample(rng, np.arange(len(pts)), 3000)]
        ext2 = sub @ F.T
        reach = len(near) >= cfg.contact.min_contact_points and gap < cfg.contact.contact_tol and \
            np.mean(_hull_contains(ext2, Osub @ F.T)) >= cfg.contact.min_overlap
        rows.append(dict(k=k, n=n, d=float(d), count=int(np.sum(group == k)), cp=cp, gap=gap, F=F,
                         ext2=ext2, sub=sub, reach=reach,
                         visible=cp >= cfg.contact.min_contact_points and gap < cfg.contact.contact_tol,
                         cuts=gap < -cfg.contact.max_penetration))
    if up is None:  # the largest plane the target visibly touches (its support), else the largest
        touch = [r for r in rows if r["visible"] and not r["cuts"]] or rows
        up = max(touch, key=lambda r: r["count"])["n"] if touch else np.array([0.0, 0.0, 1.0])
    up = np.asarray(up, dtype=float)
    up = up / np.linalg.norm(up)
    cos_a, sin_a = np.cos(np.radians(cfg.contact.up_angle_deg)), np.sin(np.radians(cfg.contact.up_angle_deg))
    for r in rows:
        a = float(r["n"] @ up)
        r["orient"] = "up" if a > cos_a else "vertical" if abs(a) < sin_a else "other"

    # support: the nearest up-facing plane under the target's centre that it does not cut
    centre = O.mean(0) if len(O) else np.zeros(3)
    below = [r for r in rows if r["orient"] == "up" and not r["cuts"]
             and _hull_contains(r["ext2"], (centre @ r["F"].T)[None])[0]]
    support = min(below, key=lambda r: r["gap"]) if below else None

    # the hidden side: completed slices, evidence for vertical planes inside their visible extent
    V = _hidden_side(O, up, cfg)
    for r in rows:
        r["hcp"] = 0
        if r["orient"] == "vertical" and len(V):
            s = V @ r["n"] - r["d"]
            near = np.abs(s) < cfg.contact.contact_tol
            if near.any():
                r["hcp"] = int(_hull_contains(r["ext2"], V[near] @ r["F"].T).sum())

    if len(O) > 1:
        q = Osub - Osub.mean(0)
        t_ext = float(np.ptp(q @ np.linalg.svd(q, full_matrices=False)[2][0]))
    else:
        t_ext = 0.0
    _kinds(rows, up, support, cfg, t_ext)
    out = []
    for r in rows:
        shadowed = support is not None and r is not support and r["orient"] == "up" \
            and r["d"] / (r["n"] @ up) < support["d"] / (support["n"] @ up) - cfg.edges.layer_tol  # under it
        evidence = ""
        if not r["cuts"] and not shadowed:
            if r["visible"]:
                evidence = "visible"
            elif r is support and r["gap"] < cfg.contact.support_gap:
                evidence = "support"
            elif r["hcp"] >= cfg.contact.min_contact_points:
                evidence = "hidden side"
            elif r["reach"]:
                evidence = "extent"
        out.append((r["k"], Plane(r["n"], r["d"], r["count"], r["cp"], r["gap"], bool(evidence),
                                  r["kind"], evidence, r["hcp"])))
    return out, up


def _kinds(rows, up, support, cfg, target_extent: float = 0.0) -> None:
    """Set each row's "kind" from its orientation against ``up`` and its role among the planes.

    The target's support (the nearest up-facing plane under it) is the table, and up-facing planes
    below it are floors: a floor in view does not make the real table a box floor (issue 27).
    The support is a box floor only when it is enclosed: vertical planes that face another one,
    stand on it, end at a rim (an up-facing plane above it) or back onto a box wall are box walls,
    and at least two of them face each other or one ends at a rim; the table is then the lowest
    up-facing plane above the floors' level under the box. A box wall is wider than the target
    (``target_extent``, m): a narrower vertical plane standing on the support is an object's face. Without a support the lowest up-facing
    plane is the table. Other vertical planes are walls when their visible extent reaches
    ``wall_min_extent`` and object faces when not; everything else is "other".
    """
    height = {i: r["d"] / (r["n"] @ up) for i, r in enumerate(rows) if r["orient"] == "up"}
    s_i = rows.index(support) if support is not None else None
    box = set()
    enclosed = False
    if s_i is not None and any(h < height[s_i] - cfg.edges.layer_tol for h in height.values()):
        h_floor = height[s_i]
        rims = [h for i, h in height.items() if h > h_floor + cfg.contact.contact_tol]
        vert = [i for i, r in enumerate(rows) if r["orient"] == "vertical"]

        def side(a, b):
            """Median signed distance of plane a's points to plane b."""
            return float(np.median(rows[a]["sub"] @ rows[b]["n"] - rows[b]["d"]))

        strong = 0
        for i in vert:
            h = rows[i]["sub"] @ up
            lo, hi = np.percentile(h, 1), np.percentile(h, 99)
            faces = any(rows[i]["n"] @ rows[j]["n"] < -0.9 and side(i, j) > 0 and side(j, i) > 0 for j in vert)
            rim = any(abs(hi - h) < cfg.contact.contact_tol for h in rims)
            e = np.percentile(rows[i]["ext2"], 99, axis=0) - np.percentile(rows[i]["ext2"], 1, axis=0)
            if e.max() <= target_extent:
                continue  # a container's wall is wider than what it holds: this is an object's face
            if faces or abs(lo - h_floor) < cfg.contact.contact_tol or rim:
                box.add(i)
                strong += bool(faces or rim)
        for i in vert:  # the outer face of a box wall, back to back with its inner face
            if i not in box and any(rows[i]["n"] @ rows[j]["n"] < -0.9 and -0.03 < side(i, j) < 0 for j in box):
                box.add(i)
        enclosed = strong >= 1 and len(box) >= 2
        if not enclosed:
            box = set()
    if s_i is not None and not enclosed:
        table = s_i
    else:
        table = min(height, key=height.get) if height else None
    inside = enclosed
    h_table = height.get(table) if table is not None else None
    for i, r in enumerate(rows):
        if i == table:
            r["kind"] = "table"
        elif inside and r is support:
            r["kind"] = "box_floor"
        elif i in box:
            r["kind"] = "box_wall"
        elif r["orient"] == "up" and h_table is not None and height[i] < h_table - cfg.contact.contact_tol:
            r["kind"] = "floor"
        elif r["orient"] == "vertical":
            e = np.percentile(r["ext2"], 99, axis=0) - np.percentile(r["ext2"], 1, axis=0)
            r["kind"] = "wall" if e.max() >= cfg.contact.wall_min_extent else "object_face"
        else:
            r["kind"] = "other"
