"""Surrogate fitness: convergence to the exact model as τ → 0, finite gradients, safe GII."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from scoopjax.model import cloud, objective, surrogate
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.results import Bounds

N = 256
CFG = ModelConfig(n_points=N)
HAND = HandParams()
TAU_EXACT = 1e-7
"""(m) a temperature at which every float32 sigmoid of a ≥ 2 µm margin saturates to 0 or 1."""
ATOL_LIMIT = 1e-5
"""|surrogate − exact| at TAU_EXACT: float32 rounding of sums of saturated sigmoids."""
FRAC_LIMIT = 0.95
"""Share of random x that must match to ATOL_LIMIT (a point within ~µm of a capsule surface is a tie)."""
ATOL_NEAR_TIE = 1e-2
"""Largest error allowed on such a near-tie (a contact point moved by one sweep)."""
RTOL_FD = 0.05
"""Central differences of a float32 scan of 21 sweeps: ~1e-3 noise on a ~1e-2 derivative."""


def _sphere(rng):
    v = rng.normal(size=(N, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return 0.0375 * v + [0, 0, 0.0375]


def _box(rng):
    """Points on the surface of a 80 × 120 × 60 mm box on the plane."""
    half = np.array([0.04, 0.06, 0.03])
    p = rng.uniform(-1, 1, size=(N, 3))
    ax = rng.integers(0, 3, N)
    p[np.arange(N), ax] = np.sign(p[np.arange(N), ax])
    return p * half + [0, 0, 0.03]


def _cylinder(rng):
    """Standing cylinder, radius 35 mm, height 120 mm (side surface)."""
    a = rng.uniform(0, 2 * np.pi, N)
    z = rng.uniform(0, 0.12, N)
    return np.stack([0.035 * np.cos(a), 0.035 * np.sin(a), z], 1)


SHAPES = {"sphere": _sphere, "box": _box, "cylinder": _cylinder}


@functools.lru_cache(maxsize=None)
def _problem(name):
    pts = SHAPES[name](np.random.default_rng(0))
    oc = cloud.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0, 1]), n_points=N)
    fp = objective.footprint(oc.points_plane, oc.mask, CFG)
    return oc, fp


def _args(name):
    oc, fp = _problem(name)
    return (oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, HAND, CFG)


@jax.jit
def _exact(X, pts, mask, c, r, fp):
    return jax.vmap(lambda x: objective.evaluate_one(x, pts, mask, c, r, fp, HAND, CFG).fitness)(X)


@jax.jit
def _soft(X, pts, mask, c, r, fp, tau):
    return jax.vmap(lambda x: surrogate.surrogate_one(x, pts, mask, c, r, fp, HAND, CFG, tau).fitness)(X)


def _xs(n=48):
    b = Bounds.default()
    return b.lower + jax.random.uniform(jax.random.key(1), (n, 5)) * (b.upper - b.lower)


@pytest.mark.parametrize("name", list(SHAPES))
def test_converges_to_exact_as_tau_falls(name):
    a = _args(name)
    X = _xs()
    fe = _exact(X, *a[:5])
    assert int((fe > 0).sum()) >= 3, "the fixture should contain some grasps"
    errs = [float(jnp.mean(jnp.abs(_soft(X, *a[:5], surrogate.temperature(t, t)) - fe))) for t in (3e-3, 1e-5, TAU_EXACT)]
    assert errs[0] > errs[1] > errs[2] or errs[2] == 0.0
    err = np.abs(np.asarray(_soft(X, *a[:5], surrogate.temperature(TAU_EXACT, TAU_EXACT)) - fe))
    assert np.mean(err < ATOL_LIMIT) >= FRAC_LIMIT
    assert err.max() < ATOL_NEAR_TIE


def test_soft_area_tends_to_exact_area():
    oc, fp = _problem("box")
    X = _xs(16)
    ex = jax.vmap(lambda x: objective.area_ratio(x, fp, HAND))(X)
    so = jax.vmap(lambda x: surrogate.soft_area_ratio(x, fp, HAND, jnp.float32(1e-7)))(X)
    np.testing.assert_allclose(np.asarray(so), np.asarray(ex), atol=1e-4)  # a few boundary cells


@jax.jit
def _surrogate_grads(X, pts, mask, c, r, fp):
    """(B, 5) gradients of the surrogate fitness; one compile shared by every shape and mask."""
    t = surrogate.temperature()
    return jax.vmap(jax.grad(lambda x: surrogate.surrogate_one(x, pts, mask, c, r, fp, HAND, CFG, t).fitness))(X)


@pytest.mark.parametrize("name", ["sphere", "box"])
def test_gradients_finite_everywhere(name):
    a = _args(name)
    assert bool(jnp.all(jnp.isfinite(_surrogate_grads(_xs(32), *a[:5]))))
    # Degenerate inputs: all points masked but one, poses at the bounds' corners (and random ones,
    # so the batch keeps the compiled shape).
    pts, _, c, r, fp = a[:5]
    m1 = jnp.zeros(N, bool).at[0].set(True)
    b = Bounds.default()
    X = jnp.concatenate([jnp.stack([b.lower, b.upper, jnp.zeros(5)]), _xs(29)])
    assert bool(jnp.all(jnp.isfinite(_surrogate_grads(X, pts, m1, c, r, fp))))


def test_area_gradient_matches_finite_differences():
    """The soft area is smooth in d and γ: autodiff = central differences."""
    _, fp = _problem("box")
    x = jnp.array([-0.5, 0.5, 0.02, 0.3, 0.0])
    f = lambda x: surrogate.soft_area_ratio(x, fp, HAND, jnp.float32(2e-3))
    g = jax.grad(f)(x)
    for i, h in ((2, 1e-3), (3, 1e-2)):
        e = jnp.zeros(5).at[i].set(h)
        fd = (f(x + e) - f(x - e)) / (2 * h)
        np.testing.assert_allclose(float(g[i]), float(fd), rtol=RTOL_FD, atol=1e-3)


def test_fitness_gradient_matches_finite_differences():
    """On a box grasp with stable contacts the surrogate (τ = 2 mm) is smooth: grad ≈ FD in d, γ."""
    a = _args("box")
    tau = surrogate.temperature()
    f = jax.jit(lambda x: surrogate.surrogate_one(x, *a, tau).fitness)
    X = _xs(48)
    fe = _exact(X, *a[:5])
    x = X[int(jnp.argmax(fe))]
    g = jax.grad(f)(x)
    assert bool(jnp.all(jnp.isfinite(g)))
    for i, h in ((2, 2e-3), (3, 2e-2)):
        e = jnp.zeros(5).at[i].set(h)
        fd = (f(x + e) - f(x - e)) / (2 * h)
        np.testing.assert_allclose(float(g[i]), float(fd), rtol=0.2, atol=2e-2)  # FD over a soft scan


def test_gii_safe_matches_quality_and_has_finite_grad_at_repeated_singular_values():
    from scoopjax.model import quality

    G_rep = jnp.concatenate([jnp.eye(6), jnp.eye(6)], axis=1)  # six equal σ
    G_zero = jnp.zeros((6, 30))
    G_rank5 = jnp.concatenate([jnp.eye(6).at[5, 5].set(0.0), jnp.zeros((6, 3))], axis=1)
    for G in (G_rep, G_zero, G_rank5):
        g = jax.grad(surrogate.gii_safe)(G)
        assert bool(jnp.all(jnp.isfinite(g)))
    assert float(surrogate.gii_safe(G_rep)) == pytest.approx(1.0)
    assert float(surrogate.gii_safe(G_zero)) == 0.0
    G = jax.random.normal(jax.random.key(0), (6, 12))
    assert float(surrogate.gii_safe(G)) == pytest.approx(float(quality.gii(G)), rel=1e-5)
    # The custom JVP is the true derivative at distinct singular values.
    d = jax.random.normal(jax.random.key(1), G.shape)
    fd = (surrogate.gii_safe(G + 1e-3 * d) - surrogate.gii_safe(G - 1e-3 * d)) / 2e-3
    jv = jax.jvp(surrogate.gii_safe, (G,), (d,))[1]
    assert float(jv) == pytest.approx(float(fd), rel=1e-2)
