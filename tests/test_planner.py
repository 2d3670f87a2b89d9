"""The planner: GA quality against dense random search, wall scenes, determinism, no recompiles; the
GA's operators from SearchConfig; one rule for "grasp found" and one home for the bounds of x."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from conftest import box_cloud, cylinder_cloud, sphere_cloud
from hypothesis import given, settings
from hypothesis import strategies as st

import scoopjax
from scoopjax.planning import planner
from scoopjax.planning.search import ALGORITHMS, SearchConfig

CFG = scoopjax.ModelConfig(n_points=256)  # small clouds keep the 20 000-sample search cheap
N_RANDOM = 20_000  # the dense random search
N_SEEDS = 10
GA_QUALITY = 0.97  # median GA fitness ≥ 97 % of the random-search best
WALL_RTOL = 0.01  # the same scene as a wall: median fitness within 1 %

SHAPES = {
    "sphere": sphere_cloud(256),
    "box": box_cloud(256, (0.06, 0.08, 0.05)),
    "cylinder": cylinder_cloud(256, 0.0375, 0.12),
}


def _random_best(pts, normal=(0, 0, 1), reference_axis=None, n=N_RANDOM):
    b = scoopjax.Bounds.default()
    lo, hi = np.asarray(b.lower), np.asarray(b.upper)
    X = np.random.default_rng(123).uniform(lo, hi, size=(n, 5)).astype(np.float32)
    best = 0.0
    for chunk in np.array_split(X, n // 2000):
        r = scoopjax.evaluate(chunk, pts, normal, config=CFG, reference_axis=reference_axis)
        best = max(best, float(np.max(np.asarray(r.fitness))))
    return best


def _median_plan_fitness(pts, normal=(0, 0, 1), reference_axis=None):
    keys = jax.random.split(jax.random.key(7), N_SEEDS)
    ps = scoopjax.plan_batch([pts] * N_SEEDS, normal, keys=keys, config=CFG, reference_axis=reference_axis)
    return float(np.median(np.asarray(ps.fitness))), ps


@pytest.mark.parametrize("name", list(SHAPES))
def test_ga_reaches_97_percent_of_dense_random_search(name):
    pts = SHAPES[name]
    best = _random_best(pts)
    med, ps = _median_plan_fitness(pts)
    assert best > 0
    assert med >= GA_QUALITY * best, (med, best)
    assert int(np.max(np.asarray(ps.evaluations))) <= 50 * 11


def _to_wall(pts):
    """Rotate the table scene by 90° about world y: the table becomes the wall x = const."""
    R = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    return pts @ R.T, R


def test_wall_scene_gives_the_same_fitness_and_plans():
    pts = SHAPES["box"]
    wall_pts, R = _to_wall(pts + [0.3, 0.1, 0.0])
    n_wall, ref_wall = R @ [0, 0, 1], R @ [1, 0, 0]
    X = np.radians([[-30, 30, 0, 0, 0], [-80, 70, 0, 40, 8], [-20, 100, 0, -120, -10]]).astype(np.float32)
    X[:, 2] = [0.0, 0.005, 0.015]
    a = scoopjax.evaluate(X, pts, [0, 0, 1], config=CFG, reference_axis=[1, 0, 0])
    b = scoopjax.evaluate(X, wall_pts, n_wall, config=CFG, reference_axis=ref_wall)
    np.testing.assert_allclose(np.asarray(b.fitness), np.asarray(a.fitness), atol=1e-4)
    m_table, _ = _median_plan_fitness(pts, reference_axis=[1, 0, 0])
    m_wall, ps = _median_plan_fitness(wall_pts, n_wall, reference_axis=ref_wall)
    assert m_wall == pytest.approx(m_table, rel=WALL_RTOL)
    # The hand's z axis is the wall normal at the pre-grasp pose.
    np.testing.assert_allclose(np.asarray(ps.T_world_hand)[:, :3, 2], np.tile(n_wall, (N_SEEDS, 1)), atol=1e-5)


def test_same_key_same_plan_bit_for_bit_and_no_recompile():
    pts = SHAPES["sphere"]
    k = jax.random.key(3)
    p1 = scoopjax.plan(pts, [0, 0, 1], key=k, config=CFG)
    size = planner._plan_jit._cache_size()
    p2 = scoopjax.plan(pts, [0, 0, 1], key=k, config=CFG)
    np.testing.assert_array_equal(np.asarray(p1.x), np.asarray(p2.x))
    # Different cloud values, bounds and an equal-but-new config: no new compilation.
    b = scoopjax.Bounds.default().narrowed(gamma=(-1.0, 1.0), d=(0.0, 0.03))
    p3 = scoopjax.plan(pts * 1.1, [0, 0, 1], key=jax.random.key(4), config=scoopjax.ModelConfig(n_points=256), bounds=b)
    assert planner._plan_jit._cache_size() == size
    x = np.asarray(p3.x)
    assert -1.0 - 1e-6 <= x[3] <= 1.0 + 1e-6 and 0.0 <= x[2] <= 0.03 + 1e-6


def test_plan_fields_and_json():
    p = scoopjax.plan(SHAPES["cylinder"], [0, 0, 1], config=CFG)
    d = p.to_dict()
    assert d["d_mm"] == pytest.approx(float(p.x[2]) * 1e3)
    assert d["theta_r_deg"] == pytest.approx(np.degrees(float(p.x[0])), abs=1e-4)
    assert len(d["best_fitness_per_generation"]) == d["generations"] + 1
    assert np.all(np.diff(d["best_fitness_per_generation"]) >= 0)
    assert d["best_fitness_per_generation"][-1] == pytest.approx(d["fitness"], abs=1e-6)
    T = np.asarray(p.T_world_hand)
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-5)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"objective": "fo9"}, "objective"),
        ({"bounds": scoopjax.Bounds.default().narrowed(d=(0.0, 30.0))}, "millimetres"),
        ({"bounds": scoopjax.Bounds.default().narrowed(gamma=(-180.0, 180.0))}, "degrees"),
        ({"bounds": scoopjax.Bounds.default().narrowed(d=(0.05, 0.01))}, "lower bound above"),
        ({"obstacles": [[0, 0, 0, 1.0]]}, "zero normal"),
    ],
)
def test_plan_rejects_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        scoopjax.plan(SHAPES["sphere"], [0, 0, 1], config=CFG, **kwargs)


def test_plan_rejects_bad_clouds():
    with pytest.raises(ValueError, match="non-finite"):
        scoopjax.plan(np.full((64, 3), np.nan), [0, 0, 1])
    with pytest.raises(ValueError, match="zero"):
        scoopjax.plan(SHAPES["sphere"], [0, 0, 0])
    with pytest.raises(ValueError, match="cloud 1"):
        scoopjax.plan_batch([SHAPES["sphere"], SHAPES["sphere"] * 1000], [0, 0, 1])


@pytest.mark.parametrize("algorithm", [a if a == "cma_es" else pytest.param(a, marks=pytest.mark.slow)
                                       for a in ALGORITHMS if a != "ga"])  # one compile each (~30 s): one in the default pass
def test_evosax_algorithms_run_through_the_same_driver(algorithm):
    p = scoopjax.plan(SHAPES["box"], [0, 0, 1], config=CFG, search=SearchConfig(algorithm=algorithm))
    b = scoopjax.Bounds.default()
    x = np.asarray(p.x)
    assert np.all(x >= np.asarray(b.lower) - 1e-6) and np.all(x <= np.asarray(b.upper) + 1e-6)
    assert float(p.fitness) >= 0.0 and np.isfinite(float(p.fitness))


@pytest.mark.slow  # two plan compiles (~75 s); refinement's own tests (test_refine) are in the slow pass too
def test_plan_refine_never_lowers_the_exact_fitness():
    """plan(refine=...) keeps the GA's x unless the exact fitness improved; GA part unchanged."""
    from scoopjax.planning.refine import RefineConfig

    pts = SHAPES["box"]
    k = jax.random.key(5)
    ga = scoopjax.plan(pts, [0, 0, 1], key=k, config=CFG)
    rc = RefineConfig(steps=8, k=2)
    ref = scoopjax.plan(pts, [0, 0, 1], key=k, config=CFG, refine=rc)
    assert float(ref.fitness) >= float(ga.fitness) - 1e-6
    np.testing.assert_array_equal(np.asarray(ref.history), np.asarray(ga.history))
    assert int(ref.evaluations) == int(ga.evaluations) + rc.k * (rc.steps + 1)
    with pytest.raises(ValueError, match="refine"):
        scoopjax.plan(pts, [0, 0, 1], config=CFG, refine="yes")


