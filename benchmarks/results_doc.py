"""Write docs/results.md from the committed benchmark JSON (numbers are never typed twice).

Every number in docs/results.md is read here from ``benchmarks/results/*_summary.json`` or
``benchmarks/results/bench_*.json``; the prose around the tables carries no measured number of its
own. Re-run a benchmark, then this script, and commit both::

    python benchmarks/results_doc.py            # writes docs/results.md
    python benchmarks/results_doc.py --check    # exit 1 if docs/results.md is out of date

``tests/test_results_doc.py`` checks that the committed page equals this script's output.
Standard library only (no scoopjax import): the page is a function of the JSON files alone.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
OUT = ROOT / "docs" / "results.md"
LINK = "../benchmarks/results/"
"""Links from docs/results.md to the result files (relative to docs/)."""

EXPERIMENTS = [
    ("exp1", "Exp. 1, on the table"),
    ("exp2_wall", "Exp. 2, object at a wall, slide on the wall"),
    ("exp2_table", "Exp. 2, object at a wall, slide on the table"),
    ("exp3_object", "Exp. 3, slide on the cracker box"),
    ("exp3_box", "Exp. 3, inside an open box"),
]
"""Table III's conditions: key in the summaries, label on the page."""

FAILURES = ["planner", "pushed_off", "thrown", "dropped", "not_lifted", "slipped", "caught_without_fingers", "diverged"]
"""Failure kinds in the order the tables list them (a kind absent from every row is left out)."""


def load(name: str) -> dict:
    """One result file of benchmarks/results, parsed."""
    return json.loads((RESULTS / name).read_text())


def link(name: str) -> str:
    """A markdown link to a result file."""
    return f"[`{name}`]({LINK}{name})"


def commit(d: dict) -> str:
    """The short commit a result was measured at (``+dirty`` kept: the tree had local changes)."""
    c = d.get("git_commit") or d.get("commit") or "?"
    return c[:7] + ("+dirty" if c.endswith("+dirty") else "")


def when(d: dict) -> str:
    """The UTC time a result was written, to the minute, or '?' when the file does not say."""
    w = d.get("written") or d.get("date_utc")
    return w[:16].replace("T", " ") if w else "?"


def source(d: dict, name: str) -> str:
    """The provenance line under a table: file, commit, time."""
    w = when(d)
    return f"Source: {link(name)}, commit `{commit(d)}`" + (f", written {w} UTC." if w != "?" else ".")


