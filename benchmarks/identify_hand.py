"""Identify the SSG's unpublished dimensions from the paper's Table I; validate on Fig. 9 (issue 17).

The paper publishes no SSG dimensions. This fits a small set of physically meaningful unknowns to
**Table I only** (per object: fo1 and fo2 mean and sample std of d over 5 GA runs, 11 objects) and
reports the **held-out Fig. 9 statistics** (Experiment 1 plans: θR ∈ [−21°, 0°] and θL ∈ [0°, 21°],
d ∈ [0, 5] mm, ρ(θR, h), ρ(θL, h)) for the fitted design as the validation. Planning only, no
physics (the plans decide every number here).

Unknowns (genes; SI inside, mm in the records):

* ``scoop_length`` L ∈ [80, 200] mm and ``scoop_half_width`` ∈ [40, 70] mm.
* finger length as a ratio to the scoop length, n·ℓ / L ∈ [1.0, 1.4] (the paper: the fingers are
  "rather long" and "a longer scoop (or shorter fingers)" would help: they reach at least as far
  as the scoop), with n = 4 phalanges (static; not searched: a recompile per count).
* ``finger_base_y`` ∈ [35, 60] mm (inside the 60 mm palm half-width) and ``finger_base_z`` ∈
  [60, 100] mm (on the 100 mm palm).
* the lower bound of d, d_min ∈ [−40, 0] mm: Table I's fo2 spreads for the bowl (0.22 ± 2.37 mm)
  and the banana (0.47 ± 1.82 mm) are impossible with d ≥ 0 over 5 runs (the largest sample std
  of 5 values ≥ 0 with mean m is m·√5), so the paper's d is signed or its lower bound negative.
* the upper bound of d, d_max ∈ [20, 80] mm (the paper sets d's bounds "based on the length of
  the fingers" in Experiment 2 and publishes none for Table I; the library's default is 80 mm).
* the d reference (categorical, no extra plans): Fig. 2's object centre to scoop centre (the
  planner's x[2]), or the execution section's "distance between the object and the hand" read as
  the gap between the palm face (H's x = 0) and the nearest object point along the scoop axis.
  Both are computed from every plan; each design is scored with both and keeps the better.
* the GII length normalisation (categorical, static, one compile each): SynGrasp millimetres
  (``ModelConfig.length_unit`` 1 mm, today's) or the object's radius (``normalize_length``).

Search: a Latin hypercube (scipy ``qmc``, fixed seed) per normalisation, then evosax's CMA-ES
from the best point (fixed seed, generations replayed from the JSONL on resume). Loss: RMS of the
44 residuals (ours − paper, mm) plus ``ORDER_PENALTY_MM`` per object whose fo2 mean or std is not
below its fo1 one. Every design is one batched ``plan_batch`` call per objective with the design
as data (``hand`` leaves of shape (B,)): one compile per objective and normalisation.

Then, for the best design: the held-out Fig. 9 statistics (110 Experiment 1 plans, poses of
``table3_success.py``), the sensitivity (loss along each gene's range with the others fixed at the
optimum), and search quality (share of GA runs whose best improves after the first generation,
distinct plans across objects, GA fitness against the best of a long CMA-ES run per problem).

Usage: ``PYTHONPATH=. nice -n 10 python benchmarks/identify_hand.py [--quick] [--out DIR]``.
Outputs ``identify_hand.jsonl`` (one record per design evaluation; a rerun skips those done),
``identify_hand_summary.json``, ``identify_hand.md`` and ``identify_hand.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from identify_hand_report import markdown  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax.data import objects  # noqa: E402
from scoopjax.workflows import records  # noqa: E402
from scoopjax.workflows.outcomes import mean_std  # noqa: E402
from scoopjax.workflows.records import RESULTS, TrialLog, progress, write_summary  # noqa: E402
from scoopjax.workflows.scenario import SETUPS, setup_table  # noqa: E402

NAME = "identify_hand"
MM = 1e-3
GENES = {  # name: (low, high) in mm, or a plain ratio
    "scoop_length_mm": (80.0, 200.0),
    "scoop_half_width_mm": (40.0, 70.0),
    "finger_to_scoop": (1.0, 1.4),
    "finger_base_y_mm": (35.0, 60.0),
    "finger_base_z_mm": (60.0, 100.0),
    "d_min_mm": (-40.0, 0.0),
    "d_max_mm": (20.0, 80.0),
}
NORMS = ("mm", "radius")
"""GII length normalisation: SynGrasp millimetres or the object's radius."""
READINGS = ("centre", "palm_gap")
"""d reference: scoop centre to object centre (Fig. 2), or palm face to the nearest object point."""
ORDER_PENALTY_MM = 2.0
"""Loss added per object whose fo2 mean (or std) of d is not below its fo1 one (mm)."""
D_MAX_MM = 80.0
"""Upper bound of d in the library's default bounds (mm)."""
RUNS = 5
"""GA runs per object and objective (Table I)."""
ROW = ("d_centre_mm", "d_palm_gap_mm", "theta_r_deg", "theta_l_deg", "fitness", "generations")
"""Per-plan fields kept in each design record (``rows``), in this order."""
TARGETS = {"fo2_lower_mean_min": 10, "fo2_mean_d_max_mm": 10.0, "theta21_min": 50, "rho_abs_min": 0.7}