TINY_CFG = scoopjax.ModelConfig(n_points=64)
TINY_SEARCH = SearchConfig(population_size=8, max_generations=2, min_generations=2, stall_window=2)
"""The CLI tests' ``--points 64 --population 8 --generations 2`` (tests/test_cli_io.py): one compile."""
TOP_K_TOL = 0.02  # plan()'s default distinctness: 2 % of a variable's bound range


def test_top_k_candidates_are_ranked_distinct_and_start_with_the_plan():
    pts = sphere_cloud(300)
    kw = dict(key=jax.random.key(3), config=TINY_CFG, search=TINY_SEARCH)
    p = scoopjax.plan(pts, [0, 0, 1], **kw)
    c = scoopjax.plan(pts, [0, 0, 1], top_k=3, **kw)
    K = c.x.shape[0]
    assert 2 <= K <= 3  # 24 evaluated points hold at least two distinct ones
    for name in ("x", "fitness", "gii", "area_ratio", "feasible", "contact_points", "T_world_hand", "q", "history"):
        np.testing.assert_array_equal(np.asarray(getattr(c, name))[0], np.asarray(getattr(p, name)), err_msg=name)
    b = scoopjax.Bounds.default()
    u = (np.asarray(c.x) - np.asarray(b.lower)) / (np.asarray(b.upper) - np.asarray(b.lower))
    for i in range(K):
        for j in range(i):
            assert np.abs(u[i] - u[j]).max() > TOP_K_TOL  # distinct in at least one variable
    f = np.asarray(c.fitness)
    assert (f[1:] <= f[0] + 1e-6).all() and (np.diff(f[1:]) <= 1e-6).all()  # ranked
    assert isinstance(c.to_dict(), list) and len(c.no_grasp_reason) == K
    with pytest.raises(ValueError, match="top_k must be a positive integer"):
        scoopjax.plan(pts, [0, 0, 1], top_k=0, **kw)


