"""Plane fitting for the scene segmentation: RANSAC, least squares, in-plane frames.

Host-side numpy helpers of ``scoopjax.perception.segment`` (step 1, "Planes"): a batched RANSAC whose
hypotheses are scored on a subsample and refined by least squares on the inliers, the split of
points shared by two planes' inlier bands, the orthonormal in-plane axes of a plane, and the
seeded sampling every stage uses. They are private to the segmentation (the names start with an
underscore); ``scoopjax.perception.segment`` is the public entry point.

Frames and units: the input cloud's frame, metres; planes are (unit normal, offset) with
normal · x = offset on the plane.

Example:
  >>> from scoopjax.perception import planes
  >>> n, d = planes._fit_plane(np.array([[0.0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]]))
  >>> round(abs(float(n[2])), 6), round(abs(d), 6)
  (1.0, 1.0)
"""

from __future__ import annotations

import numpy as np

from scoopjax.perception.types import SegmentConfig


def _fit_plane(X: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane (unit normal, offset) through (K, 3) points."""
    c = X.mean(0)
    _, _, vt = np.linalg.svd(X - c, full_matrices=False)
    n = vt[2]
    return n, float(n @ c)


def _ransac(rng: np.random.Generator, X: np.ndarray, thr: np.ndarray, cfg: SegmentConfig):
    """Best plane of (K, 3) points with per-point thresholds: (normal, offset, inlier mask)."""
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
        nb, db = _fit_plane(fit)
    return nb, db, np.abs(X @ nb - db) < thr


def _rng_from(key) -> np.random.Generator:
    """A numpy Generator from an int seed, a jax key or None (seed 0)."""
    if key is None:
        return np.random.default_rng(0)
    if isinstance(key, (int, np.integer)):
        return np.random.default_rng(int(key))
    import jax
    import jax.numpy as jnp

    data = jax.random.key_data(key) if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else key
    return np.random.default_rng(np.asarray(data, dtype=np.uint32).ravel())


def _sub(rng: np.random.Generator, idx: np.ndarray, m: int) -> np.ndarray:
    """At most m of the indices ``idx`` (random, without replacement)."""
    return idx if len(idx) <= m else rng.choice(idx, m, replace=False)


def _frame(n: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes of a plane with unit normal n."""
    e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])


def _frame_along(n: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(2, 3) in-plane axes of a plane with unit normal n that follow (K, 3) points Q: the first is
    their principal direction in the plane (sign fixed by the third moment), so that rasters and
    angle bins built on it move with the scene (rigid-motion invariant)."""
    F = _frame(n)
    q = (Q - Q.mean(0)) @ F.T
    if len(q) < 2:
        return F
    _, vec = np.linalg.eigh(q.T @ q)
    e1 = vec[:, 1] @ F
    if np.sum(((Q - Q.mean(0)) @ e1) ** 3) < 0:
        e1 = -e1
    return np.stack([e1, np.cross(n, e1)])


def _reassign(X: np.ndarray, label: np.ndarray, models, thr: np.ndarray) -> np.ndarray:
    """(K,) plane of each point of X (−1 stays −1): the plane with the smallest residual among those
    whose inlier band (``thr``) holds it, so that edges shared by two planes are split between them."""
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
