"""Grasp matrix and GII: SynGrasp's reference values, analytic cases and properties, for both
``scoopjax.model.quality`` (float32 JAX) and the NumPy reference ``tests/reference.py`` (float64)."""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

try:  # tests/ is on sys.path under pytest's default import mode
    import reference as ref
except ImportError:  # pragma: no cover
    from tests import reference as ref

from scoopjax.model import quality

ATOL_REF = 1e-12
"""float64 reference vs closed forms (SVD of 6 × ≤ 12 matrices of O(1) entries)."""
ATOL_JAX = 1e-5
"""float32 JAX vs closed forms / the reference (float32 SVD: ~1e-7 relative, entries ≤ ~50)."""
ATOL_GII_JAX = 1e-4
"""The issue's GII tolerance, for mm-scale contacts (σmax ~ 100 → absolute noise ~1e-5)."""
SEED = 7

SQ3 = math.sqrt(3.0) / 2.0
TWO_HF = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
THREE_120 = np.array([[1.0, 0.0, 0.0], [-0.5, SQ3, 0.0], [-0.5, -SQ3, 0.0]])


_PAD = 12
"""Contacts every JAX call is padded to (masked), so all calls share one compiled program."""


@functools.partial(jax.jit, static_argnames=("contact_type", "unit"))
def _sv_gii(p, c, mask, contact_type, unit):
    G = quality.grasp_matrix(p, c - p, c, mask=mask, contact_type=contact_type, length_unit=unit)
    return quality.singular_values(G), quality.gii(G)


def jax_sv(points, center, *, contact_type="hard", mask=None, unit=1.0):
    """Singular values (6,) and GII of scoopjax.model.quality's G (normals into the object).

    The k contacts are padded to ``_PAD`` masked rows (masked rows contribute nothing:
    ``test_masked_contacts_contribute_nothing``) and evaluated by one jitted program per contact
    type and unit, instead of op by op (the property tests call this hundreds of times).
    """
    p = np.asarray(points, np.float32).reshape(-1, 3)
    k = len(p)
    m = np.ones(k, bool) if mask is None else np.asarray(mask, bool)
    n = max(_PAD, k)
    pp = np.zeros((n, 3), np.float32)
    pp[:k] = p
    mm = np.zeros(n, bool)
    mm[:k] = m
    s, g = _sv_gii(pp, np.asarray(center, np.float32), mm, contact_type, float(unit))
    return np.asarray(s), float(g)


def ref_sv(points, center, *, contact_type="hard", unit=1.0):
    """Singular values (6,) and GII of the reference's G = G̃ Hᵀ."""
    points = np.asarray(points, float)
    G = ref.grasp_matrix(points, center, [contact_type] * len(points), np.asarray(center) - points, unit)
    return ref.singular_values(G), ref.gii(G)


# --- SynGrasp's reference values (docs/syngrasp.md) ----------------------------------------------------


@pytest.mark.parametrize("impl,atol", [(jax_sv, ATOL_JAX), (ref_sv, ATOL_REF)], ids=["jax", "reference"])
def test_two_antipodal_hard_fingers_rank_5(impl, atol):
    """Two antipodal HF on a unit sphere: rank 5, GII 0."""
    s, g = impl(TWO_HF, np.zeros(3))
    assert s[4] > 0.5 and s[5] <= atol
    assert g == 0.0


@pytest.mark.parametrize("impl,atol", [(jax_sv, ATOL_JAX), (ref_sv, ATOL_REF)], ids=["jax", "reference"])
def test_two_antipodal_soft_fingers_isotropic(impl, atol):
    """Two antipodal SF: all singular values √2, GII 1."""
    s, g = impl(TWO_HF, np.zeros(3), contact_type="soft")
    np.testing.assert_allclose(s, math.sqrt(2.0), atol=atol)
    assert abs(g - 1.0) <= atol


@pytest.mark.parametrize("impl,atol", [(jax_sv, ATOL_JAX), (ref_sv, ATOL_REF)], ids=["jax", "reference"])
def test_three_hard_fingers_at_120_degrees(impl, atol):
    """Three HF at 120° on a unit circle: σ = √3 (×4), √1.5 (×2), GII 0.70711."""
    s, g = impl(THREE_120, np.zeros(3))
    np.testing.assert_allclose(s, [math.sqrt(3)] * 4 + [math.sqrt(1.5)] * 2, atol=atol)
    assert abs(g - math.sqrt(0.5)) <= atol and round(g, 5) == 0.70711


