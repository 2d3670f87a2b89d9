"""Shared fixtures: a PRNG key, the default hand and synthetic clouds resting on the plane z = 0."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "scoopjax", deadline=None, derandomize=True, max_examples=25,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile("scoopjax")

SEED = 0

MAX_MEMORY_MAPS = 30_000
"""Above this many memory mappings the compiled programs are dropped (see the fixture below)."""


def _memory_maps() -> int:
    try:
        with open("/proc/self/maps", "rb") as f:
            return sum(1 for _ in f)
    except OSError:  # not Linux
        return 0


@pytest.fixture(autouse=True)
def _bounded_compiled_programs():
    """Drop JAX's compiled programs when the process nears the kernel's memory-map limit.

    Every program XLA:CPU compiles keeps a few memory mappings for its machine code. One pytest
    process compiles thousands, and past ``vm.max_map_count`` (65 530 by default) the next
    compile dies with SIGSEGV or SIGABRT. Clearing the caches unmaps them; what a later test
    needs is compiled again.
    """
    yield
    if _memory_maps() > MAX_MEMORY_MAPS:
        import gc

        import jax

        jax.clear_caches()
        gc.collect()


def sphere_cloud(n: int = 1024, radius: float = 0.0375, seed: int = SEED) -> np.ndarray:
    """(n, 3) points on a sphere of ``radius`` (m) resting on z = 0."""
    v = np.random.default_rng(seed).normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return radius * v + [0.0, 0.0, radius]


def box_cloud(n: int = 1024, size=(0.06, 0.06, 0.04), seed: int = SEED) -> np.ndarray:
    """(n, 3) points on the surface of an axis-aligned box of ``size`` (m) resting on z = 0."""
    rng = np.random.default_rng(seed)
    a, b, c = size
    areas = np.array([b * c, b * c, a * c, a * c, a * b, a * b])
    face = rng.choice(6, size=n, p=areas / areas.sum())
    u = rng.uniform(-0.5, 0.5, size=(n, 3)) * [a, b, c]
    axis = face // 2
    sign = np.where(face % 2 == 0, -0.5, 0.5)
    u[np.arange(n), axis] = sign * np.array([a, b, c])[axis]
    return u + [0.0, 0.0, c / 2]


def box_faces_cloud(n: int, seed: int = 1) -> np.ndarray:
    """(n, 3) points on the faces of an 80 × 120 × 60 mm box resting on z = 0 (m): uniform in the
    box, each point pushed onto the face normal to a random axis (more points per area on the
    small faces than ``box_cloud``)."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, size=(n, 3))
    ax = rng.integers(0, 3, n)
    p[np.arange(n), ax] = np.sign(p[np.arange(n), ax])
    return p * [0.04, 0.06, 0.03] + [0, 0, 0.03]


def cylinder_cloud(n: int = 1024, radius: float = 0.0375, height: float = 0.12, seed: int = SEED) -> np.ndarray:
    """(n, 3) points on a closed standing cylinder (m) resting on z = 0."""
    rng = np.random.default_rng(seed)
    side, cap = 2 * np.pi * radius * height, np.pi * radius**2
    k = rng.choice(3, size=n, p=np.array([side, cap, cap]) / (side + 2 * cap))
    phi = rng.uniform(0, 2 * np.pi, n)
    rr = np.where(k == 0, radius, radius * np.sqrt(rng.uniform(0, 1, n)))
    z = np.where(k == 0, rng.uniform(0, height, n), np.where(k == 1, 0.0, height))
    return np.stack([rr * np.cos(phi), rr * np.sin(phi), z], axis=1)


@pytest.fixture
def key():
    import jax

    return jax.random.key(SEED)


@pytest.fixture
def hand():
    from scoopjax import HandParams

    return HandParams()


@pytest.fixture(params=["sphere", "box", "cylinder"])
def shape_cloud(request):
    """(name, (1024, 3) cloud) for each synthetic shape."""
    return request.param, {"sphere": sphere_cloud, "box": box_cloud, "cylinder": cylinder_cloud}[request.param]()
