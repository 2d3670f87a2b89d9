"""The honest test of sim-verified planning (issue 15): the paper's experiments with and without it.

Every trial of Table III, Exp. 3 and fo1 vs fo2 (``table3_success.py``, ``fo1_vs_fo2_success.py``:
same specs, same seeds, same view clouds) is planned once with ``scoopjax.workflows.verify.plan_verified``:

* **without verification** = the search's best candidate (rank 0 of ``plan(top_k=K)``: the plan
  ``plan()`` returns), executed in the *true* world (the object's mesh, its real mass);
* **with verification** = the candidate the verifier chose after simulating the K candidates
  under M perturbations on the *cloud model* (the partial cloud extruded to the sliding plane,
  density 500 kg/m³, the planner's obstacle planes as slabs), executed in the same true world.

The two plans of a trial share the cloud, so the comparison is paired. Selection bias is shown
three ways: the verifier's own rate on the M draws it chose on, the chosen plan's rate on F fresh
draws of the cloud model, and the true-world outcome; and both plans are also executed in the true
world under H held-out perturbations of the object's start pose (``bench_robust_sim``'s idea: draws
neither plan saw). A plan whose model found no grasp is re-planned once (as in the experiments) and
otherwise counts as a planner failure for both columns.

Usage: ``PYTHONPATH=. python benchmarks/verify_study.py [--quick] [--experiments exp1,exp2,exp3,fo]
[-K 8] [-M 4] [--fresh 8] [--heldout 4] [--exp2-trials N] [--out DIR]``; resumable
(``verify_study.jsonl``). The tables are written for the experiments asked for: run it with every
experiment (the default) to write the whole table from the records (done trials are not re-run).

``--exp2-trials N`` (1–3) keeps the first N of the paper's 3 trials per Exp. 2 orientation (every
object, orientation and both slides; the trials' ids, seeds and yaws are those of the full set):
a deterministic subset for a run that cannot do all 198. Pending trials run Exp. 3 first, then
Exp. 2 trial index 0 of every orientation, then 1, then 2, so a run stopped early leaves a clean
first-N subset.
"""

from __future__ import annotations

import math
import os
import pathlib
import sys
import time
from collections import defaultdict

import jax
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import fo1_vs_fo2_success as FO  # noqa: E402
import table3_success as T3  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax import sim  # noqa: E402
from scoopjax.workflows import records  # noqa: E402
from scoopjax.workflows.records import RESULTS, TrialLog, git_commit, machine_info, progress, write_summary  # noqa: E402
from scoopjax.workflows.scenario import replan_scenario  # noqa: E402
from scoopjax.workflows.trials import config_dict, configs, experiment_parser  # noqa: E402
from scoopjax.workflows.verify import VerifyConfig, plan_verified  # noqa: E402

NAME = "verify_study"
GROUPS = ("exp1", "exp2_wall", "exp2_table", "exp3_object", "exp3_box", "fo1", "fo2")
LABELS = {**T3.CONDITIONS, "fo1": "fo1 vs fo2: fo1", "fo2": "fo1 vs fo2: fo2"}


def _outcome(r) -> str:
    return "success" if r.success else (r.failure or "failure")