def default_genes() -> dict:
    """Today's HandParams (the assumption) and bounds, as genes."""
    h = scoopjax.HandParams()
    return {"scoop_length_mm": h.scoop_length / MM, "scoop_half_width_mm": h.scoop_half_width / MM,
            "finger_to_scoop": h.n_phalanges * h.phalanx_length / h.scoop_length,
            "finger_base_y_mm": h.finger_base_y / MM, "finger_base_z_mm": h.finger_base_z / MM, "d_min_mm": 0.0,
            "d_max_mm": D_MAX_MM}


def hand_of(g: dict) -> scoopjax.HandParams:
    """HandParams of a gene dict (SI)."""
    h = scoopjax.HandParams()
    L = g["scoop_length_mm"] * MM
    return dataclasses.replace(h, scoop_length=L, scoop_half_width=g["scoop_half_width_mm"] * MM,
                               phalanx_length=g["finger_to_scoop"] * L / h.n_phalanges,
                               finger_base_y=g["finger_base_y_mm"] * MM, finger_base_z=g["finger_base_z_mm"] * MM,
                               d_offset=g["d_min_mm"] * MM)


def genes_of_unit(u) -> dict:
    return {k: lo + float(np.clip(v, 0.0, 1.0)) * (hi - lo) for (k, (lo, hi)), v in zip(GENES.items(), u, strict=True)}


def unit_of_genes(g: dict) -> np.ndarray:
    return np.array([(g[k] - lo) / (hi - lo) for k, (lo, hi) in GENES.items()])


def bounds_of(g: dict) -> scoopjax.Bounds:
    """d ∈ [0, d_max − d_min] from the shifted origin ``d_offset = d_min``: Fig. 2's d in [d_min, d_max]."""
    return scoopjax.Bounds.default().narrowed(d=(0.0, (g["d_max_mm"] - g["d_min_mm"]) * MM))


# ----------------------------------------------------------------------------------------------
# Problems
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Problems:
    """A fixed list of planning problems: clouds (world, m), GA keys, labels."""

    clouds: list
    keys: jax.Array
    labels: list  # (object, objective or None, run)
    heights_mm: list


def table1_problems(names, runs: int, objective: str) -> Problems:
    """Table I's problems for one objective: one view cloud per object (Table I's cloud seed) and
    Table I's GA keys (``benchmarks/table1_fo1_vs_fo2.py``)."""
    clouds, keys, labels = [], [], []
    for i, nm in enumerate(objects.table_ii_names()):
        if nm not in names:
            continue
        cloud = setup_table(jax.random.fold_in(jax.random.key(1000 * i), 1), nm, "default", 0.0).cloud
        for r in range(runs):
            clouds.append(cloud)
            keys.append(jax.random.fold_in(jax.random.key(1000 * i + 100 * (objective == "fo2") + r), 2))
            labels.append((nm, objective, r))
    return Problems(clouds, jnp.stack(keys), labels, [0.0] * len(labels))


