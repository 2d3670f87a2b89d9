"""The paper-reproduction benchmarks run end to end in ``--quick`` mode and resume (issue 6)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # the four paper-reproduction scripts in --quick mode, each a subprocess that compiles the planner and simulates (minutes on 2 cores); CI runs them in its slow pass

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "benchmarks"


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    # one persistent compilation cache for the module: the scripts share compiled shapes
    e["JAX_COMPILATION_CACHE_DIR"] = str(tmp_path_factory.mktemp("jax_cache"))
    e["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
    return e


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("results")


def _run(script: str, out: pathlib.Path, env: dict, *extra: str) -> str:
    r = subprocess.run([sys.executable, str(SCRIPTS / script), "--quick", "--out", str(out), *extra],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


def _lines(p: pathlib.Path) -> list[dict]:
    return [json.loads(x) for x in p.read_text().splitlines() if x.strip()]


def _check_summary(p: pathlib.Path) -> dict:
    s = json.loads(p.read_text())
    assert s["git_commit"] and s["machine"]["cpu_count"] >= 1 and "config" in s or "source" in s
    return s


def test_table1_quick_and_resume(out, env):
    _run("table1_fo1_vs_fo2.py", out, env)
    recs = _lines(out / "table1_fo1_vs_fo2.jsonl")
    assert len(recs) == 4 and {r["objective"] for r in recs} == {"fo1", "fo2"}
    for r in recs:
        assert 0.0 <= r["d_mm"] <= 80.0 and -180.0 <= r["theta_r_deg"] <= 0.0 and r["fitness"] >= 0.0
    s = _check_summary(out / "table1_fo1_vs_fo2_summary.json")
    assert set(s["per_object"]) == {"apple", "gelatin_box"}
    md = (out / "table1_fo1_vs_fo2.md").read_text()
    assert "28.2 ± 4.26" in md and "d (mm)" in md  # the paper's apple fo1 next to ours
    assert (out / "table1_fo1_vs_fo2.png").stat().st_size > 0
    # a rerun finds every trial done: nothing is appended
    _run("table1_fo1_vs_fo2.py", out, env)
    assert len(_lines(out / "table1_fo1_vs_fo2.jsonl")) == 4


def test_table3_fig9_quick_and_resume(out, env):
    _run("table3_success.py", out, env)
    p = out / "table3_success.jsonl"
    assert "NaN" not in p.read_text()  # undefined values (the slip of an early-stopped rollout) are null
    recs = _lines(p)
    groups = {r["group"] for r in recs}
    assert groups == {"exp1", "exp2_wall", "exp2_table", "exp3_object", "exp3_box"}
    assert len(recs) == 2 + 2 + 2 + 2 + 2
    kinds = ("planner", "pushed_off", "thrown", "dropped", "not_lifted", "diverged")
    for r in recs:
        assert isinstance(r["success"], bool) and (r["success"] or r["reason"])  # failures keep the reason
        assert r["height_mm"] > 0 and r["weight_g"] > 0
        assert r["success"] or r["failure"] in kinds
        if r["success"]:  # the paper's rule: picked up and still held at the end
            assert r["grasp_found"] and r["lift_mm"] >= 50.0 and r["held_at_end"]
        assert r.get("with_finger", False) == (r["success"] and r.get("finger_at_lift", False))
        assert not r.get("disturbance") or r["success"]  # the disturbance rule needs the paper's first
        if r.get("failure") == "planner":  # no plan executed that cannot grasp
            assert not r["grasp_found"] and "lift_mm" not in r
        else:
            assert r["grasp_found"] and "push_mm" in r and r["start_collisions"] == []
    s = _check_summary(out / "table3_success_summary.json")
    assert s["config"]["reduced_counts"] is True
    assert s["counts"]["exp1"]["paper_total"] == "94/110"
    n_ok = sum(r["success"] for r in recs if r["group"] == "exp1")
    assert s["counts"]["exp1"]["total"] == s["counts"]["exp1"]["paper"] == f"{n_ok}/2"
    for g in groups:  # the three rules side by side (the quick run pays for the disturbance phase too)
        c = s["counts"][g]
        assert c["with_finger"].endswith("/2") and (c["disturbance"].endswith("/2") or c["disturbance"] == "not run")
    md = (out / "table3_success.md").read_text()
    for paper in ("94/110", "56/99", "85/99", "8/9", "7/9"):
        assert paper in md
    assert "with finger" in md and "disturbance" in md and "Failure taxonomy" in md
    # resume: drop the last record as if the run had been interrupted; only that one is redone
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[:-1]) + "\n")
    _run("table3_success.py", out, env)
    again = _lines(p)
    assert len(again) == len(recs) and [r["id"] for r in again[:-1]] == [r["id"] for r in recs[:-1]]

    _run("fig9.py", out, env)
    f = json.loads((out / "fig9_summary.json").read_text())
    assert f["n"] == 2 and set(f["pearson_with_height"]) == {"theta_r_deg", "theta_l_deg"}
    assert (out / "fig9.png").stat().st_size > 0 and "−0.82" in (out / "fig9.md").read_text()


def test_fo1_vs_fo2_quick(out, env):
    _run("fo1_vs_fo2_success.py", out, env)
    recs = _lines(out / "fo1_vs_fo2_success.jsonl")
    assert len(recs) == 4
    s = _check_summary(out / "fo1_vs_fo2_success_summary.json")
    assert s["paper"] == {"fo1": "9/15", "fo2": "14/15"}
    # paired scenes: the same pose and yaw for both objectives
    by = {(r["object"], r["id"].split("/")[-1]): [] for r in recs}
    for r in recs:
        by[(r["object"], r["id"].split("/")[-1])].append((r["pose"], r["yaw_deg"], r["cloud_seed"]))
    assert all(len(set(v)) == 1 for v in by.values())


def test_search_quality_quick_and_resume(out, env):
    """Every setting's quality is its fitness over the strong optimum of the same cloud; a no-stall
    setting runs every generation; a rerun appends nothing."""
    _run("search_quality.py", out, env)
    recs = {r["id"]: r for r in _lines(out / "search_quality.jsonl")}
    assert len(recs) == 2 * (1 + 5) + 2 * 3  # per hand: the strong optimum, 5 settings, 3 Fig. 9 searches
    for dn in ("default", "identified"):
        strong = recs[f"strong/{dn}/400"]
        best = dict(zip(strong["objects"], strong["strong_fitness"], strict=True))
        for sn in ("paper", "no_stall", "pop2x", "pop4x", "gens2x"):
            r = recs[f"ga/{dn}/{sn}"]
            want = [f / max(best[lbl[0]], f, 1e-12) for lbl, f in zip(r["labels"], r["fitness"], strict=True)]
            assert r["ratio"] == pytest.approx(want, rel=1e-12) and 0.0 <= r["ratio_min"] <= r["ratio_mean"] <= 1.0
            if sn != "paper":
                assert r["generations_mean"] == r["max_generations"]
    for r in (r for r in recs.values() if r["id"].startswith("fig9/")):
        st = r["fig9"]["centre"]
        assert 0 <= st["theta_within_21deg"] <= st["n"] and 0.0 <= st["d_in_0_5mm_share"] <= 1.0
    s = _check_summary(out / "search_quality_summary.json")
    assert "strong optimum" in s["verdict"] and (out / "search_quality.png").stat().st_size > 0
    _run("search_quality.py", out, env)
    assert len(_lines(out / "search_quality.jsonl")) == len(recs)
