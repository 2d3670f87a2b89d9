"""Grasp matrix and Grasp Isotropy Index, exactly as SynGrasp defines them (one grasp in).

``SGgraspMatrix`` / ``SGselectionMatrix`` conventions (``docs/model.md``, SynGrasp): for contacts c_i and the
object centre o, r_i = (c_i − o) / length_unit and

    G̃ = [ I₃ … I₃ | 0 … 0 ; S(r₁) … S(rₙ) | I₃ … I₃ ]   (6 × 6n, wrench = [force; moment])

with S(r) f = r × f. Hard-finger contacts keep the 3 force columns of each contact; soft-finger
contacts also keep the moment about the normal ([0; n_i]). Masked contacts become zero columns,
which leaves the singular values unchanged, so fixed-size padded contact arrays reproduce
variable-size SynGrasp results exactly.
"""

from __future__ import annotations

from typing import Literal

import jax
import jax.numpy as jnp

from scoopjax.types import Array

RANK_TOL = 1e-5
"""G counts as rank-deficient (GII = 0) when σmin ≤ RANK_TOL · σmax (float32 SVD noise ≈ 1e-7)."""


def skew(r: Array) -> Array:
    """Cross-product matrices S(r) with S(r) f = r × f (the moment rows of the grasp matrix).

    Args:
      r: (..., 3) vectors (any frame and unit).

    Returns:
      (..., 3, 3) skew-symmetric matrices, same frame and unit as ``r``.

    Example:
      >>> import jax.numpy as jnp
      >>> S = skew(jnp.array([1.0, 0.0, 0.0]))
      >>> (S @ jnp.array([0.0, 1.0, 0.0])).tolist()  # x × y = z
      [0.0, 0.0, 1.0]
      >>> skew(jnp.zeros((5, 3))).shape
      (5, 3, 3)
    """
    z = jnp.zeros_like(r[..., 0])
    return jnp.stack(
        [
            jnp.stack([z, -r[..., 2], r[..., 1]], -1),
            jnp.stack([r[..., 2], z, -r[..., 0]], -1),
            jnp.stack([-r[..., 1], r[..., 0], z], -1),
        ],
        -2,
    )


def grasp_matrix(
    points: Array,
    normals: Array,
    center: Array,
    *,
    mask: Array | None = None,
    contact_type: Literal["hard", "soft"] = "hard",
    length_unit: float | Array = 1e-3,
) -> Array:
    """SynGrasp's grasp matrix G for n contacts.

    Args:
      points: (n, 3) contact positions (m, any frame).
      normals: (n, 3) contact normals, same frame, pointing into the object (used by soft finger).
      center: (3,) object reference point (m, same frame).
      mask: optional (n,) bool; absent contacts give zero columns.
      contact_type: ``"hard"`` (3 columns per contact, force columns first) or ``"soft"`` (also the
        torsional moment about the normal: 3n force columns, then n moment columns).
      length_unit: length unit of the moment rows (m); 1e-3 reproduces SynGrasp's millimetres.

    Returns:
      (6, 3n) for hard finger or (6, 4n) for soft finger, in ``length_unit``.

    Example:
      >>> import jax.numpy as jnp
      >>> p = jnp.array([[1.0, 0, 0], [-0.5, 0.866025, 0], [-0.5, -0.866025, 0]])
      >>> G = grasp_matrix(p, -p, jnp.zeros(3), length_unit=1.0)
      >>> G.shape, round(float(gii(G)), 4)
      ((6, 9), 0.7071)
    """
    points = jnp.asarray(points, jnp.float32)
    n = points.shape[0]
    r = (points - jnp.asarray(center, jnp.float32)) / length_unit
    w = jnp.ones(n, jnp.float32) if mask is None else jnp.asarray(mask).astype(jnp.float32)
    force = jnp.tile(jnp.eye(3, dtype=jnp.float32), (1, n)) * jnp.repeat(w, 3)[None, :]
    moment = jnp.concatenate(list(skew(r) * w[:, None, None]), axis=1) if n else jnp.zeros((3, 0))
    G = jnp.concatenate([force, moment], axis=0)  # (6, 3n)
    if contact_type == "hard":
        return G
    if contact_type == "soft":
        nrm = jnp.asarray(normals, jnp.float32) * w[:, None]
        tors = jnp.concatenate([jnp.zeros((3, n), jnp.float32), nrm.T], axis=0)  # (6, n)
        return jnp.concatenate([G, tors], axis=1)
    raise ValueError(f"contact_type must be 'hard' or 'soft', got {contact_type!r}")


JACOBI_SWEEPS = 6
"""Sweeps of the one-sided Jacobi SVD in :func:`singular_values` (float32 converges in ~5)."""