@pytest.mark.parametrize("r_mm", [10.0, 25.0, 50.0])
def test_three_at_120_on_radius_r_gives_one_over_r(r_mm):
    """docs/syngrasp.md: three contacts 120° apart on a circle of radius r (≥ √2, mm) give GII = 1/r."""
    pts_m = THREE_120 * r_mm * 1e-3
    _, g_ref = ref_sv(pts_m, np.zeros(3), unit=1e-3)
    _, g_jax = jax_sv(pts_m, np.zeros(3), unit=1e-3)
    assert abs(g_ref - 1.0 / r_mm) <= ATOL_REF
    assert abs(g_jax - 1.0 / r_mm) <= ATOL_JAX


# --- Structure of G ---------------------------------------------------------------------------


def test_reference_full_matrix_layout():
    """G̃ is 6 × 6n: force columns of all contacts first, then the moment columns; H selects."""
    p = np.array([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]])
    Gt = ref.grasp_matrix_full(p, np.zeros(3), length_unit=1.0)
    assert Gt.shape == (6, 12)
    np.testing.assert_array_equal(Gt[:3, :6], np.hstack([np.eye(3)] * 2))
    np.testing.assert_array_equal(Gt[:3, 6:], 0.0)
    np.testing.assert_array_equal(Gt[3:, 6:], np.hstack([np.eye(3)] * 2))
    f = np.array([0.3, -0.2, 0.9])
    np.testing.assert_allclose(Gt[3:, 0:3] @ f, np.cross(p[0], f), atol=ATOL_REF)
    H = ref.selection_matrix(["hard", "soft"], np.array([[0, 0, 1.0], [1.0, 0, 0]]))
    assert H.shape == (7, 12)
    np.testing.assert_allclose((Gt @ H.T)[:, 6], [0, 0, 0, 1.0, 0, 0], atol=ATOL_REF)


