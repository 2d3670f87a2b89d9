"""Search quality: the planner's GA settings against a strong optimum, on Table I's problems (issue 17).

Every problem is one of Table I's fo2 problems (``identify_hand.table1_problems``: the 11 Table II
objects' view clouds, 5 GA keys each, 512 model points), planned with two hands: today's default
(``HandParams()``, GII in mm, d ∈ [0, 80] mm) and the hand identified from Table I
(``identify_hand_summary.json``, its GII normalisation and d origin).

The **strong optimum** of a cloud is the best of two 20 000-evaluation runs (CMA-ES and differential
evolution, population 100 × 200 generations, evosax). A setting's **quality** on a problem is its best
fitness over the strong optimum's (a setting that beats it scores 1). Settings compared:

- ``paper``: today's default, the paper's GA (population 50, at most 10 generations, stall δ = 0.05
  with window W = 3 after 3 generations);
- ``no_stall``: the same GA run to its 10th generation (no stall stop);
- ``pop2x``, ``pop4x``: population 100 / 200 for 10 generations, no stall stop (2× / 4× the
  evaluations);
- ``gens2x``: population 50 for 20 generations.

A second phase asks whether a stronger search moves the held-out Fig. 9 statistics (issue 17's
validation) toward the paper's: Experiment 1's 110 fo2 plans with the paper's GA, the thorough search
and a strong CMA-ES (20 000 evaluations per problem), for both hands.

Also reported: the generations run, the share of runs whose best improved after generation 1,
whether different objects get different plans, and the warm wall time of one batched call of the
55 problems (compile excluded: each setting is called once to compile, then timed; 2 shared
cores, so the times compare settings run minutes apart, not absolute speeds).

Usage: ``PYTHONPATH=. python benchmarks/search_quality.py [--quick] [--out DIR]``. Resumable: every
(design, setting) result is one JSONL record; a rerun skips those present. Outputs
``search_quality.jsonl``, ``search_quality_summary.json``, ``search_quality.md`` and
``search_quality.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import identify_hand as IH  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax import cache  # noqa: E402
from scoopjax.data import objects  # noqa: E402
from scoopjax.io import atomic_path  # noqa: E402
from scoopjax.workflows import records  # noqa: E402
from scoopjax.workflows.records import RESULTS, TrialLog, progress, write_summary  # noqa: E402

NAME = "search_quality"
STRONG_EVALS = 20_000
TARGET = 0.97  # issue 17: the GA reaches ≥ 97 % of the strong-optimum fitness


def settings(quick: bool) -> dict[str, scoopjax.SearchConfig]:
    """The compared settings (name → SearchConfig); ``paper`` is the planner's default."""
    base = scoopjax.SearchConfig()
    if quick:
        base = scoopjax.SearchConfig(population_size=8, max_generations=3, min_generations=1, stall_window=1)
    P, G, W = base.population_size, base.max_generations, base.stall_window
    full = lambda pop, gens: scoopjax.SearchConfig(population_size=pop, max_generations=gens, min_generations=gens,
                                                   stall_window=W)
    return {
        "paper": base,
        "no_stall": full(P, G),
        "pop2x": full(2 * P, G),
        "pop4x": full(4 * P, G) if quick else scoopjax.SearchConfig.thorough(),
        "gens2x": full(P, 2 * G),
    }


def designs() -> dict[str, tuple[dict, str]]:
    """name → (identify_hand genes, GII normalisation)."""
    s = json.loads((RESULTS / "identify_hand_summary.json").read_text())
    return {"default": (IH.default_genes(), "mm"), "identified": (s["best"]["genes"], s["best"]["norm"])}