def test_plan_compiles_once_for_any_point_count():
    """Clouds are resampled on the host: 300 and 500 points share one program (same result as the
    in-jit resampling, which test_same_key_same_plan_bit_for_bit checks against pipeline-style calls)."""
    kw = dict(key=jax.random.key(3), config=TINY_CFG, search=TINY_SEARCH)
    scoopjax.plan(sphere_cloud(300), [0, 0, 1], **kw)
    n0 = planner._plan_jit._cache_size()
    scoopjax.plan(sphere_cloud(500), [0, 0, 1], **kw)
    assert planner._plan_jit._cache_size() == n0


# --- the GA's own operators, from SearchConfig ---------------------------------------------------


MATLAB_GA_DEFAULTS = dict(tournament_size=4, crossover_fraction=0.8)
"""MATLAB ``ga``'s defaults (its documentation: ``SelectionFcn`` tournament of size 4,
``CrossoverFraction`` 0.8, ``EliteCount`` ceil(0.05 · PopulationSize)), which the paper used."""
ATOL_UNIT = 1e-6
"""Unit-cube lengths, float32."""


def test_search_config_defaults_are_matlabs_and_reach_the_paper_ga():
    from scoopjax.planning.search import default_params, make_algorithm

    ga = make_algorithm(SearchConfig(), 5)
    assert ga.elite_count == int(np.ceil(0.05 * 50)) and ga.tournament_size == MATLAB_GA_DEFAULTS["tournament_size"]
    p = default_params(SearchConfig(), 5)
    assert float(p.crossover_fraction) == pytest.approx(MATLAB_GA_DEFAULTS["crossover_fraction"])
    custom = SearchConfig(population_size=20, elite_count=5, tournament_size=2, crossover_fraction=0.5,
                          mutation_scale=0.25, mutation_grow=1.5, mutation_shrink=0.75, mutation_min=1e-3)
    ga, p = make_algorithm(custom, 5), default_params(custom, 5)
    assert (ga.elite_count, ga.tournament_size) == (5, 2)
    got = [float(v) for v in (p.crossover_fraction, p.step_init, p.step_grow, p.step_shrink, p.step_min)]
    np.testing.assert_allclose(got, [0.5, 0.25, 1.5, 0.75, 1e-3], rtol=1e-6)


