"""Designs as data (issue 17): HandParams traced through evaluate and plan_batch, the d origin,
the identified preset, and the identification's Table I loss."""

from __future__ import annotations

import dataclasses
import pathlib
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import box_cloud, sphere_cloud

import scoopjax
from scoopjax.model.hand import HandParams, T_plane_hand
from scoopjax.planning import planner

CFG = scoopjax.ModelConfig(n_points=64, area_grid=32)  # tiny: these tests check plumbing, not quality
SEARCH = scoopjax.SearchConfig(population_size=8, max_generations=2, min_generations=1, stall_window=1)
SHIFT_ATOL = 1e-5
"""Fitness tolerance when the same pose is reached through another d origin (float rounding of x)."""


def _designs():
    """Two hands that differ in every field the identification varies."""
    a = HandParams()
    b = dataclasses.replace(a, scoop_length=0.12, scoop_half_width=0.045, phalanx_length=0.04,
                            finger_base_y=0.042, finger_base_z=0.07, d_offset=-0.02)
    return a, b


def _stack(*hands):
    return jax.tree.map(lambda *v: jnp.stack([jnp.float32(x) for x in v]), *hands)


def test_default_d_origin_is_the_scoop_centre():
    # Independent reference: docs/model.md puts the object centre at x = L/2 + d on H's x axis.
    h = HandParams()
    assert h.d_offset == 0.0
    x = jnp.array([0.0, 0.0, 0.013, 0.7, 0.0])
    T = np.asarray(T_plane_hand(x, h))
    np.testing.assert_array_equal(-T[:3, 3] @ T[:3, 0], np.float32(np.float32(0.5 * 0.160) + np.float32(0.013)))
    T2 = np.asarray(T_plane_hand(x, HandParams(d_offset=-0.02)))
    assert -T2[:3, 3] @ T2[:3, 0] == pytest.approx(0.080 - 0.020 + 0.013, abs=1e-7)


def test_d_offset_moves_the_origin_only():
    # The same pose reached as (d_offset = -10 mm, d = 30 mm) and (0, 20 mm): the same fitness.
    pts = box_cloud(256, (0.06, 0.08, 0.05))
    X = np.radians([[-30, 30, 0, 0, 0], [-80, 70, 0, 40, 8], [-10, 15, 0, -120, -10]]).astype(np.float32)
    X[:, 2] = 0.02
    a = scoopjax.evaluate(X, pts, [0, 0, 1], config=CFG)
    Xs = X.copy()
    Xs[:, 2] += 0.01
    b = scoopjax.evaluate(Xs, pts, [0, 0, 1], config=CFG, hand=HandParams(d_offset=-0.01))
    np.testing.assert_array_equal(np.asarray(a.feasible), np.asarray(b.feasible))
    np.testing.assert_allclose(np.asarray(b.fitness), np.asarray(a.fitness), atol=SHIFT_ATOL)
    np.testing.assert_allclose(np.asarray(b.T_world_hand), np.asarray(a.T_world_hand), atol=1e-6)
    assert float(np.max(np.asarray(a.fitness))) > 0  # the poses grasp something


def test_evaluate_vmaps_over_designs():
    from scoopjax.model import cloud as cloud_lib
    from scoopjax.model import objective as obj_lib

    pts = jnp.asarray(sphere_cloud(64), jnp.float32)
    m = jnp.ones(64, bool)
    center = jnp.mean(pts, 0)
    fp = obj_lib.footprint(pts, m, CFG)
    x = jnp.array([-0.5236, 0.5236, 0.04, 0.0, 0.0])  # θ ∓30°, d = 40 mm: the 180 mm fingers reach the ball
    hands = _designs()
    f = lambda h: obj_lib.evaluate_one(x, pts - center * jnp.array([1, 1, 0]), m, center - center * jnp.array([1, 1, 0]),
                                       jnp.asarray(0.0375), fp, h, CFG).fitness
    batched = jax.jit(jax.vmap(f))(_stack(*hands))
    single = [jax.jit(f)(h) for h in hands]
    np.testing.assert_allclose(np.asarray(batched), np.asarray(single), rtol=1e-6, atol=1e-7)
    assert float(single[0]) != float(single[1])  # the two designs do differ
    del cloud_lib