def test_jax_matrix_equals_reference():
    """scoopjax.model.quality's HF and SF matrices equal G̃ Hᵀ of the reference (mm units)."""
    rng = np.random.default_rng(SEED)
    p = rng.normal(size=(5, 3)) * 0.04
    c = rng.normal(size=3) * 0.01
    nrm = rng.normal(size=(5, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    for kind in ("hard", "soft"):
        want = ref.grasp_matrix(p, c, [kind] * 5, nrm, 1e-3)
        got = np.asarray(quality.grasp_matrix(jnp.asarray(p, jnp.float32), jnp.asarray(nrm, jnp.float32),
                                              jnp.asarray(c, jnp.float32), contact_type=kind, length_unit=1e-3))
        if kind == "soft":  # the reference's H keeps SynGrasp's per-contact row order
            # [f_1 (3), τ_1, f_2 (3), τ_2, …]; scoopjax puts all 3n force columns first. Column
            # order does not change σ or GII; compare in scoopjax's order.
            order = [4 * i + k for i in range(5) for k in range(3)] + [4 * i + 3 for i in range(5)]
            want = want[:, order]
        np.testing.assert_allclose(got, want, atol=ATOL_JAX * 10, rtol=1e-5)


@pytest.mark.parametrize("kind", ["hard", "soft"])
def test_g_gt_identity(kind):
    """G Gᵀ = Σ [[I, −S], [S, −S²]] (+ [[0, 0], [0, n nᵀ]] for SF), for both implementations."""
    rng = np.random.default_rng(SEED + 1)
    p = rng.normal(size=(4, 3))
    nrm = rng.normal(size=(4, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    want = np.zeros((6, 6))
    for r, n in zip(p, nrm, strict=True):
        S = ref.skew(r)
        want += np.block([[np.eye(3), -S], [S, -S @ S]])
        np.testing.assert_allclose(-S @ S, (r @ r) * np.eye(3) - np.outer(r, r), atol=ATOL_REF)
        if kind == "soft":
            want[3:, 3:] += np.outer(n, n)
    G = ref.grasp_matrix(p, np.zeros(3), [kind] * 4, nrm, 1.0)
    np.testing.assert_allclose(G @ G.T, want, atol=ATOL_REF)
    Gj = np.asarray(quality.grasp_matrix(jnp.asarray(p, jnp.float32), jnp.asarray(nrm, jnp.float32),
                                         jnp.zeros(3), contact_type=kind, length_unit=1.0), float)
    np.testing.assert_allclose(Gj @ Gj.T, want, atol=ATOL_JAX * 10)


# --- Masks, padding, degenerate input ---------------------------------------------------------


@pytest.mark.parametrize("kind", ["hard", "soft"])
def test_masked_contacts_contribute_nothing(kind):
    """Padding with masked contacts (anywhere, even far away) leaves σ and GII unchanged."""
    rng = np.random.default_rng(SEED + 2)
    p = rng.normal(size=(4, 3)) * 0.03
    s0, g0 = jax_sv(p, np.zeros(3), contact_type=kind, unit=1e-3)
    pad = np.concatenate([p[:2], rng.normal(size=(3, 3)), p[2:], rng.normal(size=(2, 3))])
    mask = jnp.array([True, True, False, False, False, True, True, False, False])
    s1, g1 = jax_sv(pad, np.zeros(3), contact_type=kind, mask=mask, unit=1e-3)
    np.testing.assert_allclose(s1, s0, rtol=1e-5, atol=ATOL_JAX)
    assert abs(g1 - g0) <= ATOL_JAX
    _, g_ref = ref_sv(p, np.zeros(3), contact_type=kind, unit=1e-3)
    assert abs(g0 - g_ref) <= ATOL_GII_JAX


def test_no_contacts_gives_zero_not_nan():
    """No contacts, all masked, or all at the centre: GII 0, never NaN (both implementations)."""
    z = jnp.zeros((3, 3))
    for mask in (None, jnp.zeros(3, bool)):
        g = float(quality.gii(quality.grasp_matrix(z, z, jnp.zeros(3), mask=mask)))
        assert g == 0.0
    assert float(quality.gii(quality.grasp_matrix(jnp.zeros((0, 3)), jnp.zeros((0, 3)), jnp.zeros(3)))) == 0.0
    assert ref.gii(ref.grasp_matrix(np.zeros((0, 3)), np.zeros(3))) == 0.0
    assert ref.gii(ref.grasp_matrix(np.zeros((3, 3)), np.zeros(3))) == 0.0


def test_random_grasps_agree_with_reference():
    """GII of random 3–10 contact grasps in mm units: JAX within the issue's 1e-4 of the reference."""
    rng = np.random.default_rng(SEED + 3)
    for _ in range(50):
        k = int(rng.integers(3, 11))
        p = rng.normal(size=(k, 3)) * rng.uniform(0.01, 0.08)
        c = rng.normal(size=3) * 0.01
        _, g_ref = ref_sv(p, c, unit=1e-3)
        pad = np.concatenate([p, rng.normal(size=(10 - k, 3))])  # one shape: one compile
        _, g_jax = jax_sv(pad, c, mask=jnp.arange(10) < k, unit=1e-3)
        assert abs(g_jax - g_ref) <= ATOL_GII_JAX


# --- Invariance to a rigid motion (property test) -------------------------------------------------

_f = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    quat=st.tuples(_f, _f, _f, _f).filter(lambda q: sum(v * v for v in q) > 0.05),
    shift=st.tuples(_f, _f, _f),
    seed=st.integers(0, 2**16),
    k=st.integers(2, 8),
)
def test_gii_invariant_to_rigid_motion(quat, shift, seed, k):
    """Rotating and translating contacts and centre together leaves GII unchanged."""
    w, x, y, z = np.array(quat) / np.linalg.norm(quat)
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(k, 3)) * 0.04
    c = rng.normal(size=3) * 0.01
    t = 0.3 * np.array(shift)  # up to 0.5 m away: float32 keeps ~3e-8 m, ≪ the 40 mm spread
    p2, c2 = p @ R.T + t, R @ c + t
    _, g_ref, = ref_sv(p, c, unit=1e-3)
    _, g_ref2 = ref_sv(p2, c2, unit=1e-3)
    assert abs(g_ref2 - g_ref) <= 1e-9
    _, g_jax = jax_sv(p, c, unit=1e-3)
    _, g_jax2 = jax_sv(p2, c2, unit=1e-3)
    assert abs(g_jax2 - g_jax) <= ATOL_GII_JAX
    assert abs(g_jax - g_ref) <= ATOL_GII_JAX