def exp1_problems(quick: bool) -> Problems:
    """Experiment 1's 110 table problems (poses, yaws, clouds and GA keys of ``table3_success.py``)."""
    import table3_success as T3

    specs = T3.specs({"exp1"}, quick, 1 if quick else 10, 0)
    clouds, keys, labels, hs = [], [], [], []
    for s in specs:
        st = SETUPS[s.setup](jax.random.fold_in(jax.random.key(s.seed), 1), s.name, s.pose, s.yaw)
        clouds.append(st.cloud)
        keys.append(jax.random.fold_in(jax.random.key(s.seed), 2))
        labels.append((s.name, "fo2", s.id))
        hs.append(1e3 * st.height_m)
    return Problems(clouds, jnp.stack(keys), labels, hs)


def palm_gap_mm(T_world_hand: np.ndarray, cloud: np.ndarray) -> float:
    """Distance (mm) along the scoop axis from the palm face (H's x = 0) to the nearest cloud point."""
    T = np.asarray(T_world_hand, float)
    return float(1e3 * ((np.asarray(cloud, float) - T[:3, 3]) @ T[:3, 0]).min())


def plan_design(pr: Problems, g: dict, norm: str, objective: str, *, cfg, srch) -> list[dict]:
    """Plan every problem of ``pr`` with the design ``g``, batched with the design as data.

    Returns per problem: d (mm) in both readings, θR, θL (deg), fitness, GII, area ratio, the
    generations run and the best-fitness history.
    """
    B = len(pr.clouds)
    hb = jax.tree.map(lambda v: jnp.full((B,), v, jnp.float32), hand_of(g))
    c = dataclasses.replace(cfg, normalize_length=(norm == "radius"))
    p = scoopjax.plan_batch(pr.clouds, [0.0, 0.0, 1.0], keys=pr.keys, objective=objective, hand=hb,
                            bounds=bounds_of(g), config=c, search=srch)
    p = jax.device_get(p)
    out = []
    for i in range(B):
        x = np.asarray(p.x[i], float)
        out.append({"d_centre_mm": 1e3 * x[2] + g["d_min_mm"], "d_palm_gap_mm": palm_gap_mm(p.T_world_hand[i], pr.clouds[i]),
                    "theta_r_deg": math.degrees(x[0]), "theta_l_deg": math.degrees(x[1]),
                    "fitness": float(p.fitness[i]), "gii": float(p.gii[i]), "area_ratio": float(p.area_ratio[i]),
                    "generations": int(p.generations[i]),
                    "history": [float(v) for v in np.asarray(p.history[i]) if np.isfinite(v)],
                    "x": x.tolist()})
    return out


# ----------------------------------------------------------------------------------------------
# The fit
# ----------------------------------------------------------------------------------------------


def table1_stats(plans: dict, reading: str) -> dict:
    """Per object and objective (mean, sample std) of d (mm) in ``reading``."""
    key = "d_centre_mm" if reading == "centre" else "d_palm_gap_mm"
    out = {}
    for obj, rows in plans.items():
        for (nm, _, _), r in rows:
            out.setdefault(nm, {}).setdefault(obj, []).append(r[key])
    return {nm: {o: mean_std(v) for o, v in by.items()} for nm, by in out.items()}


def table1_loss(st: dict) -> dict:
    """Loss of per-object statistics against the paper's Table I (see the module docstring)."""
    from table1_fo1_vs_fo2 import PAPER_D_MM

    res, lower_mean, lower_std, fo2_means = [], 0, 0, []
    for nm, s in st.items():
        (pm1, ps1), (pm2, ps2) = PAPER_D_MM[nm]
        (m1, s1), (m2, s2) = s["fo1"], s["fo2"]
        res += [m1 - pm1, s1 - ps1, m2 - pm2, s2 - ps2]
        lower_mean += m2 < m1
        lower_std += s2 < s1
        fo2_means.append(m2)
    n = len(st)
    rms = float(np.sqrt(np.mean(np.square(res))))
    return {"loss": rms + ORDER_PENALTY_MM * ((n - lower_mean) + (n - lower_std)), "rms_mm": rms,
            "fo2_lower_mean": int(lower_mean), "fo2_lower_std": int(lower_std), "objects": n,
            "fo2_mean_d_mm": float(np.mean(fo2_means))}