@pytest.mark.slow  # two plan compiles (~25 s on a quiet 2-core machine); the default suite has test_evaluate_vmaps_over_designs
def test_plan_batch_designs_as_data_no_recompile_and_equal_to_per_design_plans():
    pts = sphere_cloud(128)
    keys = jax.random.split(jax.random.key(5), 2)
    a, b = _designs()
    pb = scoopjax.plan_batch([pts, pts], [0, 0, 1], keys=keys, hand=_stack(a, b), config=CFG, search=SEARCH)
    size = planner._plan_batch_jit._cache_size()
    for i, h in enumerate((a, b)):
        p1 = scoopjax.plan_batch([pts], [0, 0, 1], keys=keys[i:i + 1], hand=h, config=CFG, search=SEARCH)
        np.testing.assert_array_equal(np.asarray(pb.x[i]), np.asarray(p1.x[0]))
        np.testing.assert_array_equal(np.asarray(pb.fitness[i]), np.asarray(p1.fitness[0]))
    assert not np.array_equal(np.asarray(pb.T_world_hand[0]), np.asarray(pb.T_world_hand[1]))
    size = planner._plan_batch_jit._cache_size()
    # Other design values of the same shapes (design b now first, with its key): no new compilation.
    c = dataclasses.replace(b, scoop_length=0.18, phalanx_length=0.05, d_offset=-0.03)
    pc = scoopjax.plan_batch([pts, pts], [0, 0, 1], keys=keys[::-1], hand=_stack(b, c), config=CFG, search=SEARCH)
    assert planner._plan_batch_jit._cache_size() == size
    np.testing.assert_array_equal(np.asarray(pc.x[0]), np.asarray(pb.x[1]))
    assert not np.array_equal(np.asarray(pc.x[1]), np.asarray(pb.x[0]))  # design c plans differently


def test_plan_batch_rejects_a_hand_batch_of_the_wrong_size():
    a, b = _designs()
    with pytest.raises(ValueError, match=r"hand: .*shape \(3,\)"):
        scoopjax.plan_batch([sphere_cloud(64)] * 3, [0, 0, 1], hand=_stack(a, b), config=CFG, search=SEARCH)


def test_identified_preset_keeps_the_default_and_is_documented():
    from scoopjax.model import hand as hand_lib

    ident = HandParams.identified()
    assert HandParams().scoop_length == 0.160 and HandParams().d_offset == 0.0  # the default is not switched
    assert ident != HandParams()
    assert "identified from the paper's published results" in HandParams.identified.__doc__
    # The paper's qualitative fact: the fingers reach at least as far as the scoop.
    assert ident.n_phalanges * ident.phalanx_length >= ident.scoop_length
    assert hand_lib.IDENTIFIED_FIT["fit"].startswith("Table I") and "Fig. 9" in hand_lib.IDENTIFIED_FIT["validation"]


def _identify():
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
    import identify_hand

    return identify_hand


def test_table1_loss_is_zero_on_the_paper_and_counts_orderings():
    ih = _identify()
    from table1_fo1_vs_fo2 import PAPER_D_MM

    paper = {nm: {"fo1": v[0], "fo2": v[1]} for nm, v in PAPER_D_MM.items()}
    r = ih.table1_loss(paper)
    assert r["rms_mm"] == 0.0 and r["loss"] == 0.0
    assert (r["fo2_lower_mean"], r["fo2_lower_std"], r["objects"]) == (11, 11, 11)
    assert r["fo2_mean_d_mm"] == pytest.approx(np.mean([v[1][0] for v in PAPER_D_MM.values()]))
    swapped = dict(paper, apple={"fo1": paper["apple"]["fo2"], "fo2": paper["apple"]["fo1"]})
    r2 = ih.table1_loss(swapped)
    assert (r2["fo2_lower_mean"], r2["fo2_lower_std"]) == (10, 10)
    assert r2["loss"] == pytest.approx(r2["rms_mm"] + 2 * ih.ORDER_PENALTY_MM)


def test_genes_round_trip_and_map_to_the_hand():
    ih = _identify()
    g = ih.default_genes()
    h = ih.hand_of(g)
    for f in dataclasses.fields(HandParams):  # today's design, written as genes, is today's hand
        assert getattr(h, f.name) == pytest.approx(getattr(HandParams(), f.name), rel=1e-12, abs=1e-15), f.name
    u = np.linspace(0.1, 0.9, len(ih.GENES))
    np.testing.assert_allclose(ih.unit_of_genes(ih.genes_of_unit(u)), u, atol=1e-12)
    hu = ih.hand_of(ih.genes_of_unit(u))
    assert hu.n_phalanges * hu.phalanx_length >= hu.scoop_length  # ratio gene ≥ 1
    b = ih.bounds_of({**g, "d_min_mm": -30.0})
    assert float(b.lower[2]) == 0.0 and float(b.upper[2]) == pytest.approx(0.110)  # [-30, 80] mm from the shifted origin


