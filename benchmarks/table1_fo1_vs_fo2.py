"""Table I of Turco et al.: 5 planner runs with fo1 and 5 with fo2 per object, one fixed pose.

Each object rests in its default pose (yaw 0) on the table; one partial, noisy view cloud per
object (fixed seed) is planned 5 times per objective with different GA keys. Reports mean ± std
(sample std, ddof 1) of d (mm) next to the paper's, and of θR, θL, γ, α (deg), fitness, GII and
A_scoop/A_tot. Planning only (no simulation).

Usage: ``PYTHONPATH=. python benchmarks/table1_fo1_vs_fo2.py [--quick] [--out DIR]``
"""

from __future__ import annotations

import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from scoopjax.data import objects  # noqa: E402
from scoopjax.workflows import records  # noqa: E402
from scoopjax.workflows.outcomes import mean_std  # noqa: E402
from scoopjax.workflows.records import RESULTS, TrialLog, git_commit, machine_info, write_summary  # noqa: E402
from scoopjax.workflows.scenario import VIEW_POINTS, TrialSpec  # noqa: E402
from scoopjax.workflows.trials import config_dict, configs, experiment_parser, run_trials  # noqa: E402

PAPER_D_MM = {  # Table I: (mean, std) of d in mm, fo1 then fo2
    "apple": ((28.2, 4.26), (9.39, 1.45)), "metal_bowl": ((11.1, 15.1), (0.22, 2.37)),
    "spring_clamp": ((3.59, 7.03), (0.53, 0.92)), "gelatin_box": ((11.2, 8.11), (0.8, 0.51)),
    "pasta_pack": ((18.9, 8.72), (9.49, 3.56)), "toy_dolphin": ((3.39, 1.66), (1.67, 0.83)),
    "banana": ((8.45, 10.7), (0.47, 1.82)), "chips_can": ((26.4, 10.7), (21.2, 0.89)),
    "plastic_funnel": ((20.5, 8.93), (4.57, 0.91)), "metal_mug": ((24.9, 13.5), (12.3, 5.27)),
    "screwdriver": ((4.74, 1.83), (1.36, 0.73)),
}
FIELDS = [("d_mm", "d (mm)"), ("theta_r_deg", "θR (deg)"), ("theta_l_deg", "θL (deg)"), ("gamma_deg", "γ (deg)"),
          ("alpha_deg", "α (deg)"), ("fitness", "fitness"), ("gii", "GII"), ("area_ratio", "A_scoop/A_tot")]
NAME = "table1_fo1_vs_fo2"


def specs(quick: bool, runs: int) -> list[TrialSpec]:
    names = ["apple", "gelatin_box"] if quick else list(objects.table_ii_names())
    out = []
    for i, nm in enumerate(names):
        for obj in ("fo1", "fo2"):
            for r in range(runs):
                out.append(TrialSpec(id=f"{nm}/{obj}/{r}", group="table1", name=nm, pose="default", yaw=0.0,
                                       setup="table", objective=obj, seed=1000 * i + 100 * (obj == "fo2") + r,
                                       cloud_seed=1000 * i))
    return out


def summarize(records: list[dict]) -> dict:
    rows = {}
    for r in records:
        rows.setdefault(r["object"], {}).setdefault(r["objective"], []).append(r)
    out = {}
    for nm, by in rows.items():
        out[nm] = {}
        for obj, rs in by.items():
            out[nm][obj] = {"n": len(rs), **{f: dict(zip(("mean", "std"), mean_std(x[f] for x in rs), strict=True)) for f, _ in FIELDS}}
    return out