@pytest.mark.parametrize("kwargs, message", [
    ({"crossover_fraction": 1.5}, "crossover_fraction"),
    ({"tournament_size": 0}, "tournament_size"),
    ({"elite_count": 50}, "elite_count"),
    ({"mutation_scale": 0.0}, "mutation scales"),
    ({"mutation_grow": 0.5}, "mutation_grow"),
])
def test_search_config_rejects_bad_ga_operators(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SearchConfig(**kwargs)


def _children(config: SearchConfig, seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    from scoopjax.planning.search import default_params, make_algorithm

    ga, params = make_algorithm(config, 3), default_params(config, 3)
    key = jax.random.key(seed)
    pop = jax.random.uniform(key, (config.population_size, 3))
    state = ga.init(key, pop, jax.numpy.sum(pop**2, axis=1), params)
    kids, _ = ga.ask(jax.random.fold_in(key, 1), state, params)
    return np.asarray(pop), np.asarray(kids), ga.elite_count


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_crossover_and_mutation_settings_shape_the_children(seed):
    """crossover_fraction = 1: every non-elite child takes each gene from some parent (scattered
    crossover); = 0: every one is a mutant within ``mutation_scale`` of a parent (NumPy recount)."""
    pop, kids, E = _children(SearchConfig(population_size=12, crossover_fraction=1.0), seed)
    for j in range(3):
        assert np.isin(kids[E:, j], pop[:, j]).all()
    scale = 0.05
    pop, kids, E = _children(SearchConfig(population_size=12, crossover_fraction=0.0, mutation_scale=scale,
                                          mutation_min=1e-4), seed)
    nearest = np.linalg.norm(kids[E:, None] - pop[None], axis=-1).min(axis=1)
    assert (nearest <= scale + ATOL_UNIT).all() and (kids >= 0).all() and (kids <= 1).all()
    assert not np.isin(kids[E:, 0], pop[:, 0]).all()  # mutants, not copies


# --- one rule for "grasp found", one home for the bounds of x -----------------------------------


@settings(max_examples=25, deadline=None, derandomize=True)
@given(feasible=st.booleans(), fitness=st.sampled_from([-0.1, 0.0, 1e-6, 0.4]),
       mask=st.lists(st.booleans(), min_size=10, max_size=10))
def test_grasp_found_is_one_rule_for_plans_and_their_records(feasible, fitness, mask):
    """Plan.grasp_found, grasp_found(plan), grasp_found(its JSON record, with and without the verdict
    field) all equal the rule written out in NumPy: feasible, fitness > 0, a finger link (slots 0–7)."""
    import dataclasses

    from scoopjax.model.results import grasp_found

    p = dataclasses.replace(scoopjax.Plan.zeros(), feasible=jax.numpy.asarray(feasible),
                            fitness=jax.numpy.asarray(fitness, jax.numpy.float32),
                            contact_mask=jax.numpy.asarray(mask))
    want = bool(feasible and fitness > 0 and any(mask[:8]))
    d = p.to_dict()
    older = {k: v for k, v in d.items() if k != "grasp_found"}
    assert bool(p.grasp_found) == grasp_found(p) == grasp_found(d) == grasp_found(older) == want


OUTSIDE = 1e-5
"""Beyond a bound by more than the simulator's tolerance on x (1e-6, rad or m)."""


def test_default_bounds_have_one_home():
    """Bounds.default() is X_BOUNDS in float32, and the simulator accepts x exactly on each default
    bound and refuses it just beyond (its default check is the same numbers)."""
    import math

    from scoopjax.model.results import X_BOUNDS
    from scoopjax.sim.controller import as_plan

    b = scoopjax.Bounds.default()
    np.testing.assert_array_equal(np.asarray(b.lower), np.float32([lo for lo, _ in X_BOUNDS]))
    np.testing.assert_array_equal(np.asarray(b.upper), np.float32([hi for _, hi in X_BOUNDS]))
    assert X_BOUNDS[2] == (0.0, 0.08) and X_BOUNDS[4] == (-math.radians(20), math.radians(20))
    mid = np.array([(lo + hi) / 2 for lo, hi in X_BOUNDS])
    for i, (lo, hi) in enumerate(X_BOUNDS):
        for edge, beyond in ((lo, lo - OUTSIDE), (hi, hi + OUTSIDE)):
            plan = {"x": np.where(np.arange(5) == i, edge, mid), "T_world_hand": np.eye(4), "plane_normal": [0, 0, 1]}
            as_plan(plan)  # on the bound: accepted
            with pytest.raises(ValueError, match="outside its bounds"):
                as_plan(dict(plan, x=np.where(np.arange(5) == i, beyond, mid)))