def test_design_space_maps_the_unit_cube_and_rejects_bad_genes():
    from scoopjax.workflows.design import DesignSpace, Gene

    space = DesignSpace.default()
    h = space.hands(np.array([[0.5] * 5, [2.0, -1.0, 0.25, 0.5, 0.5]]))
    assert jnp.shape(h.scoop_length) == (2,) and jnp.shape(h.palm_height) == (2,)
    np.testing.assert_allclose(np.asarray(h.scoop_length), [0.14, 0.20], rtol=1e-6)  # clipped to the range
    np.testing.assert_allclose(np.asarray(h.phalanx_length), [0.035, 0.0275], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(h.palm_height), [HandParams().palm_height] * 2, rtol=1e-6)
    with pytest.raises(ValueError, match="n_phalanges: not a traced float field"):
        DesignSpace((Gene("n_phalanges", 3.0, 5.0),))
    with pytest.raises(ValueError, match="flex_max: not a traced float field"):
        DesignSpace((Gene("flex_max", 0.9, 1.2),))


def test_co_design_climbs_a_known_optimum_with_fixed_seeds():
    from scoopjax.workflows.design import DesignSpace, co_design

    space = DesignSpace.default()
    target = np.array([0.15, 0.06, 0.04, 0.04, 0.07])  # the toy score's maximum, inside the ranges
    spans = np.array([g.span for g in space.genes])

    def score(h):
        v = np.stack([np.asarray(getattr(h, g.name)) for g in space.genes], axis=1)
        return -np.sum(((v - target) / spans) ** 2, axis=1)

    seen = []
    r = co_design(jax.random.key(3), score, space, population=8, generations=20,
                  on_generation=lambda g, U, s: seen.append(g))
    assert seen == list(range(20)) and r.scores.shape == (20, 8)
    assert r.best_score > -0.01  # within 10 % of each range of the optimum (squared sum)
    r2 = co_design(jax.random.key(3), score, space, population=8, generations=20)
    np.testing.assert_array_equal(r.population_unit, r2.population_unit)  # fixed seed: the same run
    with pytest.raises(ValueError, match="population must be at least 4"):
        co_design(jax.random.key(0), score, space, population=2)


# ----------------------------------------------------------------------------------------------
# The simulated score (issue 17, deliverable 3)
# ----------------------------------------------------------------------------------------------

def _scenario(setup, name, pose, yaw, seed, **kw):
    from scoopjax.workflows.scenario import TrialSpec

    return TrialSpec(f"{setup}/{name}", setup, name, pose, yaw, setup, seed=seed, setup_kw=tuple(kw.items())).scenario()


def test_scenario_bounds_follow_the_design_and_match_the_experiments_rule():
    # Independent reference: the tip lies scoop_length − d_origin_x − d ahead of the object centre,
    # so d ≥ L − d_origin_x − room, clipped to [0, d_max − 10 mm]; the experiments' setups apply
    # the same rule through d_bounds (written separately: scenario_bounds per design, d_bounds per setup).
    from scoopjax.sim import SimScene
    from scoopjax.workflows import scenario as E
    from scoopjax.workflows.scenario import Scenario, scenario_bounds

    lo, hi = [-3.0, 0.0, 0.0, -0.5, -0.3], [0.0, 3.0, 0.08, 0.5, 0.3]
    short = dataclasses.replace(HandParams(), scoop_length=0.10, d_offset=-0.01)  # tip 0.10 − 0.04 = 60 mm ahead
    for room, hand, want in ((0.05, HandParams(), 0.03), (0.05, short, 0.01), (0.20, HandParams(), 0.0),
                             (-0.05, HandParams(), 0.07), (None, short, 0.0)):
        s = Scenario(np.zeros((4, 3)), [0, 0, 1], 0.0, [1, 0, 0], np.zeros((0, 4)), lo, hi, SimScene.box(), room)
        a, b = scenario_bounds(s, hand)
        assert a[2] == pytest.approx(want, abs=1e-12) and b[2] == 0.08
        np.testing.assert_array_equal(np.delete(a, 2), np.delete(np.asarray(lo), 2))
        assert scenario_bounds(s, hand, replan=True)[0][2] == 0.0
        assert E.d_bounds(room, hand) == pytest.approx((want, 0.08), abs=1e-12)
    # the default hand through either path: today's bounds
    assert E.d_bounds(0.05) == E.d_bounds(0.05, HandParams()) == pytest.approx((0.03, 0.08))


def test_experiment_setups_default_unchanged_and_box_sized_for_the_longest_scoop():
    from scoopjax.workflows import scenario as E

    k = jax.random.fold_in(jax.random.key(3), 1)
    a = E.setup_wall(k, "gelatin_box", "default", 0.0, "wall")
    b = E.setup_wall(k, "gelatin_box", "default", 0.0, "wall", hand=HandParams())
    np.testing.assert_array_equal(a.lower, b.lower)
    assert a.info == b.info and a.tip_room == pytest.approx(b.tip_room)
    c = E.setup_wall(k, "gelatin_box", "default", 0.0, "wall", hand=HandParams.identified(), d_max=0.0797)
    assert c.lower[2] < a.lower[2] and c.upper[2] == pytest.approx(0.0797)  # a shorter scoop
    assert E.box_inner_length(0.153, 0.160) == pytest.approx(0.40)  # today's box: 153 mm object + 160 mm scoop
    box = E.setup_box(k, "box", "default", 0.0)
    assert "box_inner_mm" not in box.info  # no fit asked: today's box and records
    from scoopjax.data import synthetic

    big = E.setup_box(k, "chips_can", "lying_y", 0.0, fit_scoop_length=0.20)
    ext = E._target_extent(synthetic.box_scene("chips_can", pose=E.pose_matrix("chips_can", "lying_y")), [0, 1, 0])
    assert big.info["box_inner_mm"][1] == pytest.approx(1e3 * (ext + 0.20 + E.BOX_CLEARANCE))
    assert big.tip_room > 0