def strong(store: TrialLog, dn: str, g: dict, norm: str, pr: IH.Problems, *, cfg, evals: int) -> dict:
    """Best of a CMA-ES and a DE run of ``evals`` evaluations each, per cloud (run 0's problems)."""
    rid = f"strong/{dn}/{evals}"
    if store.done(rid):
        return store.records[rid]
    idx = [i for i, lbl in enumerate(pr.labels) if lbl[2] == 0]
    sub = IH.Problems([pr.clouds[i] for i in idx], pr.keys[jnp.array(idx)], [pr.labels[i] for i in idx], [0.0] * len(idx))
    pop = 100
    per_alg, t0 = {}, time.perf_counter()
    for alg in ("cma_es", "de"):
        srch = scoopjax.SearchConfig(algorithm=alg, population_size=pop, max_generations=evals // pop - 1,
                                     min_generations=evals // pop - 1, stall_window=1)
        per_alg[alg] = [r["fitness"] for r in IH.plan_design(sub, g, norm, "fo2", cfg=cfg, srch=srch)]
    best = np.max(np.array(list(per_alg.values())), axis=0)
    rec = {"id": rid, "design": dn, "objects": [lbl[0] for lbl in sub.labels], "by_algorithm": per_alg,
           "strong_fitness": best.tolist(), "evaluations_per_algorithm": evals, "wall_s": time.perf_counter() - t0,
           "loadavg": os.getloadavg()[0]}
    store.append(rec)
    return rec


def run_setting(store: TrialLog, dn: str, g: dict, norm: str, sn: str, srch, pr: IH.Problems, best: dict,
                *, cfg) -> dict:
    rid = f"ga/{dn}/{sn}"
    if store.done(rid):
        return store.records[rid]
    t0 = time.perf_counter()
    IH.plan_design(pr, g, norm, "fo2", cfg=cfg, srch=srch)  # compile (and a first run)
    t1 = time.perf_counter()
    rows = IH.plan_design(pr, g, norm, "fo2", cfg=cfg, srch=srch)
    t2 = time.perf_counter()
    ratio = [r["fitness"] / max(best[lbl[0]], r["fitness"], 1e-12) for lbl, r in zip(pr.labels, rows, strict=True)]
    gens = [r["generations"] for r in rows]
    by_obj: dict[str, list] = {}
    for lbl, r in zip(pr.labels, rows, strict=True):
        by_obj.setdefault(lbl[0], []).append(tuple(np.round(r["x"], 6)))
    runs = len(pr.labels) // len(by_obj)
    distinct = [len({xs[k] for xs in by_obj.values()}) for k in range(runs)]  # per key index: objects' plans
    rec = {"id": rid, "design": dn, "setting": sn, "population": srch.population_size,
           "max_generations": srch.max_generations, "min_generations": srch.min_generations,
           "stall_window": srch.stall_window, "tolerance": srch.tolerance,
           "labels": [list(lbl) for lbl in pr.labels], "fitness": [r["fitness"] for r in rows],
           "ratio": ratio, "ratio_mean": float(np.mean(ratio)), "ratio_min": float(np.min(ratio)),
           "ratio_median": float(np.median(ratio)),
           "share_at_target": float(np.mean(np.asarray(ratio) >= TARGET)),
           "no_grasp": int(sum(r["fitness"] <= 0 for r in rows)),
           "generations_mean": float(np.mean(gens)), "generations_hist": np.bincount(gens).tolist(),
           "evaluations_max": srch.population_size * (srch.max_generations + 1),
           "improved_after_gen1": float(np.mean([len(r["history"]) > 2 and r["history"][-1] > r["history"][1]
                                                 for r in rows])),
           "distinct_plans_across_objects": distinct, "objects": len(by_obj),
           "compile_and_first_s": t1 - t0, "warm_batch_s": t2 - t1, "problems": len(rows),
           "loadavg": os.getloadavg()[0]}
    store.append(rec)
    return rec


def fig9_by_search(store: TrialLog, dn: str, g: dict, norm: str, pr9: IH.Problems, sn: str, srch, *, cfg,
                   chunk: int) -> dict:
    """Fig. 9's held-out statistics of Experiment 1's 110 plans with the search ``srch``."""
    rid = f"fig9/{dn}/{sn}"
    if store.done(rid):
        return store.records[rid]
    t0, rows = time.perf_counter(), []
    for s in range(0, len(pr9.clouds), chunk):  # fixed-size calls: one compile serves all
        sl = slice(s, s + chunk)
        sub = IH.Problems(pr9.clouds[sl], pr9.keys[sl], pr9.labels[sl], pr9.heights_mm[sl])
        rows += IH.plan_design(sub, g, norm, "fo2", cfg=cfg, srch=srch)
    rec = {"id": rid, "design": dn, "setting": sn, "population": srch.population_size,
           "algorithm": srch.algorithm, "max_generations": srch.max_generations,
           "fig9": {rd: IH.fig9_stats(rows, pr9.heights_mm, rd) for rd in IH.READINGS},
           "fitness_mean": float(np.mean([r["fitness"] for r in rows])),
           "theta_abs_mean_deg": float(np.mean([abs(r["theta_r_deg"]) + abs(r["theta_l_deg"]) for r in rows]) / 2),
           "wall_s": time.perf_counter() - t0, "loadavg": os.getloadavg()[0]}
    store.append(rec)
    return rec


def plot(recs: list[dict], out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for dn, mk in (("default", "o"), ("identified", "s")):
        for r in (r for r in recs if r["design"] == dn):
            ev = r["population"] * (r["generations_mean"] + 1)  # evaluations run, on average
            ax.scatter(ev, r["ratio_mean"], marker=mk, color="C0" if dn == "default" else "C1")
            ax.annotate(r["setting"], (ev, r["ratio_mean"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.plot([], [], mk, color="C0" if dn == "default" else "C1", label=f"{dn} hand (mean over problems)")
    ax.axhline(TARGET, color="k", lw=0.8, ls="--", label=f"issue 17 target {TARGET:.2f}")
    ax.set_xscale("log")
    ax.set_xlabel("evaluations per plan (population × (generations run + 1), mean)")
    ax.set_ylabel("best fitness / strong optimum (fo2)")
    ax.set_title("GA settings against a 2 × 20 000-evaluation optimum (Table I, 55 problems)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    records.save_figure(fig, out / f"{NAME}.png", dpi=110)


def report(summary: dict, recs: list[dict]) -> str:
    L = ["# Search quality: the GA's settings against a strong optimum (issue 17)", "",
         f"Produced by `benchmarks/search_quality.py` (commit `{summary['git_commit']}`); numbers from "
         "`search_quality_summary.json`.", "",
         f"Problems: Table I's fo2 problems, {summary['config']['objects']} objects × {summary['config']['runs']} GA "
         f"keys, {summary['config']['n_points']} model points. Strong optimum per cloud: the best of CMA-ES and "
         f"DE, {summary['config']['strong_evals']} evaluations each. Quality = best fitness / strong optimum.", "",
         "| hand | setting | population | generations (cap, min) | evaluations (cap) | quality mean | median | min "
         f"| runs ≥ {TARGET:.2f} | no grasp | generations run (mean) | improved after gen 1 | warm s per 55 plans |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in recs:
        L.append(f"| {r['design']} | {r['setting']} | {r['population']} | {r['max_generations']}, {r['min_generations']} "
                 f"| {r['evaluations_max']} | {r['ratio_mean']:.3f} | {r['ratio_median']:.3f} | {r['ratio_min']:.3f} "
                 f"| {100 * r['share_at_target']:.0f} % | {r['no_grasp']} | {r['generations_mean']:.1f} "
                 f"| {100 * r['improved_after_gen1']:.0f} % | {r['warm_batch_s']:.2f} |")
    L += ["", "Different objects, different plans (per GA key index, distinct plans among the objects): "
          + "; ".join(f"{r['design']}/{r['setting']} {min(r['distinct_plans_across_objects'])}–"
                      f"{max(r['distinct_plans_across_objects'])} of {r['objects']}" for r in recs) + ".", "",
          "Warm times: one batched call of all problems after a compile call, on a shared 2-core VM "
          f"(load {min(r['loadavg'] for r in recs):.1f}–{max(r['loadavg'] for r in recs):.1f}); compare "
          "settings with each other, not with other benchmarks.", ""]
    L += ["## Fig. 9 (held out) by search budget", "",
          "Experiment 1's 110 fo2 plans (`identify_hand.exp1_problems`: Table III's poses, yaws, clouds and GA keys), "
          "planned with the paper's GA, the thorough search and a strong CMA-ES "
          f"({summary['config']['strong_evals']} evaluations per problem). The paper: 76/110 with θR ∈ [−21°, 0°] "
          "and θL ∈ [0°, 21°]; ρ(θR, h) = −0.82, ρ(θL, h) = 0.79; 56.4 % with d ∈ [0, 5] mm.", "",
          "| hand | search | mean fitness | θ in ±21° | mean |θ| (deg) | ρ(θR, h) | ρ(θL, h) | d ∈ [0, 5] mm (centre / palm gap) |",
          "|---|---|---|---|---|---|---|---|"]
    for r in summary["fig9_by_search"]:
        c, pg = r["fig9"]["centre"], r["fig9"]["palm_gap"]
        L.append(f"| {r['design']} | {r['setting']} | {r['fitness_mean']:.3f} | {c['theta_within_21deg']}/{c['n']} "
                 f"| {r['theta_abs_mean_deg']:.0f} | {c['rho_theta_r_h']:.2f} | {c['rho_theta_l_h']:.2f} "
                 f"| {100 * c['d_in_0_5mm_share']:.0f} % / {100 * pg['d_in_0_5mm_share']:.0f} % |")
    f9 = {(r["design"], r["setting"]): r for r in summary["fig9_by_search"]}
    for dn in ("default", "identified"):
        a, b, c = (f9.get((dn, k)) for k in ("paper", "pop4x", "strong_cma_es"))
        if a and b and c:
            st = lambda r: r["fig9"]["centre"]
            L.append(f"- {dn} hand: ρ(θR, h), ρ(θL, h) {st(a)['rho_theta_r_h']:.2f} / {st(a)['rho_theta_l_h']:.2f} with the "
                     f"paper's GA, {st(b)['rho_theta_r_h']:.2f} / {st(b)['rho_theta_l_h']:.2f} with the thorough search, "
                     f"{st(c)['rho_theta_r_h']:.2f} / {st(c)['rho_theta_l_h']:.2f} with CMA-ES; θ in ±21°: "
                     f"{st(a)['theta_within_21deg']}, {st(b)['theta_within_21deg']}, {st(c)['theta_within_21deg']} of "
                     f"{st(a)['n']} (mean |θ| {a['theta_abs_mean_deg']:.0f}°, {b['theta_abs_mean_deg']:.0f}°, "
                     f"{c['theta_abs_mean_deg']:.0f}°).")
    th = [r["theta_abs_mean_deg"] for r in summary["fig9_by_search"]]
    L += ["", f"The finger angles the model's optimum picks stay large (mean |θ| {min(th):.0f}–{max(th):.0f}° whatever "
          "the search), so the ±21° count is a property of the model, not of the search; the correlations with the "
          "object's height are noisier (one search's 110 plans) and move with the budget.", ""]
    v = summary["verdict"]
    L += ["## Reading", "", v, ""]
    return "\n".join(L)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 objects, 2 keys, tiny GA and model (a CI smoke run)")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    cache.enable()
    q = args.quick
    out = pathlib.Path(args.out)
    cfg = scoopjax.ModelConfig(n_points=64 if q else 512)
    names = ["apple", "gelatin_box"] if q else list(objects.table_ii_names())
    runs = 2 if q else IH.RUNS
    evals = 400 if q else STRONG_EVALS
    pr = IH.table1_problems(names, runs, "fo2")
    store = TrialLog(out / f"{NAME}.jsonl")
    sts, des = settings(q), designs()
    recs = []
    with progress() as prog:
        task = prog.add_task("search quality", total=len(des) * (1 + len(sts)))
        for dn, (g, norm) in des.items():
            s = strong(store, dn, g, norm, pr, cfg=cfg, evals=evals)
            prog.advance(task)
            best = dict(zip(s["objects"], s["strong_fitness"], strict=True))
            for sn, srch in sts.items():
                prog.update(task, description=f"{dn} / {sn}")
                recs.append(run_setting(store, dn, g, norm, sn, srch, pr, best, cfg=cfg))
                prog.advance(task)
        # Does a stronger search move the held-out Fig. 9 statistics toward the paper's?
        pr9 = IH.exp1_problems(q)
        f9_settings = {"paper": sts["paper"], "pop4x": sts["pop4x"],
                       "strong_cma_es": scoopjax.SearchConfig(algorithm="cma_es", population_size=100,
                                                              max_generations=evals // 100 - 1,
                                                              min_generations=evals // 100 - 1, stall_window=1)}
        task9 = prog.add_task("Fig. 9 by search", total=len(des) * len(f9_settings))
        f9 = []
        for dn, (g, norm) in des.items():
            for sn, srch in f9_settings.items():
                f9.append(fig9_by_search(store, dn, g, norm, pr9, sn, srch, cfg=cfg, chunk=2 if q else 10))
                prog.advance(task9)
    by = {(r["design"], r["setting"]): r for r in recs}
    meets = [f"{d}/{s}" for (d, s), r in by.items() if r["ratio_mean"] >= TARGET]
    paper = {d: by[(d, "paper")]["ratio_mean"] for d in des}
    verdict = (f"The paper's GA budget (the default, `paper`) reaches {paper['default']:.3f} of the strong optimum "
               f"with today's hand and {paper['identified']:.3f} with the identified one (target {TARGET:.2f}: "
               + ("met" if min(paper.values()) >= TARGET else "missed") + "). Settings whose mean meets the target: "
               + (", ".join(meets) if meets else "none") + ". The default stays the paper's GA (population 50, stall "
               "δ = 0.05, ≤ 10 generations), which the planner reproduces: changing it would change every plan "
               "behind Table I, Fig. 9 and the physics experiments. `pop4x` is `SearchConfig.thorough()` "
               f"(`--thorough` on the command line): {by[('default', 'pop4x')]['ratio_mean']:.3f} and "
               f"{by[('identified', 'pop4x')]['ratio_mean']:.3f} of the strong optimum for "
               f"{by[('default', 'pop4x')]['warm_batch_s'] / by[('default', 'paper')]['warm_batch_s']:.1f}× the "
               "default's time here.")
    summary = {"config": {"objects": len(names), "runs": runs, "n_points": cfg.n_points, "strong_evals": evals,
                          "quick": q, "target": TARGET},
               "results": [{k: v for k, v in r.items() if k not in ("labels", "fitness", "ratio")} for r in recs],
               "fig9_by_search": f9,
               "verdict": verdict, "loadavg_end": os.getloadavg()[0]}
    p = write_summary(out, NAME, summary)
    summary = json.loads(p.read_text())
    with atomic_path(out / f"{NAME}.md") as t:
        t.write_text(report(summary, recs))
    plot(recs, out)
    print(verdict)


if __name__ == "__main__":
    main()