def _round_robin(n: int) -> list[tuple[list[int], list[int]]]:
    """Rounds of disjoint index pairs covering every pair of ``n`` (even) items once (circle method)."""
    idx = list(range(n))
    rounds = []
    for _ in range(n - 1):
        rounds.append(([idx[i] for i in range(n // 2)], [idx[n - 1 - i] for i in range(n // 2)]))
        idx = [idx[0], idx[-1]] + idx[1:-1]
    return rounds


def _jacobi_rows(A: Array, ncols: int) -> Array:
    """Rotate row pairs of (6, k) ``A`` until its first ``ncols`` columns have orthogonal rows.

    One-sided (Hestenes) Jacobi: each of the 5 rounds of a sweep rotates three disjoint row pairs
    (the rotation is chosen from the first ``ncols`` columns and applied to all k), for
    :data:`JACOBI_SWEEPS` sweeps.
    """
    rounds = _round_robin(6)
    tiny = jnp.finfo(jnp.float32).tiny

    def sweep(_, A):
        for p, q in rounds:
            # Static row slices and one stacked reduction: on XLA:CPU a gather with constant indices
            # and each small reduction is its own kernel, run 5 × JACOBI_SWEEPS times.
            P, Q = jnp.stack([A[i] for i in p]), jnp.stack([A[i] for i in q])
            Pg, Qg = P[:, :ncols], Q[:, :ncols]
            abg = jnp.sum(jnp.concatenate([Pg * Pg, Qg * Qg, Pg * Qg]), axis=1, keepdims=True)  # (9, 1)
            a, b, g = abg[0:3], abg[3:6], abg[6:9]
            rot = jnp.abs(g) > 1e-12 * jnp.sqrt(a * b) + tiny
            zeta = (b - a) / (2.0 * jnp.where(rot, g, 1.0))
            t = jnp.where(zeta >= 0, 1.0, -1.0) / (jnp.abs(zeta) + jnp.sqrt(1.0 + zeta * zeta))
            c = jnp.where(rot, 1.0 / jnp.sqrt(1.0 + t * t), 1.0)
            sn = jnp.where(rot, c * t, 0.0)
            Pn, Qn = c * P - sn * Q, sn * P + c * Q
            row = {i: Pn[j] for j, i in enumerate(p)} | {i: Qn[j] for j, i in enumerate(q)}
            A = jnp.stack([row[i] for i in range(6)])
        return A

    return jax.lax.fori_loop(0, JACOBI_SWEEPS, sweep, A)


def _pad6(G: Array) -> Array:
    A = jnp.asarray(G, jnp.float32)
    if A.shape[-1] < 6:  # pad with zero columns: the singular values do not change
        A = jnp.concatenate([A, jnp.zeros((6, 6 - A.shape[-1]), A.dtype)], axis=1)
    return A


def singular_values(G: Array) -> Array:
    """(6,) singular values of a (6, m) grasp matrix, descending (zeros where m < 6).

    One-sided (Hestenes) Jacobi on the six rows, written in plain JAX: rows are rotated in pairs
    until they are orthogonal, when their norms are the singular values. Small singular values
    come out with relative accuracy (unlike eigenvalues of G Gᵀ), it vmaps into elementwise
    code, and it calls no LAPACK kernel, so it runs on any device and under any sharding.

    Args:
      G: (6, m) matrix (a grasp matrix, any length unit); m < 6 is padded with zero columns.

    Returns:
      (6,) singular values, descending, in the units of ``G`` (accurate to ~5e-7 of σmax in
      float32 after :data:`JACOBI_SWEEPS` sweeps).

    Example:
      >>> import jax.numpy as jnp
      >>> G = jnp.diag(jnp.array([3.0, 2.0, 1.0, 0.5, 0.25, 0.125]))
      >>> [round(float(v), 4) for v in singular_values(G)]
      [3.0, 2.0, 1.0, 0.5, 0.25, 0.125]
    """
    A = _pad6(G)
    A = _jacobi_rows(A, A.shape[1])
    return -jnp.sort(-jnp.sqrt(jnp.sum(A * A, axis=1)))


def svd(G: Array) -> tuple[Array, Array, Array]:
    """Thin SVD ``G = U diag(s) Vt`` of a (6, m ≥ 6) matrix by the same Jacobi (no LAPACK).

    Args:
      G: (6, m) matrix, m ≥ 6.

    Returns:
      ``(U, s, Vt)``: (6, 6) orthogonal, (6,) descending singular values, (6, m) with orthonormal
      rows (a zero row where s = 0).

    Example:
      >>> import jax.numpy as jnp
      >>> G = jnp.arange(36.0).reshape(6, 6) % 7 + jnp.eye(6)
      >>> U, s, Vt = svd(G)
      >>> bool(jnp.allclose(U @ jnp.diag(s) @ Vt, G, atol=1e-4))
      True
    """
    A = jnp.asarray(G, jnp.float32)
    m = A.shape[1]
    B = _jacobi_rows(jnp.concatenate([A, jnp.eye(6, dtype=A.dtype)], axis=1), m)
    rows, J = B[:, :m], B[:, m:]  # J G = rows, J orthogonal
    s = jnp.sqrt(jnp.sum(rows * rows, axis=1))
    order = jnp.argsort(-s)
    s = s[order]
    Vt = rows[order] / jnp.where(s > 0, s, 1.0)[:, None]
    return J[order].T, s, Vt


def gii(G: Array) -> Array:
    """Grasp Isotropy Index σmin(G)/σmax(G); 0 when G has rank < 6 or no contacts.

    Args:
      G: (6, m) grasp matrix (from :func:`grasp_matrix`).

    Returns:
      () GII in [0, 1], never NaN.

    Example:
      >>> import jax.numpy as jnp
      >>> p = jnp.array([[1.0, 0, 0], [-1.0, 0, 0]])
      >>> float(gii(grasp_matrix(p, -p, jnp.zeros(3), length_unit=1.0)))  # two HF: rank 5
      0.0
    """
    s = singular_values(G)
    smax, smin = s[0], s[-1]
    ok = smin > RANK_TOL * smax
    return jnp.where(ok, smin / jnp.where(smax > 0, smax, 1.0), 0.0)
