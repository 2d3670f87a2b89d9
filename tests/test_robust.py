"""Robust fitness: equal to the nominal one with K = 1 and no perturbation; stats are sane."""

import jax
import numpy as np
import pytest

pytestmark = pytest.mark.slow  # the robust objective compiles one planner per scenario set (minutes on 2 cores); CI runs it in its slow pass

from conftest import box_faces_cloud

import scoopjax
from scoopjax.planning import robust

N = 256
CFG = scoopjax.ModelConfig(n_points=N)
ATOL_ZERO = 1e-5
"""Zero perturbation: the only change is float32 rounding of (p − c) + c in the yaw step."""


def _box():
    return box_faces_cloud(N)


def _cylinder():
    rng = np.random.default_rng(2)
    a = rng.uniform(0, 2 * np.pi, N)
    return np.stack([0.035 * np.cos(a), 0.035 * np.sin(a), rng.uniform(0, 0.12, N)], 1)


@pytest.mark.parametrize("make", [_box, _cylinder])
def test_zero_perturbation_equals_nominal(make):
    c = make()
    b = scoopjax.Bounds.default()
    X = np.asarray(b.lower + jax.random.uniform(jax.random.key(0), (24, 5)) * (b.upper - b.lower))
    nominal = np.asarray(scoopjax.evaluate(X, c, [0, 0, 1], config=CFG).fitness)
    s = robust.robust_evaluate(jax.random.key(3), X, c, [0, 0, 1], perturbation=robust.Perturbation.zero(),
                               n_samples=1, config=CFG)
    np.testing.assert_allclose(np.asarray(s.nominal), nominal, atol=ATOL_ZERO)
    np.testing.assert_allclose(np.asarray(s.mean), nominal, atol=ATOL_ZERO)
    np.testing.assert_allclose(np.asarray(s.quantile), nominal, atol=ATOL_ZERO)
    np.testing.assert_allclose(np.asarray(s.std), 0.0, atol=ATOL_ZERO)


def test_perturbed_stats_are_consistent():
    c = _box()
    p = scoopjax.plan(c, [0, 0, 1], config=CFG)
    s = robust.robust_evaluate(jax.random.key(3), np.asarray(p.x), c, [0, 0, 1], n_samples=8, config=CFG)
    assert 0.0 <= float(s.quantile) <= float(s.mean) + 1e-6
    assert float(s.std) >= 0 and 0.0 <= float(s.success) <= 1.0
    assert np.isfinite([float(v) for v in (s.mean, s.quantile, s.std)]).all()
    # Same key, same scenarios.
    s2 = robust.robust_evaluate(jax.random.key(3), np.asarray(p.x), c, [0, 0, 1], n_samples=8, config=CFG)
    assert float(s2.mean) == float(s.mean)


def test_scenarios_keep_enough_points_and_shapes():
    from scoopjax.model import cloud

    oc = cloud.prepare(np.asarray(_box(), np.float32), np.array([0, 0, 1], np.float32), n_points=N)
    from scoopjax.types import replace

    pert = replace(robust.Perturbation.default(), dropout=np.float32(0.99))
    sc = robust.sample_scenarios(jax.random.key(0), oc, pert, 4, CFG)
    assert sc.points_plane.shape == (4, N, 3)
    assert (np.asarray(sc.mask).sum(1) >= robust.MIN_KEPT).all()
    assert np.isfinite(np.asarray(sc.points_plane)).all()


def test_robust_plan_reports_nominal_and_robust():
    c = _box()
    rp = robust.robust_plan(c, [0, 0, 1], objective="fo2_robust", robust=robust.RobustConfig(n_samples=2),
                            config=CFG, search=scoopjax.SearchConfig(max_generations=3))
    assert float(rp.stats.nominal) == pytest.approx(float(rp.plan.fitness))
    assert float(rp.plan.fitness) >= 0 and np.isfinite(float(rp.stats_heldout.mean))
    with pytest.raises(ValueError):
        robust.robust_plan(c, [0, 0, 1], objective="fo3", config=CFG)