def table(header: list[str], rows: list[list]) -> list[str]:
    """A markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out


def num(fraction: str) -> int:
    """The count of an 'a/b' string."""
    return int(fraction.split("/")[0])


def f(x: float, digits: int = 2) -> str:
    """A float with a fixed number of decimals."""
    return f"{x:.{digits}f}"


def thousands(x: float) -> str:
    """An integer rate with a thin space between thousands (10 200/s)."""
    return f"{round(x):,}".replace(",", "\u202f")


def pct(x: float) -> str:
    """A share as a whole percentage."""
    return f"{100 * x:.0f} %"


def jitter(base: dict, reruns: list[dict], key) -> str:
    """± the largest change of a count over the jittered re-runs of the same plans ('' when none)."""
    b = key(base)
    delta = max((abs(key(r) - b) for r in reruns), default=0)
    return f" ± {delta}" if delta else ""


def failure_table(rows: list[tuple[str, dict]]) -> list[str]:
    """Failure kinds per row, from taxonomy dicts ({'failures': {...}} or a plain kind -> count)."""
    kinds = [k for k in FAILURES if any(t.get(k, 0) for _, t in rows)]
    return table(["", *[k.replace("_", " ") for k in kinds]], [[label, *[t.get(k, 0) for k in kinds]] for label, t in rows])


# ----------------------------------------------------------------------------------------------
def paper_section() -> list[str]:
    """Table III, fo1 vs fo2, Table I, Fig. 9: the paper's experiments, simulated."""
    t3 = load("table3_success_summary.json")
    jit = [load(f"jitter{i}/table3_success_summary.json") for i in (1, 2)]
    fo = load("fo1_vs_fo2_success_summary.json")
    fojit = [load(f"jitter{i}/fo1_vs_fo2_success_summary.json") for i in (1, 2)]
    t1 = load("table1_fo1_vs_fo2_summary.json")
    f9 = load("fig9_summary.json")
    paper = t3["paper"]["totals"]
    out = [
        "## Reproducing the paper (simulated, the paper's success rule)",
        "",
        "Each trial draws a partial, noisy camera view of the object, plans with the GA and executes the",
        "plan in C MuJoCo. Success by three rules (`scoopjax.sim.success`, `docs/simulation.md`):",
        "**paper** (picked up and still held at the final position, the paper's own rule), **with finger**",
        "(and a finger on the object at the end of the lift) and **disturbance** (and the object stays put",
        "under its own weight pushed along the six world directions). ± is the largest change over the two",
        "re-runs of the same plans with the start pose jittered by 0.5 mm / 0.5° (`jitter1/`, `jitter2/`):",
        "the labels' own noise.",
        "",
    ]
    rows = []
    for key, label in EXPERIMENTS:
        c = t3["counts"][key]
        pm = jitter(c, [j["counts"][key] for j in jit], lambda d: num(d["paper"]))
        a, b = paper[key]
        rows.append([label, f"{a}/{b}", f"**{c['paper']}{pm}**", c["with_finger"], c["disturbance"],
                     c["taxonomy"]["failures"]["planner"]])
    cf = fo["counts"]
    pm1 = jitter(cf["fo1"], [j["counts"]["fo1"] for j in fojit], lambda d: num(d["paper"]))
    pm2 = jitter(cf["fo2"], [j["counts"]["fo2"] for j in fojit], lambda d: num(d["paper"]))
    rows.append(["fo1 vs fo2 (apple, chips can, box)", f"{fo['paper']['fo1']} vs {fo['paper']['fo2']}",
                 f"**{cf['fo1']['paper']}{pm1} vs {cf['fo2']['paper']}{pm2}**",
                 f"{cf['fo1']['with_finger']} vs {cf['fo2']['with_finger']}",
                 f"{cf['fo1']['disturbance']} vs {cf['fo2']['disturbance']}",
                 f"{fo['taxonomy']['fo1']['failures']['planner']}, {fo['taxonomy']['fo2']['failures']['planner']}"])
    out += table(["", "paper (real robot)", "paper rule", "with finger", "disturbance", "no grasp found"], rows)
    out += ["", source(t3, "table3_success_summary.json") + " " + source(fo, "fo1_vs_fo2_success_summary.json"),
            f"Per object: {link('table3_success.md')}, {link('fo1_vs_fo2_success.md')}.", ""]

    out += ["Failures by the paper rule (a trial counts once, by its first failure; *planner*: no grasp found):", ""]
    out += failure_table([(label, t3["counts"][key]["taxonomy"]["failures"]) for key, label in EXPERIMENTS])

    ag = t1["agreement"]
    fo2_means = [o["fo2"]["d_mm"]["mean"] for o in t1["per_object"].values()]
    paper_means = [v[1][0] for v in t1["paper_d_mm"].values()]  # (fo1, fo2) × (mean, std)
    pr = f9["paper"]["pearson_with_height"]
    mine = f9["pearson_with_height"]
    th = f9["paper"]["share_theta_in_21deg"]
    out += ["", "Table I and Fig. 9 (plans only; the model's optimum, not the physics):", ""]
    out += table(["", "paper", "scoopjax"], [
        ["objects where fo2 gives a lower mean d than fo1", f"{ag['objects']}/{ag['objects']}", f"{ag['fo2_lower_mean']}/{ag['objects']}"],
        ["objects where fo2 gives a lower spread of d", f"{ag['objects']}/{ag['objects']}", f"{ag['fo2_lower_std']}/{ag['objects']}"],
        ["mean d over the objects, fo2", f"{f(statistics.mean(paper_means), 1)} mm", f"{f(statistics.mean(fo2_means), 1)} mm"],
        ["Pearson ρ(θR, h), ρ(θL, h)", f"{f(pr['theta_r_deg'])}, {f(pr['theta_l_deg'])}", f"{f(mine['theta_r_deg'])}, {f(mine['theta_l_deg'])}"],
        ["plans with both θ within 21°", f"{th[0]}/{th[1]}", f9["theta_within_21deg"]],
        ["share of d in [0, 5] mm", pct(f9["paper"]["share_d_0_5mm"]), pct(f9["d_in_0_5mm_share"])],
    ])
    out += ["", source(t1, "table1_fo1_vs_fo2_summary.json") + " " + source(f9, "fig9_summary.json"),
            f"The discussion of each result and what was tried: {link('REPRODUCING.md')}, {link('sim_fidelity.md')}.", ""]
    return out


