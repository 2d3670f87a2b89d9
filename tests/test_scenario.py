"""The one trial type (workflows.scenario), its records (workflows.records) and their summaries
(workflows.outcomes), each against an independent reference: NumPy recounts, the scene's own
geometry, the JSON file on disk."""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoopjax.data import synthetic
from scoopjax.model.hand import HandParams
from scoopjax.workflows import outcomes, records, scenario
from scoopjax.workflows.scenario import Scenario, TrialSpec, scenario_bounds

KINDS = ("", "planner", "pushed_off", "thrown", "dropped", "not_lifted", "diverged")
ABS_M = 1e-9
"""Tolerance of recomputed lengths (m): float64 arithmetic on the same inputs."""
F32_M = 1e-7
"""Tolerance between a float32-stored bound and its float64 recomputation (m)."""


@st.composite
def _records(draw):
    n = draw(st.integers(0, 30))
    disturbance_run = draw(st.booleans())
    recs = []
    for i in range(n):
        kind = draw(st.sampled_from(KINDS))
        r = {"id": f"t/{i}", "success": kind == "", "with_finger": draw(st.booleans()) and kind == ""}
        if kind:
            r["failure"] = kind
        if disturbance_run and kind != "planner":
            r["disturbance"] = draw(st.booleans()) and kind == ""
        if kind != "planner":  # simulated: the slide and force fields
            r["push_mm"] = draw(st.one_of(st.none(), st.floats(0.0, 80.0)))
            r["weight_g"] = draw(st.floats(10.0, 900.0))
            r["peak_finger_force_n"] = draw(st.floats(0.0, 30.0))
        r["replanned"] = draw(st.booleans())
        recs.append(r)
    return recs


@settings(max_examples=60, deadline=None)
@given(_records())
def test_rule_counts_and_taxonomy_match_a_numpy_recount(recs):
    success = np.array([r["success"] for r in recs], bool)
    finger = np.array([r.get("with_finger", False) for r in recs], bool)
    kinds = np.array([r.get("failure", "") for r in recs], dtype=object)
    n = len(recs)
    counts = outcomes.rule_counts(recs)
    assert counts["paper"] == f"{int(success.sum())}/{n}"
    assert counts["with_finger"] == f"{int(finger.sum())}/{n}"
    if any("disturbance" in r for r in recs):
        dist = np.array([bool(r.get("disturbance")) for r in recs], bool)
        assert counts["disturbance"] == f"{int(dist.sum())}/{n}"
    else:
        assert counts["disturbance"] == "not run"
    t = outcomes.taxonomy(recs)
    assert t["trials"] == n and t["success"] == int(success.sum())
    for k in outcomes.FAILURE_KINDS:
        assert t["failures"][k] == int(np.sum(kinds == k)), k
    assert t["success"] + sum(t["failures"].values()) == n  # every trial is a success or one failure kind
    sim = np.array(["push_mm" in r for r in recs], bool)
    assert t["simulated"] == int(sim.sum())
    push = np.array([r["push_mm"] for r in recs if r.get("push_mm") is not None], float)
    if push.size:
        assert t["median_push_mm"] == pytest.approx(float(np.median(push)), abs=1e-12)
    else:
        assert np.isnan(t["median_push_mm"])


def test_mean_std_matches_numpy():
    v = np.random.default_rng(0).normal(size=17)
    m, s = outcomes.mean_std(v)
    assert m == pytest.approx(float(np.mean(v)), abs=1e-12) and s == pytest.approx(float(np.std(v, ddof=1)), abs=1e-12)


def test_trial_log_resumes_and_skips_a_cut_line(tmp_path):
    p = tmp_path / "trials.jsonl"
    log = records.TrialLog(p)
    log.append({"id": "a", "x": 1})
    log.append({"id": "b", "x": 2})
    with p.open("a") as f:
        f.write('{"id": "c", "x"')  # an interrupted write
    again = records.TrialLog(p)
    assert sorted(again.records) == ["a", "b"] and again.done("b") and not again.done("c")
    assert [json.loads(x)["id"] for x in p.read_text().splitlines()[:2]] == ["a", "b"]
    with pytest.raises(ValueError):
        again.append({"id": "d", "lift_mm": float("inf")})  # not JSON: undefined values are null


def test_write_summary_is_json_with_machine_and_compute_time(tmp_path):
    recs = [{"plan_s_per_trial": 1.5, "sim_s_per_trial": 0.25}, {"plan_s_per_trial": 0.5}]
    p = records.write_summary(tmp_path, "demo", {"_records": recs, "value": np.float32(2.0)})
    s = json.loads(p.read_text())
    assert s["trials_compute_s"] == {"plan_s": 2.0, "sim_s": 0.25} and s["value"] == 2.0
    assert s["machine"]["cpu_count"] >= 1 and s["benchmark"] == "demo"