class Store:
    """The JSONL of design evaluations, keyed by ``id``; a rerun skips ids already present."""

    def __init__(self, path: pathlib.Path):
        self.t = TrialLog(path)

    def get(self, rid):
        return self.t.records.get(rid)

    def put(self, rec):
        self.t.append(rec)


def evaluate(store: Store, rid: str, g: dict, norm: str, pr1: dict, *, cfg, srch, keep_plans=False) -> dict:
    """Score design ``g`` on Table I (both objectives, both readings); cached in ``store``."""
    rec = store.get(rid)
    if rec is not None:
        return rec
    t0 = time.perf_counter()
    plans = {o: list(zip(pr1[o].labels, plan_design(pr1[o], g, norm, o, cfg=cfg, srch=srch), strict=True)) for o in ("fo1", "fo2")}
    wall = time.perf_counter() - t0
    per = {}
    for rd in READINGS:
        st = table1_stats(plans, rd)
        per[rd] = {"loss": table1_loss(st), "stats": st}
    best = min(READINGS, key=lambda rd: per[rd]["loss"]["loss"])
    hist = [r["history"] for o in plans for _, r in plans[o]]
    rec = {"id": rid, "genes": g, "norm": norm, "reading": best, **per[best]["loss"],
           "by_reading": {rd: per[rd]["loss"] for rd in READINGS}, "stats": per[best]["stats"],
           "stats_by_reading": {rd: per[rd]["stats"] for rd in READINGS},
           "improved_after_gen1": float(np.mean([len(h) > 2 and h[-1] > h[1] for h in hist])),
           "generations_hist": np.bincount([len(h) - 1 for h in hist]).tolist(),
           "wall_s": wall, "loadavg": os.getloadavg()[0], "written": time.time()}
    rec["rows"] = {o: [[r[k] for k in ROW] for _, r in rows] for o, rows in plans.items()}
    if keep_plans:
        rec["plans"] = {o: [[list(lbl), r] for lbl, r in rows] for o, rows in plans.items()}
    store.put(rec)
    return rec


# ----------------------------------------------------------------------------------------------
# Validation and search quality
# ----------------------------------------------------------------------------------------------


def pearson(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.corrcoef(a, b)[0, 1]) if len(a) > 1 and a.std() > 0 and b.std() > 0 else float("nan")


def fig9_stats(rows: list[dict], heights: list, reading: str) -> dict:
    key = "d_centre_mm" if reading == "centre" else "d_palm_gap_mm"
    small = sum(-21 <= r["theta_r_deg"] <= 0 and 0 <= r["theta_l_deg"] <= 21 for r in rows)
    d05 = sum(0 <= r[key] <= 5 for r in rows)
    return {"n": len(rows), "theta_within_21deg": int(small), "d_in_0_5mm_share": d05 / max(len(rows), 1),
            "rho_theta_r_h": pearson([r["theta_r_deg"] for r in rows], heights),
            "rho_theta_l_h": pearson([r["theta_l_deg"] for r in rows], heights)}


def validate(store: Store, rid: str, g: dict, norm: str, pr9: Problems, *, cfg, srch, chunk: int) -> dict:
    rec = store.get(rid)
    if rec is not None:
        return rec
    t0 = time.perf_counter()
    rows = []
    for s in range(0, len(pr9.clouds), chunk):  # fixed-size calls: one compile serves all
        sl = slice(s, s + chunk)
        sub = Problems(pr9.clouds[sl], pr9.keys[sl], pr9.labels[sl], pr9.heights_mm[sl])
        rows += plan_design(sub, g, norm, "fo2", cfg=cfg, srch=srch)
    rec = {"id": rid, "genes": g, "norm": norm, "wall_s": time.perf_counter() - t0, "loadavg": os.getloadavg()[0],
           "fig9": {rd: fig9_stats(rows, pr9.heights_mm, rd) for rd in READINGS},
           "distinct_plans": len({tuple(np.round(r["x"], 6)) for r in rows}),
           "rows": [{"label": list(lbl), "height_mm": h, **{k: r[k] for k in ("d_centre_mm", "d_palm_gap_mm",
                                                                               "theta_r_deg", "theta_l_deg", "fitness")}}
                    for lbl, h, r in zip(pr9.labels, pr9.heights_mm, rows, strict=True)]}
    store.put(rec)
    return rec