def verify_section() -> list[str]:
    """Sim-verified planning: the paper's trials with and without verification, and its cost."""
    v = load("verify_study_summary.json")
    b = load("bench_verify.json")
    rows = []
    for key, label in [*EXPERIMENTS, ("fo1", "fo1 trials"), ("fo2", "fo2 trials")]:
        t = v["tally"][key]
        rows.append([label, f"{t['without']} → **{t['with']}** of {t['n']}",
                     f"{t['without_heldout'][0]} → {t['with_heldout'][0]} of {t['with_heldout'][1]}",
                     pct(t["verifier_rate"][0] / t["verifier_rate"][1]), pct(t["fresh_rate"][0] / t["fresh_rate"][1]),
                     f(t["verify_s_median"])])
    out = [
        "## Sim-verified planning (`plan --verify K`)",
        "",
        "The paper's trials planned without and with verification (K = 8 candidates × M = 4 start-pose",
        "perturbations on the collision model built from the cloud), both executed in the true world (the",
        "object's mesh), paired on the same clouds. *Held out*: fresh true-world start poses. *Verifier*:",
        "the cloud model's rate on the draws it chose on; *fresh*: on new draws.",
        "",
    ]
    out += table(["", "without → with", "held-out start poses", "verifier rate", "fresh rate", "verify s (median)"], rows)
    out += ["", source(v, "verify_study_summary.json") + f" Per trial: {link('verify_study.md')}.", ""]
    grid = {(r["K"], r["M"]): r["verification_s"] for r in b["rows"]}
    ks = sorted({k for k, _ in grid})
    ms = sorted({m for _, m in grid})
    out += [f"Time verification adds to one plan (`bench_verify.py`, apple's cloud model; target: {b['target']}):", ""]
    out += table(["K \\ M", *[str(m) for m in ms]], [[str(k), *[f"{f(grid[k, m])} s" for m in ms]] for k in ks])
    out += ["", source(b, "bench_verify.json") + f" {b['note']}.", ""]
    return out