@pytest.mark.parametrize("slide", ["wall", "table"])
def test_wall_trial_geometry_matches_the_scene(slide):
    spec = TrialSpec(f"w/{slide}", "exp2", "gelatin_box", "default", 0.0, "wall", seed=5, setup_kw=(("slide", slide),))
    sc = spec.scenario()
    assert sc.label == spec.id and sc.info["scene"] == f"wall/{slide}"
    wy = synthetic.WALL_Y
    c = sc.cloud.mean(0)
    if slide == "wall":  # slide down the wall (normal −y, plane y = WALL_Y) toward the table z = 0
        np.testing.assert_array_equal(sc.plane_normal, [0.0, -1.0, 0.0])
        assert sc.plane_offset == pytest.approx(-wy, abs=ABS_M)
        assert sc.tip_room == pytest.approx(c[2], abs=ABS_M)
    else:  # slide on the table toward the wall
        np.testing.assert_array_equal(sc.plane_normal, [0.0, 0.0, 1.0])
        assert sc.plane_offset == 0.0
        assert sc.tip_room == pytest.approx(wy - c[1], abs=ABS_M)
    # d's lower bound: the default scoop's tip (scoop_length − d_origin_x ahead of the centre) stops at the constraint
    h = HandParams()
    want = min(max(0.0, float(h.scoop_length) - float(h.d_origin_x) - sc.tip_room), scenario.D_MAX - 0.01)
    assert sc.lower[2] == pytest.approx(want, abs=F32_M) and sc.upper[2] == pytest.approx(scenario.D_MAX, abs=F32_M)
    assert sc.info["d_bounds_mm"][0] == pytest.approx(1e3 * want, abs=1e-6)
    # the per-design path (scenario_bounds) agrees with the setup's (d_bounds) for the same hand
    lo, hi = scenario_bounds(sc, h)
    assert lo[2] == pytest.approx(sc.lower[2], abs=F32_M) and hi[2] == sc.upper[2]
    # γ is bounded to ±30° ahead of a constraint
    assert sc.lower[3] == pytest.approx(-np.pi / 6, abs=1e-6) and sc.upper[3] == pytest.approx(np.pi / 6, abs=1e-6)


def test_the_same_spec_builds_the_same_trial_and_the_cloud_seed_decides_the_cloud():
    a = TrialSpec("a", "exp1", "apple", "default", 0.4, "table", seed=3).scenario()
    b = TrialSpec("b", "exp1", "apple", "default", 0.4, "table", seed=3).scenario()
    c = TrialSpec("c", "exp1", "apple", "default", 0.4, "table", seed=9, cloud_seed=3).scenario()
    d = TrialSpec("d", "exp1", "apple", "default", 0.4, "table", seed=4).scenario()
    np.testing.assert_array_equal(a.cloud, b.cloud)
    np.testing.assert_array_equal(a.cloud, c.cloud)
    assert not np.array_equal(a.cloud, d.cloud)
    # the open table: no constraint ahead, d in [0, D_MAX], the plane z = 0 under the object
    assert a.tip_room is None and a.lower[2] == 0.0 and a.upper[2] == pytest.approx(scenario.D_MAX, abs=F32_M)
    assert float(a.cloud[:, 2].min()) > -0.01  # on the table, within the depth noise
    assert float(a.cloud[:, 2].max()) == pytest.approx(a.height_m, abs=0.01)  # the camera sees the top (10 mm: noise)


def test_box_sized_for_a_long_scoop_and_the_module_box_left_alone():
    before = tuple(synthetic.OPEN_BOX_INNER)
    sc = scenario.setup_box(jax.random.key(2), "chips_can", "lying_y", 0.0, fit_scoop_length=0.20)
    assert tuple(synthetic.OPEN_BOX_INNER) == before  # the temporary size is restored
    ly = sc.info["box_inner_mm"][1] / 1e3
    assert ly > before[1]
    # the far wall y = ly / 2 is an obstacle plane, and the room ahead is measured to it
    assert [0.0, -1.0, 0.0, -ly / 2] in sc.obstacles.tolist()
    assert sc.tip_room == pytest.approx(ly / 2 - float(sc.cloud.mean(0)[1]), abs=ABS_M)


def test_scenario_names_a_bad_shape():
    from scoopjax.sim import SimScene

    with pytest.raises(ValueError, match=r"Scenario.plane_normal must have shape \(3,\)"):
        Scenario(np.zeros((4, 3)), [0, 1], 0.0, [1, 0, 0], np.zeros((0, 4)), [0.0] * 5, [0.0] * 5, SimScene.box())