def run_one(spec, cfg, srch, vc: VerifyConfig, heldout: int) -> dict:
    """Plan one trial with verification, execute both plans in the true world; a JSON record."""
    pr = spec.scenario()
    key = jax.random.fold_in(jax.random.key(spec.seed), 2)
    kw = dict(objective=spec.objective, config=cfg, search=srch, plane_offset=float(pr.plane_offset),
              reference_axis=np.asarray(pr.reference_axis, float),
              bounds=scoopjax.Bounds(lower=np.asarray(pr.lower, np.float32), upper=np.asarray(pr.upper, np.float32)),
              obstacles=np.asarray(pr.obstacles, float) if len(pr.obstacles) else None)
    t0 = time.perf_counter()
    vp = plan_verified(pr.cloud, pr.plane_normal, key=key, verify=vc, **kw)
    replanned = False
    if not any(c.grasp_found for c in vp.candidates):
        pr2 = replan_scenario(pr)
        kw["bounds"] = scoopjax.Bounds(lower=np.asarray(pr2.lower, np.float32), upper=np.asarray(pr2.upper, np.float32))
        vp = plan_verified(pr.cloud, pr.plane_normal, key=jax.random.fold_in(jax.random.key(spec.seed), 3), verify=vc, **kw)
        replanned = True
    verify_s = time.perf_counter() - t0
    t_trial = t0
    rec = {"id": spec.id, "group": spec.group if spec.group in GROUPS[:5] else spec.objective, "object": spec.name,
           "pose": spec.pose, "yaw_deg": math.degrees(spec.yaw), "objective": spec.objective, "seed": spec.seed,
           "replanned": replanned, "verify_s": verify_s, "timings_s": vp.timings, "chosen": vp.chosen,
           "verified": vp.verified, "fresh": [vp.fresh_successes, vp.fresh_trials],
           "model_mass_g": 1e3 * vp.model.mass, "true_mass_g": 1e3 * pr.sim_scene.mass,
           "candidates": [{"fitness": c.fitness, "grasp_found": c.grasp_found, "successes": c.successes,
                           "trials": c.trials, "reasons": list(c.reasons)} for c in vp.candidates]}
    base_i = 0
    plans = {"without": base_i, "with": vp.chosen}
    for label, i in plans.items():
        c = vp.candidates[i]
        if not c.grasp_found:
            rec[label] = {"success": False, "failure": "planner", "heldout": [0, heldout]}
            continue
        p = jax.tree_util.tree_map(lambda v, i=i: v[i], vp.candidate_plans)
        r = sim.simulate(p, pr.sim_scene)
        held = sim.simulate_batch([p] * heldout, pr.sim_scene, key=jax.random.fold_in(key, 7)) if heldout else []
        rec[label] = {"success": bool(r.success), "failure": r.failure, "reason": r.reason,
                      "finger_at_lift": bool(r.finger_at_lift),
                      "heldout": [int(sum(h.success for h in held)), heldout],
                      "x": [float(v) for v in np.asarray(p.x)]}
    rec["trial_s"] = time.perf_counter() - t_trial  # planning, verification and the true-world rollouts
    return rec


def exp2_trial(spec) -> int | None:
    """Trial index t of an Exp. 2 spec (id ``exp2_<slide>/<object>/<orientation>/<t>``), else None."""
    return int(spec.id.rsplit("/", 1)[1]) if spec.group in ("exp2_wall", "exp2_table") else None


def run_order(spec) -> tuple:
    """Pending trials' order: everything but Exp. 2 first, then Exp. 2 by trial index (see the module doc)."""
    t = exp2_trial(spec)
    return (0, 0) if t is None else (1, t)


def tally(recs):
    out = {}
    for g in GROUPS:
        rs = [r for r in recs if r["group"] == g]
        if not rs:
            continue
        row = {"n": len(rs)}
        for label in ("without", "with"):
            row[label] = sum(r[label]["success"] for r in rs)
            row[f"{label}_heldout"] = [sum(r[label]["heldout"][0] for r in rs), sum(r[label]["heldout"][1] for r in rs)]
            fk = defaultdict(int)
            for r in rs:
                if not r[label]["success"]:
                    fk[r[label]["failure"] or "failure"] += 1
            row[f"{label}_failures"] = dict(fk)
        row["changed"] = sum(r["chosen"] != 0 for r in rs)
        row["verifier_rate"] = [sum(r["candidates"][r["chosen"]]["successes"] for r in rs),
                                sum(r["candidates"][r["chosen"]]["trials"] for r in rs)]
        row["fresh_rate"] = [sum(r["fresh"][0] for r in rs), sum(r["fresh"][1] for r in rs)]
        row["verify_s_median"] = float(np.median([r["timings_s"]["model_s"] + r["timings_s"]["simulate_s"] for r in rs]))
        out[g] = row
    return out