def design_section() -> list[str]:
    """Hand designs: the co-design search, the identified hand in physics, design scoring speed."""
    c = load("co_design_summary.json")
    ih = load("identified_hand_sim_summary.json")
    de = load("bench_design_eval.json")
    conds = list(c["check"][0]["by_condition"])
    rows = []
    for r in c["check"]:
        g = r["genes"]
        rows.append([r["name"].replace("_", " "), f"{g['scoop_length_mm']:.0f} mm", f"{g['finger_length_mm']:.0f} mm",
                     f"**{r['success']}/{r['n']}**", *[f"{a}/{n}" for a, n in (r["by_condition"][k] for k in conds)]])
    out = [
        "## Hand designs in physics",
        "",
        f"`benchmarks/co_design.py`: CMA-ES over scoop length, finger length and the d origin, each design scored on "
        f"{c['config']['search_scenarios']} search scenarios; the reference designs and the best searched ones checked on "
        f"{c['config']['check_scenarios']} other scenarios (simulated success, paper rule):",
        "",
    ]
    out += table(["design", "scoop", "fingers", "check set", *[k.replace("_", " ") for k in conds]], rows)
    out += ["", *c["verdict"], "", source(c, "co_design_summary.json") + f" Details: {link('co_design.md')}.", ""]
    rows = []
    for key, label in EXPERIMENTS[:3]:
        t = ih["counts"][key]
        ti, td = t["taxonomy_identified"]["rules"], t["taxonomy_default"]["rules"]
        rows.append([label, t["paper"], f"**{t['identified']}** ({ti['with_finger']}, {ti['disturbance']})",
                     f"{t['default_committed']} ({td['with_finger']}, {td['disturbance']})"])
    out += ["`HandParams.identified()` (fitted to Table I only, `benchmarks/identify_hand.py`) executed on Table III's",
            "trials: a validation, not a fit. Paper rule (with finger, disturbance):", ""]
    out += table(["", "paper", "identified hand", "default hand"], rows)
    out += ["", source(ih, "identified_hand_sim_summary.json") + f" Fit and validation: {link('identify_hand.md')}.", "",
            f"Scoring one design on Table I ({de['plans_per_design']} plans with the design as data, `bench_design_eval.py`): "
            f"median {f(de['median_s'], 1)} s, at most {f(de['max_s'], 1)} s (target ≤ {f(de['target_s'], 0)} s; compile "
            f"{f(de['compile_s'], 0)} s apart). " + source(de, "bench_design_eval.json"), ""]
    return out


ALGORITHMS = {"ga": "paper GA", "cma_es": "CMA-ES", "de": "DE", "pso": "PSO", "simple_ga": "SimpleGA"}
"""bench_plan's algorithm keys, as the page names them."""

SETTINGS = {
    "paper": "the paper's GA (default: population 50, stall after 3)",
    "no_stall": "the same, all generations",
    "pop2x": "population 100, all generations",
    "pop4x": "population 200, all generations (`SearchConfig.thorough()`, `--thorough`)",
    "gens2x": "population 50, 20 generations",
}
"""search_quality's settings, described."""


def search_section() -> list[str]:
    """Search quality: algorithms, the stall rule, the distance to a strong optimum."""
    p = load("bench_plan.json")
    s = load("search_quality_summary.json")
    algos = sorted(((k, v["final_mean"]) for k, v in p["ga_comparison"].items() if isinstance(v, dict) and "final_mean" in v),
                   key=lambda kv: -kv[1])
    out = ["## Search quality", "",
           f"Mean best fo2 over {len(p['config']['objects'])} objects × {p['config']['seeds']} seeds after "
           f"{p['ga_comparison']['ga']['evaluations'][-1]} evaluations (`bench_plan.py`):", ""]
    out += table(["algorithm", "mean best fo2"], [[ALGORITHMS.get(k, k), f(v, 3)] for k, v in algos])
    out += ["", "The stall rule (δ = 0.05) by stall window W:", ""]
    out += table(["W", "generations (mean / max)", "fitness vs a 30-generation run"],
                 [[k[2:], f"{f(v['generations_mean'], 1)} / {v['generations_max']}", pct(v["fitness_vs_30_generations"])]
                  for k, v in p["stall_rule"].items()])
    out += ["", source(p, "bench_plan.json"), ""]
    by = {(r["design"], r["setting"]): r for r in s["results"]}
    base = {d: by[d, "paper"]["warm_batch_s"] for d in ("default", "identified")}
    rows = [[SETTINGS.get(st, st), by["default", st]["evaluations_max"], f(by["default", st]["ratio_mean"], 3),
             f(by["identified", st]["ratio_mean"], 3), f(by["default", st]["warm_batch_s"] / base["default"], 1)]
            for st in dict.fromkeys(r["setting"] for r in s["results"])]
    out += [f"Against a strong optimum (`search_quality.py`: each cloud's best of {s['config']['strong_evals']}-evaluation "
            f"CMA-ES and DE runs; quality = the plan's fitness over it, mean over the problems; target {s['config']['target']}):", ""]
    out += table(["setting", "evaluations (cap)", "today's hand", "`HandParams.identified()`", "warm time (relative)"], rows)
    out += ["", s["verdict"], "", source(s, "search_quality_summary.json") + f" Details: {link('search_quality.md')}.", ""]
    return out