def test_scenario_rejects_bad_shapes():
    from scoopjax.sim import SimScene
    from scoopjax.workflows.scenario import Scenario

    with pytest.raises(ValueError, match=r"Scenario.lower must have shape \(5,\)"):
        Scenario(np.zeros((4, 3)), [0, 0, 1], 0.0, [1, 0, 0], np.zeros((0, 4)), [0.0] * 4, [0.0] * 5, SimScene.box())


@pytest.mark.slow  # one planner compile and a few C MuJoCo rollouts (249 s at load 15 on the 2-core machine)
def test_sim_score_is_a_rate_that_matches_direct_simulation_and_does_not_recompile():
    from scoopjax.sim import simulate_batch
    from scoopjax.workflows import design as D
    from scoopjax.workflows import trials

    scen = [_scenario("table", "gelatin_box", "default", 0.3, 1),
            _scenario("wall", "chips_can", "default", 0.0, 2, slide="table")]
    kw = dict(config=CFG, search=SEARCH, chunk=2)
    space = D.DesignSpace.default()
    hands = space.hands(np.array([[0.66, 0.5, 0.5, 0.6, 0.62], [0.2, 0.5, 0.8, 0.5, 0.4]]))
    ev = D.simulated_success(hands, scen, key=jax.random.key(0), **kw)
    assert ev.success.shape == (2, 2) and np.all((ev.rate >= 0) & (ev.rate <= 1))
    fn = trials._plan_fn(CFG, SEARCH, "fo2")
    size = fn._cache_size()
    # Independent check: the same plans executed directly with the MJCF of the same design.
    for i in range(2):
        h = D.design_at(hands, i)
        for s, rec in enumerate(ev.records[i]):
            if rec["failure"] == "planner":
                assert not rec["grasp_found"] and not ev.success[i, s]
                continue
            r = simulate_batch([rec], [scen[s].sim_scene], hand=h)[0]
            assert r.success == ev.success[i, s] and (r.failure or "") == (rec["failure"] or "")
    # The score is the mean of the outcomes, and other designs of the same shapes reuse the program.
    score = D.sim_score(scen, key=jax.random.key(0), **kw)
    other = space.hands(np.array([[0.9, 0.3, 0.2, 0.5, 0.5], [0.1, 0.9, 0.4, 0.3, 0.7]]))
    s2 = score(other)
    assert s2.shape == (2,) and np.all((s2 >= 0) & (s2 <= 1))
    assert fn._cache_size() == size == 1


@pytest.mark.slow  # benchmarks/co_design.py --quick end to end, twice (126 s at load 7-9 on the 2-core machine)
def test_co_design_script_quick_writes_outputs_and_resumes(tmp_path):
    import json
    import os
    import subprocess

    root = pathlib.Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, str(root / "benchmarks" / "co_design.py"), "--quick", "--out", str(tmp_path)]
    r = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    recs = [json.loads(x) for x in (tmp_path / "co_design.jsonl").read_text().splitlines() if x.strip()]
    checks = [x for x in recs if x["stage"] == "check"]
    assert {x["name"] for x in checks} >= {"default", "identified", "longer_scoop", "shorter_fingers", "best"}
    for x in recs:
        assert 0 <= x["success"] <= x["n"] and x["rate"] == pytest.approx(x["success"] / x["n"])
        assert sum(c[1] for c in x["by_condition"].values()) == x["n"]
        for s in x["scenarios"]:
            assert s["success"] == (s["failure"] == "")  # honest success: every failure has a kind
            assert s["failure"] != "planner" or not s["grasp_found"]
    assert (tmp_path / "co_design.png").stat().st_size > 10_000 and "The answer" in (tmp_path / "co_design.md").read_text()
    r2 = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=1800)
    assert r2.returncode == 0, r2.stderr[-3000:]
    s = json.loads((tmp_path / "co_design_summary.json").read_text())
    assert [run["designs_evaluated"] for run in s["runs"]][-1] == 0  # the rerun recomputed nothing
    assert len((tmp_path / "co_design.jsonl").read_text().splitlines()) == len(recs)