def markdown(summ: dict, note: str) -> str:
    L = ["# Table I: fo1 vs fo2, d between scoop and object centres (mean ± std over runs)", "", note, "",
         "| object | paper fo1 d (mm) | ours fo1 d (mm) | paper fo2 d (mm) | ours fo2 d (mm) | lower mean (ours / paper) | lower std (ours / paper) |",
         "|---|---|---|---|---|---|---|"]
    agree_mean = agree_std = n = 0
    for nm, s in summ.items():
        p = PAPER_D_MM.get(nm)
        if "fo1" not in s or "fo2" not in s:
            continue
        a, b = s["fo1"]["d_mm"], s["fo2"]["d_mm"]
        lm, ls = b["mean"] < a["mean"], b["std"] < a["std"]
        n += 1
        agree_mean += lm
        agree_std += ls
        pf1 = f"{p[0][0]} ± {p[0][1]}" if p else "–"
        pf2 = f"{p[1][0]} ± {p[1][1]}" if p else "–"
        L.append(f"| {nm} | {pf1} | {a['mean']:.2f} ± {a['std']:.2f} | {pf2} | {b['mean']:.2f} ± {b['std']:.2f} | "
                 f"{'fo2' if lm else 'fo1'} / fo2 | {'fo2' if ls else 'fo1'} / {'fo2' if p and p[1][1] < p[0][1] else 'fo1'} |")
    L += ["", f"fo2 gives the lower mean d for **{agree_mean}/{n}** objects (paper: 11/11) and the lower std for "
          f"**{agree_std}/{n}** (paper: 11/11).", "", "## All variables (mean ± std)", "",
          "| object | objective | n | " + " | ".join(lbl for _, lbl in FIELDS) + " |",
          "|---|---|---|" + "---|" * len(FIELDS)]
    for nm, s in summ.items():
        for obj in ("fo1", "fo2"):
            if obj in s:
                L.append(f"| {nm} | {obj} | {s[obj]['n']} | " + " | ".join(
                    f"{s[obj][f]['mean']:.3g} ± {s[obj][f]['std']:.2g}" for f, _ in FIELDS) + " |")
    return "\n".join(L) + "\n", {"fo2_lower_mean": agree_mean, "fo2_lower_std": agree_std, "objects": n}


def plot(summ: dict, out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = [n for n in summ if "fo1" in summ[n] and "fo2" in summ[n]]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(10, 4))
    for k, (obj, off, c) in enumerate((("fo1", -0.3, "tab:orange"), ("fo2", -0.1, "tab:blue"))):
        ax.errorbar(x + off, [summ[n][obj]["d_mm"]["mean"] for n in names], [summ[n][obj]["d_mm"]["std"] for n in names],
                    fmt="o", color=c, capsize=3, label=f"ours {obj}")
        pm = [PAPER_D_MM[n][k] if n in PAPER_D_MM else (np.nan, np.nan) for n in names]
        ax.errorbar(x + off + 0.4, [m for m, _ in pm], [s for _, s in pm], fmt="s", mfc="none", color=c, capsize=3,
                    label=f"paper {obj}")
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("d (mm), mean ± std")
    ax.set_title("Table I: distance d between scoop and object centres")
    ax.legend(ncol=4, fontsize=8)
    records.save_figure(fig, out / f"{NAME}.png", dpi=120)


def main(argv=None) -> None:
    ap = experiment_parser(__doc__, RESULTS)
    ap.add_argument("--runs", type=int, default=None, help="planner runs per object and objective (default 5; quick 1)")
    args, out = records.parse_with_out(ap, argv)
    cfg, srch, batch = configs(args)
    runs = args.runs or (1 if args.quick else 5)
    store = TrialLog(out / f"{NAME}.jsonl")
    sp = specs(args.quick, runs)
    t0 = time.perf_counter()
    run_trials(sp, store, config=cfg, search=srch, batch=batch, simulate=False, desc="Table I plans")
    wall = time.perf_counter() - t0
    recs = [store.records[s.id] for s in sp]
    summ = summarize(recs)
    note = (f"Produced by `benchmarks/table1_fo1_vs_fo2.py{' --quick' if args.quick else ''}` "
            f"(commit `{git_commit()}`, {machine_info()['cpu_count']} CPUs, {machine_info()['cpu']}): "
            f"each object in its default pose on the table, one partial view cloud "
            f"({VIEW_POINTS} points, Kinect-like noise) per object, {runs} GA runs per objective "
            f"(population {srch.population_size}, {cfg.n_points} model points). std is the sample std (ddof 1).")
    md, agree = markdown(summ, note)
    (out / f"{NAME}.md").write_text(md)
    plot(summ, out)
    write_summary(out, NAME, {"config": {**config_dict(cfg, srch, batch), "runs": runs, "quick": args.quick},
                                "n_trials": len(recs), "this_run_wall_s": wall, "_records": recs,
                                "plan_s_per_trial_mean": mean_std(r["plan_s_per_trial"] for r in recs)[0],
                                "agreement": agree, "per_object": summ, "paper_d_mm": PAPER_D_MM})
    print(md)


if __name__ == "__main__":
    main()