def robust_section() -> list[str]:
    """Refinement and robust plans."""
    r = load("bench_refine_robust.json")["summary"]
    rr = load("bench_refine_robust.json")
    rs = load("bench_robust_sim.json")
    m = r["mean_fitness"]
    out = ["## Refinement and robust plans", ""]
    out += table(["", "value"], [
        ["runs where refinement raised the exact fitness", f"{r['refine_improved_runs']}/{r['runs']}"],
        ["mean fitness: GA, GA + refinement, equal-time GA", f"{f(m['ga'], 3)}, {f(m['ga_refine'], 3)}, {f(m['ga_equal_time'], 3)}"],
        ["model-scored success on held-out perturbations: fo2, fo2_robust",
         f"{pct(r['robust_heldout_success']['fo2'])}, {pct(r['robust_heldout_success']['fo2_robust'])}"],
    ])
    out += ["", source(rr, "bench_refine_robust.json"), "",
            f"Simulated (`bench_robust_sim.py`, C MuJoCo, start pose σ = {rs['config']['pose_noise_m_rad'][0] * 1e3:.0f} mm, "
            f"{rs['config']['reps_per_plan']} executions per plan; {rs['success_rule']}):", ""]
    rows = [[o.replace("_", " "), f"{v['nominal']['successes']}/{v['nominal']['trials']}",
             f"{v['robust']['successes']}/{v['robust']['trials']}"] for o, v in rs["per_object"].items()]
    t = rs["total"]
    rows.append(["**total**", f"**{t['nominal']['successes']}/{t['nominal']['trials']}**",
                 f"**{t['robust']['successes']}/{t['robust']['trials']}**"])
    out += table(["object", "nominal plan", "robust plan"], rows)
    out += ["", source(rs, "bench_robust_sim.json"), ""]
    return out


