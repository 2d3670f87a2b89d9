"""Plane fitting for the scene segmentation: RANSAC, least squares, in-plane frames.

Host-side numpy helpers of ``scoopjax.perception.segment`` (step 1, "Planes"): a batched RANSAC whose
hypotheses are scored on a subsample and refined by least squares on the inliers, the split of
points shared by two planes' inlier bands, the orthonormal in-plane axes of a plane, and the
seeded sampling every stage uses. They are the segmentation's stages, public so that its sibling
modules share them (no module reaches into another's private names); ``scoopjax.perception.segment``
is the entry point users call. The in-plane axes themselves are ``scoopjax.model.geometry``'s
(the plane frame's one home).

Frames and units: the input cloud's frame, metres; planes are (unit normal, offset) with
normal · x = offset on the plane.

Example:
  >>> from scoopjax.perception import planes
  >>> n, d = planes.fit_plane(np.array([[0.0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]]))
  >>> round(abs(float(n[2])), 6), round(abs(d), 6)
  (1.0, 1.0)
"""

from __future__ import annotations

import numpy as np

from scoopjax.model import geometry
from scoopjax.perception.config import SegmentConfig


def fit_plane(X: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane (unit normal, offset) through (K, 3) points.

    Args:
      X: (K, 3) points, K ≥ 3 (m).

    Returns:
      ``(n, d)``: (3,) unit normal (sign arbitrary) and offset with n·x = d on the plane (m).

    Example:
      >>> n, d = fit_plane(np.array([[0.0, 0, 2], [1, 0, 2], [0, 1, 2], [1, 1, 2]]))
      >>> round(abs(float(n[2])), 6), round(abs(d), 6)
      (1.0, 2.0)
    """
    c = X.mean(0)
    Q = X - c
    _, vec = np.linalg.eigh(Q.T @ Q)  # the 3 × 3 scatter: its least eigenvector is the SVD's, ~10× cheaper
    n = vec[:, 0]
    return n, float(n @ c)


def best_triple_plane(S: np.ndarray, tri: np.ndarray, thr: np.ndarray, min_cross: float) -> tuple[np.ndarray, float]:
    """The plane through a triple of ``S`` that holds the most points of ``S`` within ``thr``.

    The scoring step of :func:`ransac` (and of ``noise.estimate_sigma_1m``'s dominant plane).

    Args:
      S: (m, 3) points (m).
      tri: (H, 3) int indices into ``S``, one triple per hypothesis.
      thr: (m,) inlier thresholds (m).
      min_cross: triples whose edge cross product is not longer than this (m²) are degenerate
        and skipped.

    Returns:
      ``(n, d)``: (3,) unit normal and offset (m) of the best hypothesis.

    Example:
      >>> S = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0], [0, 0, 1.0]])
      >>> n, d = best_triple_plane(S, np.array([[0, 1, 2], [0, 1, 4]]), np.full(5, 1e-3), 1e-9)
      >>> np.abs(n).round(3).tolist(), round(float(d), 3)
      ([0.0, 0.0, 1.0], 0.0)
    """
    a, b, c = S[tri[:, 0]], S[tri[:, 1]], S[tri[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    good = ln > min_cross
    n = n[good] / ln[good, None]
    d = np.einsum("ij,ij->i", n, a[good])
    k = int(np.argmax((np.abs(S @ n.T - d) < thr[:, None]).sum(0)))
    return n[k], d[k]


def ransac(rng: np.random.Generator, X: np.ndarray, thr: np.ndarray, cfg: SegmentConfig):
    """Best plane of (K, 3) points with per-point thresholds: (normal, offset, inlier mask).

    ``cfg.planes.ransac_hypotheses`` planes through random point triples of a subsample of
    ``cfg.planes.ransac_sample`` points are scored there; the best is refined twice by least squares on
    its inliers over all points.

    Args:
      rng: the seeded generator (:func:`rng_from`).
      X: (K, 3) points (m).
      thr: (K,) inlier thresholds (m).
      cfg: the tolerances.

    Returns:
      ``(n, d, inliers)``: (3,) unit normal, offset (m), (K,) bool.

    Example:
      >>> X = np.random.default_rng(0).normal(size=(200, 3)) * [0.1, 0.1, 0.001]  # a noisy z = 0
      >>> n, d, inl = ransac(np.random.default_rng(0), X, np.full(200, 0.005), SegmentConfig())
      >>> round(abs(float(n[2])), 2), int(inl.sum())
      (1.0, 200)
    """
    m = min(cfg.planes.ransac_sample, len(X))
    s = rng.choice(len(X), size=m, replace=False)
    S, ts = X[s], thr[s]
    tri = rng.integers(0, m, size=(cfg.planes.ransac_hypotheses, 3))
    nb, db = best_triple_plane(S, tri, ts, min_cross=1e-9)
    for _ in range(2):
        inl = np.abs(X @ nb - db) < thr
        if inl.sum() < 3:
            break
        fit = X[inl]
        if len(fit) > 50_000:
            fit = fit[rng.choice(len(fit), 50_000, replace=False)]
        nb, db = fit_plane(fit)
    return nb, db, np.abs(X @ nb - db) < thr


def refit_core(Y: np.ndarray, sig: np.ndarray, n: np.ndarray, d: float, cfg: SegmentConfig,
               iterations: int = 10) -> tuple[np.ndarray, float]:
    """Least-squares plane through the core of a plane's band, iterated from (n, d).

    The core is the points within 2 σ(r) (+ ``cfg.planes.min_thr`` / 2) of the current plane: the bulk of
    a plane's own points, while points of another surface crossing the wider inlier band (an
    object's edge at a wall, the corner with a neighbouring plane) sit mostly outside it and stop
    pulling the fit. Each refit takes the core of the previous plane, until the plane moves by
    less than 1e-4 rad and 1e-5 m (far below the depth noise) or after ``iterations`` refits: from a
    start tilted by a few degrees the core moves a little each time. The normal keeps the
    orientation of ``n``.

    Args:
      Y: (K, 3) candidate points (m); sig: (K,) their depth-noise σ(r) (m);
      n: (3,) unit normal and d: offset (m) to start from; cfg: the tolerances;
      iterations: the most refits.

    Returns:
      ``(n, d)``: the refined unit normal and offset (m); the input when fewer than 3 points are in
      the core.

    Example:
      >>> rng = np.random.default_rng(0)
      >>> Y = np.c_[rng.uniform(-0.2, 0.2, (400, 2)), rng.normal(0, 0.001, 400)]  # z = 0, σ = 1 mm
      >>> n, d = refit_core(Y, np.full(400, 0.001), np.array([0.0, 0.03, 1.0]) / np.hypot(0.03, 1.0), 0.0,
      ...                   SegmentConfig())  # from a plane tilted by 1.7°
      >>> round(float(n[2]), 4), abs(d) < 1e-3
      (1.0, True)
    """
    for _ in range(iterations):
        core = np.abs(Y @ n - d) < 2.0 * sig + 0.5 * cfg.planes.min_thr
        if core.sum() < 3:
            break
        n2, d2 = fit_plane(Y[core])
        n2, d2 = (n2, d2) if n2 @ n > 0 else (-n2, -d2)
        done = np.linalg.norm(n2 - n) < 1e-4 and abs(d2 - d) < 1e-5
        n, d = n2, d2
        if done:
            break
    return n, d


def rng_from(key) -> np.random.Generator:
    """A numpy Generator from an int seed, a jax key or None (seed 0).

    Args:
      key: None, an int, or a jax PRNG key (typed or raw uint32).

    Returns:
      A ``numpy.random.Generator`` seeded from it.

    Example:
      >>> bool(rng_from(None).integers(100) == rng_from(0).integers(100))
      True
    """
    if key is None:
        return np.random.default_rng(0)
    if isinstance(key, (int, np.integer)):
        return np.random.default_rng(int(key))
    import jax
    import jax.numpy as jnp

    data = jax.random.key_data(key) if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else key
    return np.random.default_rng(np.asarray(data, dtype=np.uint32).ravel())


def subsample(rng: np.random.Generator, idx: np.ndarray, m: int) -> np.ndarray:
    """At most m of the indices ``idx`` (random, without replacement).

    Args:
      rng: the generator; idx: (K,) indices; m: the most to keep.

    Returns:
      ``idx`` itself when K ≤ m, else m of its entries.

    Example:
      >>> len(subsample(rng_from(0), np.arange(10), 3)), subsample(rng_from(0), np.arange(2), 3).tolist()
      (3, [0, 1])
    """
    return idx if len(idx) <= m else rng.choice(idx, m, replace=False)


def frame_along(n: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(2, 3) in-plane axes of a plane with unit normal n that follow (K, 3) points Q: the first is
    their principal direction in the plane (sign fixed by the third moment), so that rasters and
    angle bins built on it move with the scene (rigid-motion invariant).

    Args:
      n: (3,) unit plane normal; Q: (K, 3) points (m).

    Returns:
      (2, 3) orthonormal rows spanning the plane.

    Example:
      >>> Q = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [1.0, 0, 0]])  # along x, skewed to +x
      >>> (frame_along(np.array([0.0, 0, 1]), Q) + 0.0).tolist()
      [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    F = geometry.plane_axes_np(n)
    q = (Q - Q.mean(0)) @ F.T
    if len(q) < 2:
        return F
    _, vec = np.linalg.eigh(q.T @ q)
    e1 = vec[:, 1] @ F
    if np.sum(((Q - Q.mean(0)) @ e1) ** 3) < 0:
        e1 = -e1
    return np.stack([e1, np.cross(n, e1)])


def reassign(X: np.ndarray, label: np.ndarray, models, thr: np.ndarray) -> np.ndarray:
    """(K,) plane of each point of X (−1 stays −1): the plane with the smallest residual among those
    whose inlier band (``thr``) holds it, so that edges shared by two planes are split between them.

    Args:
      X: (K, 3) points (m); label: (K,) plane index or −1; models: [(normal, offset), ...];
      thr: (K,) inlier band half-widths (m).

    Returns:
      (K,) the new plane indices.

    Example:
      >>> table, wall = (np.array([0.0, 0, 1]), 0.0), (np.array([1.0, 0, 0]), 0.5)
      >>> X = np.array([[0.499, 0, 0.005], [0.2, 0, 0.001]])  # the first lies nearer the wall
      >>> reassign(X, np.array([0, 0]), [table, wall], np.full(2, 0.01)).tolist()
      [1, 0]
    """
    on = np.flatnonzero(label >= 0)
    if len(models) < 2 or not len(on):
        return label
    N = np.stack([m[0] for m in models])
    D = np.array([m[1] for m in models])
    res = np.abs(X[on] @ N.T - D)
    res = np.where(res < thr[on, None], res, np.inf)
    res[np.arange(len(on)), label[on]] = np.minimum(res[np.arange(len(on)), label[on]], thr[on])
    out = label.copy()
    out[on] = np.argmin(res, axis=1)
    return out


def cede_edges(X: np.ndarray, label: np.ndarray, patch: np.ndarray, models, thr: np.ndarray,
               fraction: float) -> np.ndarray:
    """(K,) plane of each point after patches lying in another plane's band are given to that plane.

    A patch of plane a of which at least ``fraction`` of the points also lie in plane b's inlier
    band is the strip where b's surface crosses a's band (within a few σ of both planes, so within
    a few σ / sin(angle) of their intersection line): depth cannot tell the two surfaces apart
    there, and the strip is b's surface (e.g. a box wall's plane, extended past the box, meeting the
    table beyond it). It goes to the plane b holding most of it in its band.

    Args:
      X: (K, 3) points (m); label: (K,) plane index or −1; patch: (K,) patch id of each plane
      point or −1 (:func:`scoopjax.perception.cluster.components`); models: [(normal, offset), ...];
      thr: (K,) inlier band half-widths (m); fraction: the share of a patch that must lie in the
      other band.

    Returns:
      (K,) the new plane indices (patch ids are stale where a label changed).

    Example:
      >>> table, wall = (np.array([0.0, 0, 1]), 0.0), (np.array([0.0, -1, 0]), -0.2)
      >>> X = np.array([[0.5, 0.2005, 0.001], [0.51, 0.1995, -0.001], [0.0, 0.2, 0.1], [0.0, 0.2, 0.11]])
      >>> cede_edges(X, np.array([1, 1, 1, 1]), np.array([0, 0, 1, 1]), [table, wall], np.full(4, 0.005),
      ...            0.9).tolist()  # the strip on the table at the wall's foot line goes to the table
      [0, 0, 1, 1]
    """
    on = np.flatnonzero((label >= 0) & (patch >= 0))
    if len(models) < 2 or not len(on):
        return label
    N = np.stack([m[0] for m in models])
    D = np.array([m[1] for m in models])
    inb = np.abs(X[on] @ N.T - D) < thr[on, None]  # (L, M)
    inb[np.arange(len(on)), label[on]] = False  # only the other planes' bands
    pid = patch[on]
    size = np.bincount(pid)
    i, m = np.nonzero(inb)  # few: most points lie in their own band only
    share = np.bincount(pid[i] * len(models) + m, minlength=len(size) * len(models)).reshape(len(size), -1)
    share = share / np.maximum(size, 1)[:, None]  # (patches, M)
    best = np.argmax(share, axis=1)
    cede = share[np.arange(len(size)), best] >= fraction
    out = label.copy()
    move = cede[pid]
    out[on[move]] = best[pid[move]]
    return out