def markdown(t, note) -> str:
    lines = ["# Sim-verified planning: the paper's experiments with and without verification", "", note, "",
             "| condition | trials | without verification | with verification | plan changed | verifier's rate on its M draws "
             "(biased) | chosen plan on fresh model draws | held-out true-world draws: without / with | verification s (median) |",
             "|---|---|---|---|---|---|---|---|---|"]
    fr = lambda a: f"{a[0]}/{a[1]}" if a[1] else "–"  # noqa: E731
    for g, row in t.items():
        lines.append(f"| {LABELS[g]} | {row['n']} | {row['without']} | {row['with']} | {row['changed']} | "
                     f"{fr(row['verifier_rate'])} | {fr(row['fresh_rate'])} | {fr(row['without_heldout'])} / "
                     f"{fr(row['with_heldout'])} | {row['verify_s_median']:.2f} |")
    lines += ["", "Failures (true world):", ""]
    for g, row in t.items():
        lines.append(f"- {LABELS[g]}: without {row['without_failures'] or '{}'}; with {row['with_failures'] or '{}'}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = experiment_parser(__doc__, RESULTS)
    ap.add_argument("--experiments", default="exp1,exp2,exp3,fo")
    ap.add_argument("-K", type=int, default=8, help="candidates (default 8)")
    ap.add_argument("-M", type=int, default=4, help="perturbations per candidate (default 4)")
    ap.add_argument("--fresh", type=int, default=8, help="fresh model-world draws of the chosen plan (default 8)")
    ap.add_argument("--heldout", type=int, default=4, help="held-out true-world draws per plan (default 4)")
    ap.add_argument("--exp2-trials", type=int, default=3, choices=(1, 2, 3),
                    help="Exp. 2: the first N of the 3 trials per orientation (default 3: all)")
    args, out = records.parse_with_out(ap, argv)
    cfg, srch, _ = configs(args)
    exps = set(args.experiments.split(","))
    sp = T3.specs(exps & {"exp1", "exp2", "exp3"}, args.quick, 1 if args.quick else 10, 1 if args.quick else 3)
    if "fo" in exps:
        sp += FO.specs(args.quick, 1 if args.quick else 5)  # the paper: 5 trials per object and objective
    sp = [s for s in sp if exp2_trial(s) is None or exp2_trial(s) < args.exp2_trials]
    vc = VerifyConfig(candidates=args.K, perturbations=args.M, fresh=args.fresh)
    store = TrialLog(out / f"{NAME}.jsonl")
    todo = sorted((s for s in sp if not store.done(s.id)), key=run_order)  # stable: the specs' order within
    t0 = time.perf_counter()
    with progress() as prog:
        task = prog.add_task(f"verified trials ({len(sp) - len(todo)} already done)", total=len(todo))
        for s in todo:
            store.append(run_one(s, cfg, srch, vc, args.heldout))
            prog.advance(task)
    recs = [store.records[s.id] for s in sp]
    t = tally(recs)
    mi = machine_info()
    note = (f"Produced by `benchmarks/verify_study.py{' --quick' if args.quick else ''}` from the records in "
            f"`{NAME}.jsonl` (this table written at commit `{git_commit()}`; {len(todo)} of its {len(sp)} trials run "
            f"by this call, the others by the earlier runs that appended them: see the JSONL's git history; "
            f"{mi['cpu_count']} CPUs, load average {os.getloadavg()[0]:.1f} at the end); K = {args.K} candidates × M = {args.M} perturbations "
            f"(object start pose, std 5 mm / 5°) on the cloud model, {args.fresh} fresh model draws, {args.heldout} "
            f"held-out true-world draws per plan; planner: GA population {srch.population_size}, {cfg.n_points} points. "
            + ("**Quick mode: reduced counts.**" if args.quick else
               f"**Exp. 2: the first {args.exp2_trials} of the paper's 3 trials per orientation** (every object, "
               "orientation and both slides; a deterministic subset, same trials in both columns); other trial "
               "counts as in the paper." if args.exp2_trials < 3 and exps & {"exp2"} else "Trial counts as in the paper."))
    (out / f"{NAME}.md").write_text(markdown(t, note))
    write_summary(out, NAME, {"config": {"K": args.K, "M": args.M, "fresh": args.fresh, "heldout": args.heldout,
                                           "quick": args.quick, "exp2_trials": args.exp2_trials,
                                           **config_dict(cfg, srch, 1)},
                                "this_run_wall_s": time.perf_counter() - t0, "tally": t, "_records": recs})
    print(markdown(t, note))


if __name__ == "__main__":
    main()