def speed_section() -> list[str]:
    """Speed on the 2-core VM: fitness, plan, CLI, segmentation, rollouts, dataset, CoACD."""
    out = ["## Speed (2-core CPU VM, no GPU)", "",
           "Wall times on a VM shared with other jobs, whose speed drifts by up to 2× within an hour: only",
           "numbers measured side by side compare. Each file records the machine, its load and the config.", ""]
    for name, label in [("bench_fitness.json", "last full run"), ("bench_fitness_public.json", "public path, interleaved")]:
        b = load(name)
        keys = [k for k in ("jax_exact", "jax_exact_one_device", "jax_plain_vmap", "jax_public") if k in next(iter(b["results"].values()))]
        rows = []
        for obj, res in b["results"].items():
            row = [obj, *[thousands(res[k]["evals_per_s"]) for k in keys]]
            if "jax_public" in keys:
                row.append(thousands(res["jax_public"]["internal_evals_per_s"]))
            if "speedup_exact_vs_reference" in res:
                row.append(f"{res['speedup_exact_vs_reference']:.0f}×")
            rows.append(row)
        head = ["object", *[k.replace("jax_", "").replace("_", " ") for k in keys]]
        if "jax_public" in keys:
            head.append("GA-internal call")
        if "speedup_exact_vs_reference" in next(iter(b["results"].values())):
            head.append("vs NumPy reference")
        out += [f"Fitness evaluations/s, batch {b['config']['batch']}, N = {b['config']['n_points']} "
                f"(`bench_fitness.py`, {label}; target ≥ {thousands(b['targets']['evals_per_s'])}/s):", ""]
        out += table(head, rows) + ["", source(b, name) + f" Load at the end: {f(b['load_avg_end'][0], 1)}.", ""]
    p = load("bench_plan.json")
    lat, bat, tg = p["latency"], p["batch"], p["targets"]
    out += table(["`plan` (`bench_plan.py`)", "measured", "target"], [
        [f"warm `plan`, N = {p['config']['n_points']}, population {p['config']['population']}",
         f"{lat['warm_median_s'] * 1e3:.0f} ms median", f"≤ {tg['warm_plan_s'] * 1e3:.0f} ms"],
        ["first call (compile)", f"{f(lat['first_call_s'], 1)} s", f"≤ {tg['compile_s']:.0f} s"],
        [f"`plan_batch`, {bat['problems']} problems, warm", f"{f(bat['warm_median_s'], 2)} s ({bat['plans_per_s']:.0f} plans/s)",
         f"≤ {f(tg['batch_55_warm_s'], 0)} s"],
    ])
    out += ["", source(p, "bench_plan.json"), ""]
    c = load("bench_cli.json")
    iw = c["interleaved_warm"]
    out += table(["`scoopjax plan FILE` in fresh processes (`bench_cli.py`)", "wall"], [
        ["first call, empty cache", f"{c['runs']['cold_cache_one_file']['wall_s']} s"],
        ["repeat call (median of the interleaved rounds)", f"**{iw['one_file_median_s']} s** ({min(iw['one_file_s'])}–{max(iw['one_file_s'])} s)"],
        ["20 files in one call, repeat", f"**{iw['20_files_median_s']} s** ({min(iw['20_files_s'])}–{max(iw['20_files_s'])} s), {iw['ratio_of_medians']}× one file"],
        ["cache off: one file / 20 files", f"{c['runs']['no_cache_one_file']['wall_s']} s / {c['runs']['no_cache_20_files']['wall_s']} s"],
    ])
    out += ["", source(c, "bench_cli.json"), ""]
    s = load("bench_segment.json")
    rm, rc = s["real_median_of_medians_s"], s["real_cpu_median_of_medians_s"]
    real = [r["default_median_s"] for r in s["real"]]
    out += [f"Segmentation (`bench_segment.py`, target ≤ {s['target_s']} s): real 640 × 480 captures with the defaults, "
            f"wall median {f(rm['default'])} s ({f(min(real))}–{f(max(real))} per capture), CPU {f(rc['default'])} s; "
            f"full resolution {f(rm['full_resolution'])} s. Synthetic renders:", ""]
    out += table(["scene", "object", "segment (median)", "recall", "precision"],
                 [[r["scene"], r["object"].replace("_", " "), f"{f(r['segment_median_s'], 3)} s", f(r["recall"], 3), f(r["precision"], 3)]
                  for r in s["results"]])
    out += ["", source(s, "bench_segment.json") + f" Load before/after: {s['machine']['load_average_1_5_15min_before'][0]}/"
            f"{s['machine']['load_average_1_5_15min_after'][0]}. Real-capture accuracy: `docs/perception.md`.", ""]
    b = load("bench_sim.json")
    r = b["results"][0]
    out += [f"C MuJoCo closed-loop rollouts (`bench_sim.py`, batch {r['batch']}, dt = {r['dt'] * 1e3:.0f} ms, "
            f"{f(r['sim_time_s_mean'], 1)} s simulated on average): **{f(r['rollouts_per_s'], 1)}/s** median, "
            f"{f(r['rollouts_per_s_best'], 1)}/s best of {r['repeats']} (target ≥ 40/s, issue 14). "
            + source(b, "bench_sim.json") + f" Note: {b['note']}. Where the time goes: {link('sim_fidelity_speed.md')}.", ""]
    d = load("bench_dataset.json")
    allruns = [d, *d["reruns"]]
    names = [r["name"] for r in d["runs"]]
    rows = [[n, *[next((f(r["steady_grasps_per_s"]) for r in run["runs"] if r["name"] == n), "—") for run in allruns]] for n in names]
    rows.append(["largest worker RSS (MiB)", *[f"{max(r['max_worker_rss_mib'] for r in run['runs']):.0f}" for run in allruns]])
    tg = d["summary"]["targets"]
    out += [f"Dataset labelling (`bench_dataset.py`, {d['config']['units']} built-in units; steady rows/s, after every worker's "
            f"first shard; targets: segmentation ≥ {tg['segment_2_workers_per_s']:.0f}/s and `--perception none` ≥ "
            f"{tg['none_2_workers_per_s']:.0f}/s on 2 workers, ≥ {tg['speedup']}× from 1 to 2 workers, Ray within "
            f"{tg['ray_within'] * 100:.0f} %, RSS ≤ {tg['worker_rss_mib'] / 1024:.0f} GiB), one column per run:", ""]
    out += table(["run", *[f"{when(run)} (`{commit(run)}`)" for run in allruns]], rows)
    out += ["", f"Source: {link('bench_dataset.json')} (`runs` and `reruns`; the interleaved one-BLAS-thread A/B under "
            "`ab_one_blas_thread`).", ""]
    k = load("bench_coacd.json")
    out += [f"CoACD convex decomposition (`bench_coacd.py`, CoACD {k['coacd']}): {k['note']}.", ""]
    out += table(["mesh", "faces", "watertight", "seconds", "budget reached", "parts"],
                 [[r["mesh"], r["faces"], "yes" if r["watertight"] else "no", r["seconds"], "yes" if r["budget_reached"] else "no", r["parts"]]
                  for r in k["runs"]])
    out += ["", f"Source: {link('bench_coacd.json')} (load at the end {k['machine']['load1_end']}).", ""]
    return out