def strong_optimum(store: Store, rid: str, g: dict, norm: str, pr: Problems, ga_rows: list, *, cfg, evals: int) -> dict:
    """GA fitness against the best of one long CMA-ES run (``evals`` evaluations) per problem."""
    rec = store.get(rid)
    if rec is not None:
        return rec
    pop = 100
    srch = scoopjax.SearchConfig(algorithm="cma_es", population_size=pop, max_generations=evals // pop - 1,
                                 min_generations=evals // pop - 1)
    t0 = time.perf_counter()
    rows = plan_design(pr, g, norm, "fo2", cfg=cfg, srch=srch)
    ratio = [ga["fitness"] / max(r["fitness"], ga["fitness"], 1e-12) for ga, r in zip(ga_rows, rows, strict=True)]
    rec = {"id": rid, "genes": g, "norm": norm, "evaluations_per_problem": evals, "wall_s": time.perf_counter() - t0,
           "loadavg": os.getloadavg()[0], "labels": [list(lbl) for lbl in pr.labels],
           "strong_fitness": [r["fitness"] for r in rows], "ga_fitness": [r["fitness"] for r in ga_rows],
           "ga_over_strong": ratio, "ga_over_strong_mean": float(np.mean(ratio)),
           "ga_over_strong_min": float(np.min(ratio))}
    store.put(rec)
    return rec


# ----------------------------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------------------------


def plot(recs: list[dict], best: dict, sens: dict, out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from table1_fo1_vs_fo2 import PAPER_D_MM

    fig, axes = plt.subplots(1, 3, figsize=(17, 4.5))
    ax = axes[0]
    for norm, c in zip(NORMS, ("tab:blue", "tab:orange"), strict=True):
        ls = [r["loss"] for r in recs if r["norm"] == norm and r["id"].split("/")[0] in ("lhs", "cma", "default")]
        ax.plot(np.minimum.accumulate(ls) if ls else [], color=c, label=f"best so far, GII in {norm}")
        ax.plot(ls, ".", color=c, alpha=0.4)
    ax.set_xlabel("design evaluation")
    ax.set_ylabel("Table I loss (mm)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax = axes[1]
    names = list(best["stats"])
    x = np.arange(len(names))
    for k, (obj, off, c) in enumerate((("fo1", -0.3, "tab:orange"), ("fo2", -0.1, "tab:blue"))):
        ax.errorbar(x + off, [best["stats"][n][obj][0] for n in names], [best["stats"][n][obj][1] for n in names],
                    fmt="o", color=c, capsize=3, label=f"identified {obj}")
        ax.errorbar(x + off + 0.4, [PAPER_D_MM[n][k][0] for n in names], [PAPER_D_MM[n][k][1] for n in names],
                    fmt="s", mfc="none", color=c, capsize=3, label=f"paper {obj}")
    ax.set_xticks(x, names, rotation=35, ha="right", fontsize=7)
    ax.set_ylabel(f"d (mm, {best['reading']})")
    ax.set_title("Table I (fit data)")
    ax.legend(fontsize=7, ncol=2)
    ax = axes[2]
    for gname, curve in sens.items():
        ax.plot(curve["unit"], curve["loss"], "o-", label=gname)
    ax.set_xlabel("gene position in its range (0 = low, 1 = high); others at the optimum")
    ax.set_ylabel("Table I loss (mm)")
    ax.set_title("Sensitivity")
    ax.legend(fontsize=7)
    records.save_figure(fig, out / f"{NAME}.png", dpi=110)


def write_atomic(path: pathlib.Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 objects, 2 runs, tiny GA and model (a CI check)")
    ap.add_argument("--out", default=str(RESULTS), help="output directory (default benchmarks/results)")
    ap.add_argument("--n-points", type=int, default=None, help="planner points (default 512; quick 64)")
    ap.add_argument("--lhs", type=int, default=None, help="Latin-hypercube designs per normalisation (default 8)")
    ap.add_argument("--cma-generations", type=int, default=None, help="CMA-ES generations (default 3)")
    ap.add_argument("--cma-population", type=int, default=None, help="CMA-ES designs per generation (default 5)")
    ap.add_argument("--strong-evals", type=int, default=None, help="evaluations of the strong optimum (default 20000)")
    ap.add_argument("--skip", default="", help="comma list of phases to skip: validate,sensitivity,strong")
    args = ap.parse_args(argv)
    # Compiled programs persist across runs (a resumed run does not pay the compiles again;
    # SCOOPJAX_CACHE_DIR=off turns it off).
    from scoopjax import cache

    cache.enable()
    q = args.quick
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = scoopjax.ModelConfig(n_points=args.n_points or (64 if q else 512))
    srch = scoopjax.SearchConfig(population_size=8 if q else 50, max_generations=2 if q else 10,
                                 min_generations=1 if q else 3, stall_window=1 if q else 3)
    n_lhs = args.lhs if args.lhs is not None else (2 if q else 8)
    cma_gens = args.cma_generations if args.cma_generations is not None else (1 if q else 3)
    cma_pop = args.cma_population or (4 if q else 5)
    strong_evals = args.strong_evals or (400 if q else 20_000)
    skip = set(filter(None, args.skip.split(",")))
    names = ["apple", "gelatin_box"] if q else list(objects.table_ii_names())
    runs = 2 if q else RUNS
    store = Store(out / f"{NAME}.jsonl")
    pr1 = {o: table1_problems(names, runs, o) for o in ("fo1", "fo2")}
    t_start = time.perf_counter()
    from scipy.stats import qmc

    with progress() as prog:
        total = 2 * (1 + n_lhs) + cma_gens * cma_pop
        task = prog.add_task("designs (Table I fit)", total=total)
        recs = []

        def ev(rid, g, norm):
            r = evaluate(store, rid, g, norm, pr1, cfg=cfg, srch=srch)
            recs.append(r)
            prog.advance(task)
            prog.update(task, description=f"designs (best loss {min(x['loss'] for x in recs):.2f} mm)")
            return r

        for norm in NORMS:
            ev(f"default/{norm}", default_genes(), norm)
        for norm in NORMS:
            U = qmc.LatinHypercube(d=len(GENES), seed=17).random(n_lhs)
            for j, u in enumerate(U):
                ev(f"lhs/{norm}/{j}", genes_of_unit(u), norm)
        best = min(recs, key=lambda r: r["loss"])
        norm = best["norm"]
        from evosax.algorithms import CMA_ES

        es = CMA_ES(population_size=cma_pop, solution=jnp.zeros(len(GENES)))
        params = es.default_params.replace(std_init=0.15)
        key = jax.random.key(17)
        state = es.init(key, jnp.asarray(unit_of_genes(best["genes"]), jnp.float32), params)
        for gen in range(cma_gens):
            key, ka, kt = jax.random.split(key, 3)
            U, state = es.ask(ka, state, params)
            U = np.clip(np.asarray(U), 0.0, 1.0)
            losses = [ev(f"cma/{norm}/{gen}/{j}", genes_of_unit(u), norm)["loss"] for j, u in enumerate(U)]
            state, _ = es.tell(kt, jnp.asarray(U, jnp.float32), jnp.asarray(losses, jnp.float32), state, params)
    best = min(recs, key=lambda r: r["loss"])
    g, norm = best["genes"], best["norm"]
    fit_wall = time.perf_counter() - t_start

    sens = {}
    if "sensitivity" not in skip:
        u0 = unit_of_genes(g)
        todo = [(k, v) for k in range(len(GENES)) for v in (0.0, 1.0)]
        with progress() as prog:
            task = prog.add_task("sensitivity", total=len(todo))
            for k, v in todo:
                u = u0.copy()
                u[k] = v
                gk = list(GENES)[k]
                r = evaluate(store, f"sens/{best['id']}/{gk}/{v}", genes_of_unit(u), norm, pr1, cfg=cfg, srch=srch)
                c = sens.setdefault(gk, {"unit": [u0[k]], "loss": [best["loss"]]})
                c["unit"].append(v)
                c["loss"].append(r["loss"])
                prog.advance(task)
        for c in sens.values():
            o = np.argsort(c["unit"])
            c["unit"] = [float(c["unit"][i]) for i in o]
            c["loss"] = [float(c["loss"][i]) for i in o]
    val = {}
    if "validate" not in skip:
        pr9 = exp1_problems(q)
        chunk = len(pr1["fo2"].clouds)
        for tag, (gg, nn) in {"identified": (g, norm), "default": (default_genes(), "mm")}.items():
            val[tag] = validate(store, f"fig9/{tag}/{best['id']}" if tag == "identified" else "fig9/default/mm",
                                gg, nn, pr9, cfg=cfg, srch=srch, chunk=chunk)
    strong = strong_default = None
    if "strong" not in skip:
        one = [i for i, lbl in enumerate(pr1["fo2"].labels) if lbl[2] == 0]
        sub = Problems([pr1["fo2"].clouds[i] for i in one], pr1["fo2"].keys[jnp.asarray(one)],
                       [pr1["fo2"].labels[i] for i in one], [0.0] * len(one))
        ga_rows = [{"fitness": best["rows"]["fo2"][i][ROW.index("fitness")]} for i in one]
        strong = strong_optimum(store, f"strong/{best['id']}/{strong_evals}", g, norm, sub, ga_rows, cfg=cfg,
                                evals=strong_evals)
        base = store.get("default/mm")  # today's default design: the one the library keeps
        if base is not None and "rows" in base:
            ga0 = [{"fitness": base["rows"]["fo2"][i][ROW.index("fitness")]} for i in one]
            strong_default = strong_optimum(store, f"strong/default/mm/{strong_evals}", default_genes(), "mm", sub,
                                            ga0, cfg=cfg, evals=strong_evals)

    summary = {"best": {k: best[k] for k in ("id", "genes", "norm", "reading", "loss", "rms_mm", "fo2_lower_mean",
                                             "fo2_lower_std", "fo2_mean_d_mm", "by_reading", "improved_after_gen1",
                                             "generations_hist", "wall_s", "loadavg")},
               "hand_si": {k: float(v) for k, v in dataclasses.asdict(hand_of(g)).items()
                           if isinstance(v, float)},
               "defaults": {r["id"]: {k: r[k] for k in ("loss", "rms_mm", "fo2_lower_mean", "fo2_lower_std",
                                                         "fo2_mean_d_mm", "reading", "by_reading", "wall_s", "loadavg")}
                            for r in recs if r["id"].startswith("default/")},
               "sensitivity": sens, "validation_fig9": {k: {kk: v[kk] for kk in ("fig9", "distinct_plans", "wall_s",
                                                                                 "loadavg")} for k, v in val.items()},
               "strong_optimum": None if strong is None else {k: strong[k] for k in strong if k not in ("id",)},
               "strong_optimum_default": None if strong_default is None else {
                   k: strong_default[k] for k in strong_default if k not in ("id",)},
               "config": {"model_config": dataclasses.asdict(cfg), "search_config": dataclasses.asdict(srch),
                          "genes": GENES, "lhs_per_norm": n_lhs, "cma_generations": cma_gens,
                          "cma_population": cma_pop, "order_penalty_mm": ORDER_PENALTY_MM, "runs": runs,
                          "objects": names, "quick": q},
               "norm_pairs": [[r["id"], r["loss"], store.get(r["id"].replace("/mm/", "/radius/"))["loss"]]
                              for r in recs if r["id"].startswith("lhs/mm/") and store.get(r["id"].replace("/mm/", "/radius/"))],
               "reading_wins": {rd: sum(r["reading"] == rd for r in recs) for rd in READINGS},
               "n_design_evaluations": len(recs), "fit_wall_s_this_run": fit_wall,
               "design_eval_s": {"median": float(np.median([r["wall_s"] for r in recs])),
                                 "loadavg_median": float(np.median([r["loadavg"] for r in recs]))},
               "targets": TARGETS}
    write_summary(out, NAME, summary)
    md = markdown(summary, best)
    write_atomic(out / f"{NAME}.md", md)
    plot([r for r in recs], best, sens, out)
    print(md)


if __name__ == "__main__":
    main()
