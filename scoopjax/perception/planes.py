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
from scoopjax.perception.types import SegmentConfig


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
    _, _, vt = np.linalg.svd(X - c, full_matrices=False)
    n = vt[2]
    return n, float(n @ c)


def ransac(rng: np.random.Generator, X: np.ndarray, thr: np.ndarray, cfg: SegmentConfig):
    """Best plane of (K, 3) points with per-point thresholds: (normal, offset, inlier mask).

    ``cfg.ransac_hypotheses`` planes through random point triples of a subsample of
    ``cfg.ransac_sample`` points are scored there; the best is refined twice by least squares on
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
    m = min(cfg.ransac_sample, len(X))
    s = rng.choice(len(X), size=m, replace=False)
    S, ts = X[s], thr[s]
    tri = rng.integers(0, m, size=(cfg.ransac_hypotheses, 3))
    a, b, c = S[tri[:, 0]], S[tri[:, 1]], S[tri[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    good = ln > 1e-9
    n = n[good] / ln[good, None]
    d = np.einsum("ij,ij->i", n, a[good])
    score = (np.abs(S @ n.T - d) < ts[:, None]).sum(0)
    k = int(np.argmax(score))
    nb, db = n[k], d[k]
    for _ in range(2):
        inl = np.abs(X @ nb - db) < thr
        if inl.sum() < 3:
            break
        fit = X[inl]
        if len(fit) > 50_000:
            fit = fit[rng.choice(len(fit), 50_000, replace=False)]
        nb, db = fit_plane(fit)
    return nb, db, np.abs(X @ nb - db) < thr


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