def render() -> str:
    """The whole page."""
    lines = [
        "# Results",
        "",
        "<!-- Generated by benchmarks/results_doc.py from benchmarks/results/*.json: do not edit by hand. -->",
        "",
        "Every number on this page is read from the benchmark JSON committed in `benchmarks/results/` by",
        "`python benchmarks/results_doc.py`; `tests/test_results_doc.py` checks that the page is up to date.",
        "Each table names its file and the commit it was measured at. How to run the benchmarks:",
        "`benchmarks/results/REPRODUCING.md`; what the numbers mean for the model and the physics:",
        "`docs/model.md`, `docs/simulation.md`.",
        "",
        "Contents: [Reproducing the paper](#reproducing-the-paper-simulated-the-papers-success-rule) ·",
        "[Sim-verified planning](#sim-verified-planning-plan---verify-k) · [Hand designs](#hand-designs-in-physics) ·",
        "[Search quality](#search-quality) · [Refinement and robust plans](#refinement-and-robust-plans) ·",
        "[Speed](#speed-2-core-cpu-vm-no-gpu)",
        "",
    ]
    for section in (paper_section, verify_section, design_section, search_section, robust_section, speed_section):
        lines += section()
    return "\n".join(lines).rstrip("\n") + "\n"


def write_atomic(path: pathlib.Path, text: str) -> None:
    """Write a text file atomically with the usual readable permissions."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise


def main(argv: list[str] | None = None) -> int:
    """Write docs/results.md, or with --check say whether it is up to date (exit 1 if not)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/results.md differs from the JSON's page")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="where to write the page (default docs/results.md)")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        ok = args.out.exists() and args.out.read_text(encoding="utf-8") == text
        print(f"{args.out}: {'up to date' if ok else 'out of date: run python benchmarks/results_doc.py'}")
        return 0 if ok else 1
    write_atomic(args.out, text)
    print(f"wrote {args.out} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
