"""Hand-design co-optimisation scored in physics (issue 17, deliverable 3; the paper's future work).

The paper asks whether "a longer scoop (or shorter fingers)" would have done better. This searches
SSG designs for the expected *simulated* success over the Table II objects and the paper's scene
kinds — the open table (Exp. 1), the wall with both slides (Exp. 2: down the wall, on the table
toward it) and the open box (Exp. 3b) — with ``scoopjax.workflows.design``: an outer evosax CMA-ES over
design genes, and inside it, for every design, the batched planner (designs as data: one compiled
program serves every design) and C MuJoCo with the MJCF built from the same ``HandParams``
(``design.sim_score``). Success is the project's honest rule (lifted ≥ 5 cm, held through the
transport, a finger on the object; "caught without fingers" fails; a plan whose model finds no
grasp is re-planned once and never executed).

Design genes (SI inside, mm in the records): ``scoop_length`` ∈ [80, 200] mm, ``phalanx_length``
∈ [20, 50] mm (4 phalanges: fingers 80–200 mm) and the planning model's d origin ``d_offset`` ∈
[−40, 0] mm (where the planner aims the object on the scoop: identified at −15.9 mm from Table I).
Every other dimension is the default's. d ≤ 80 mm from the d origin for every design; ahead of a
wall, d's lower bound keeps the design's scoop tip from passing it (``scenario.scenario_bounds``).
The open box is sized once for the longest scoop of the space (``scenario.box_inner_length``),
so every design meets the same box.

Fixed reference designs, evaluated like the others: today's default (160 mm scoop, 4 × 35 mm
fingers), ``HandParams.identified()`` (82.5 mm scoop, fitted to Table I only), and the paper's two
suggestions applied to the default: a *longer scoop* (200 mm) and *shorter fingers* (4 × 28 mm).

Two scenario sets kept apart: the **search set** (its own seeds; the score CMA-ES climbs) and the
**check set** (other seeds, larger), on which the reference designs and the best co-designed ones
are re-evaluated: the numbers reported as the answer come from the check set only.

Usage: ``PYTHONPATH=. nice -n 10 python benchmarks/co_design.py [--quick] [--population P] [--generations G]``.
Outputs ``co_design.jsonl`` (one record per evaluated design and set; a rerun skips those done and
replays the CMA-ES from them), ``co_design_summary.json``, ``co_design.md`` and ``co_design.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import table3_success as T3  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax.data import objects  # noqa: E402
from scoopjax.model.hand import HandParams  # noqa: E402
from scoopjax.workflows import design as D  # noqa: E402
from scoopjax.workflows import records  # noqa: E402
from scoopjax.workflows.records import RESULTS, TrialLog, git_commit, machine_info, progress, write_summary  # noqa: E402
from scoopjax.workflows.scenario import Scenario, TrialSpec  # noqa: E402

NAME = "co_design"
SPACE = D.DesignSpace((D.Gene("scoop_length", 0.08, 0.20), D.Gene("phalanx_length", 0.02, 0.05),
                       D.Gene("d_offset", -0.04, 0.0)))
"""The co-design genes (SI)."""
CONDITIONS = ("table", "wall_wall", "wall_table", "box")
"""Scene kinds: open table, wall (slide down the wall / on the table toward it), open box."""
COND_LABEL = {"table": "table (Exp. 1)", "wall_wall": "wall, slide down the wall (Exp. 2)",
              "wall_table": "wall, slide on the table (Exp. 2)", "box": "open box (Exp. 3b)"}
SEARCH_SEED, CHECK_SEED = 50_000, 60_000
"""Seed bases of the two scenario sets (table3_success.py uses 10 000–30 999)."""


def references() -> dict[str, HandParams]:
    """The fixed reference designs (scalar leaves)."""
    h = HandParams()
    return {"default": h, "identified": HandParams.identified(),
            "longer_scoop": dataclasses.replace(h, scoop_length=0.200),
            "shorter_fingers": dataclasses.replace(h, phalanx_length=0.028)}


def genes_mm(h: HandParams) -> dict:
    return {"scoop_length_mm": 1e3 * float(h.scoop_length), "phalanx_length_mm": 1e3 * float(h.phalanx_length),
            "finger_length_mm": 1e3 * h.n_phalanges * float(h.phalanx_length),
            "finger_to_scoop": h.n_phalanges * float(h.phalanx_length) / float(h.scoop_length),
            "d_offset_mm": 1e3 * float(h.d_offset), "scoop_half_width_mm": 1e3 * float(h.scoop_half_width),
            "finger_base_y_mm": 1e3 * float(h.finger_base_y), "finger_base_z_mm": 1e3 * float(h.finger_base_z)}


def design_key(h: HandParams) -> str:
    """A design's id: its traced fields at 0.01 mm."""
    return ",".join(f"{f.name}={1e3 * float(getattr(h, f.name)):.2f}" for f in dataclasses.fields(h)
                    if not f.metadata.get("static", False))


def scenario_specs(seed0: int, per_condition: int, names: list[str]) -> list[TrialSpec]:
    """Trial specs of one scenario set: ``per_condition`` draws per object and scene kind."""
    rng = np.random.default_rng(seed0)
    out = []
    for i, nm in enumerate(names):
        poses = list(objects.load(nm).rest_poses)
        for t in range(per_condition):
            seed = seed0 + 100 * i + 10 * t
            pose, yaw = poses[int(rng.integers(len(poses)))], float(rng.uniform(-math.pi, math.pi))
            out.append(TrialSpec(f"table/{nm}/{t}", "table", nm, pose, yaw, "table", seed=seed))
            wpose, wyaw = T3.ORIENTATIONS[nm][int(rng.integers(len(T3.ORIENTATIONS[nm])))]
            wyaw += math.radians(float(rng.uniform(-5, 5)))
            for j, slide in enumerate(("wall", "table")):
                out.append(TrialSpec(f"wall_{slide}/{nm}/{t}", f"wall_{slide}", nm, wpose, wyaw, "wall",
                                       seed=seed + 1 + j, setup_kw=(("slide", slide),)))
            bpose, byaw = poses[int(rng.integers(len(poses)))], float(rng.choice([0.0, math.pi / 2]))
            out.append(TrialSpec(f"box/{nm}/{t}", "box", nm, bpose, byaw, "box", seed=seed + 3,
                                   setup_kw=(("fit_scoop_length", SPACE.genes[0].high),)))
    return out


def scenarios_of(specs: list[TrialSpec]) -> list[Scenario]:
    return [s.scenario() for s in specs]


class Evaluator:
    """Evaluates designs on one scenario set, one JSONL record per design (cached: resumable)."""

    def __init__(self, store: TrialLog, stage: str, scenarios, key, kw, prog, task):
        self.store, self.stage, self.scenarios, self.key, self.kw = store, stage, scenarios, key, kw
        self.prog, self.task = prog, task
        self.evaluated = 0

    def rid(self, h: HandParams) -> str:
        return f"{self.stage}/{design_key(h)}"

    def __call__(self, hands: HandParams, *, gen: int | None = None, names: list[str] | None = None,
                 units: np.ndarray | None = None) -> np.ndarray:
        P = D.n_designs(hands)
        designs = [D.design_at(hands, i) for i in range(P)]
        todo = [i for i, h in enumerate(designs) if not self.store.done(self.rid(h))]
        self.prog.advance(self.task, len(self.scenarios) * (P - len(todo)))
        if todo:
            sub = jax.tree.map(lambda v: jnp.asarray(np.asarray(v).reshape(-1)[np.asarray(todo)], jnp.float32)
                               if np.ndim(v) else jnp.full((len(todo),), v, jnp.float32), hands)
            t0 = [time.perf_counter()]

            def done(j, recs):
                i = todo[j]
                h = designs[i]
                dt = time.perf_counter() - t0[0]
                t0[0] = time.perf_counter()
                ok = [r["success"] for r in recs]
                self.store.append({
                    "id": self.rid(h), "stage": self.stage, "generation": gen,
                    "name": None if names is None else names[i],
                    "unit": None if units is None else [float(u) for u in units[i]],
                    "genes": genes_mm(h), "success": int(sum(ok)), "n": len(ok), "rate": float(np.mean(ok)),
                    "by_condition": {c: [sum(r["success"] for r in recs if r["scenario"].startswith(c + "/")),
                                         sum(r["scenario"].startswith(c + "/") for r in recs)] for c in CONDITIONS},
                    "failures": {k: sum(r["failure"] == k for r in recs) for k in sorted({r["failure"] for r in recs} - {""})},
                    "wall_s": dt, "load1": os.getloadavg()[0], "scenarios": recs})
                self.prog.advance(self.task, len(self.scenarios))

            D.simulated_success(sub, self.scenarios, key=self.key, on_design=done, **self.kw)
            self.evaluated += len(todo)
        return np.array([self.store.records[self.rid(h)]["rate"] for h in designs])


def stack(hs: list[HandParams]) -> HandParams:
    return jax.tree.map(lambda *v: jnp.asarray(v, jnp.float32), *hs)


def plot(search: list[dict], check: list[dict], out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3))
    ax = axes[0]
    L = np.array([r["genes"]["scoop_length_mm"] for r in search])
    ratio = np.array([r["genes"]["finger_to_scoop"] for r in search])
    rate = np.array([r["rate"] for r in search])
    sc = ax.scatter(L, rate, c=ratio, cmap="viridis", s=28, alpha=0.8, label="searched designs (search set)")
    fig.colorbar(sc, ax=ax, label="finger length / scoop length")
    marks = {"default": ("*", "tab:red"), "identified": ("D", "tab:orange"), "longer_scoop": ("^", "tab:purple"),
             "shorter_fingers": ("v", "tab:brown"), "best": ("o", "k"), "runner_up": ("s", "0.4")}
    for r in check:
        m, c = marks.get(r["name"], ("x", "k"))
        ax.scatter([r["genes"]["scoop_length_mm"]], [r["rate"]], marker=m, s=110, facecolors="none", edgecolors=c,
                   linewidths=1.8, label=f"{r['name']} (check set)")
    ax.set_xlabel("scoop length (mm)")
    ax.set_ylabel("simulated success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("success vs scoop length")
    ax.legend(fontsize=7, loc="best")
    ax = axes[1]
    ax.scatter(ratio, rate, c=L, cmap="plasma", s=28, alpha=0.8)
    for r in check:
        m, c = marks.get(r["name"], ("x", "k"))
        ax.scatter([r["genes"]["finger_to_scoop"]], [r["rate"]], marker=m, s=110, facecolors="none", edgecolors=c,
                   linewidths=1.8)
    ax.set_xlabel("finger length / scoop length")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("success vs finger-to-scoop ratio (colour: scoop length)")
    records.save_figure(fig, out / f"{NAME}.png", dpi=120)


def _cond_cells(r: dict) -> str:
    return " | ".join(f"{r['by_condition'][c][0]}/{r['by_condition'][c][1]}" for c in CONDITIONS)


def _slope(search: list[dict]) -> tuple[float, float]:
    """Least-squares slope of the search-set rate against scoop length (per 10 mm) and its std error."""
    x = np.array([r["genes"]["scoop_length_mm"] for r in search]) / 10.0
    y = np.array([r["rate"] for r in search])
    if len(x) < 3 or np.ptp(x) == 0:
        return float("nan"), float("nan")
    A = np.stack([x, np.ones_like(x)], 1)
    coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
    s2 = float(np.sum((y - A @ coef) ** 2) / (len(x) - 2))
    se = math.sqrt(s2 / np.sum((x - x.mean()) ** 2))
    return float(coef[0]), se


def markdown(search, check, note, answer, verdict) -> str:
    L = ["# Hand-design co-optimisation scored in physics (issue 17)", "", note, "", "## The answer", "", *answer, "",
         *verdict, "",
         "## Check set (separate seeds): reference designs and the best co-designed ones", "",
         "| design | scoop (mm) | fingers (mm) | finger / scoop | d origin (mm from scoop centre) | success | "
         "success of the executed plans | " + " | ".join(COND_LABEL[c] for c in CONDITIONS) + " | failures |",
         "|---|---|---|---|---|---|---|" + "---|" * len(CONDITIONS) + "---|"]
    for r in check:
        g = r["genes"]
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items(), key=lambda kv: -kv[1]))
        L.append(f"| {r['name']} | {g['scoop_length_mm']:.1f} | {g['finger_length_mm']:.1f} | {g['finger_to_scoop']:.2f} | "
                 f"{g['d_offset_mm']:.1f} | **{r['success']}/{r['n']}** | {r['success']}/{r['n'] - r['failures'].get('planner', 0)} | "
                 f"{_cond_cells(r)} | {fails} |")
    L += ["", "## Search set: every evaluated design", "",
          "| generation | design | scoop (mm) | fingers (mm) | finger / scoop | d origin (mm) | success | "
          + " | ".join(COND_LABEL[c] for c in CONDITIONS) + " | wall s | load |",
          "|---|---|---|---|---|---|---|" + "---|" * len(CONDITIONS) + "---|---|"]
    for r in sorted(search, key=lambda r: (-1 if r["generation"] is None else r["generation"])):
        g = r["genes"]
        gen = "ref" if r["generation"] is None else str(r["generation"])
        L.append(f"| {gen} | {r['name'] or ''} | {g['scoop_length_mm']:.1f} | {g['finger_length_mm']:.1f} | "
                 f"{g['finger_to_scoop']:.2f} | {g['d_offset_mm']:.1f} | {r['success']}/{r['n']} | {_cond_cells(r)} | "
                 f"{r['wall_s']:.0f} | {r['load1']:.1f} |")
    L += ["", "![success vs scoop size](co_design.png)", ""]
    return "\n".join(L) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sets and model for a few-minute check")
    ap.add_argument("--out", default=str(RESULTS))
    ap.add_argument("--population", type=int, default=None, help="CMA-ES designs per generation (default 6; quick 4)")
    ap.add_argument("--generations", type=int, default=None, help="CMA-ES generations (default 4; quick 1)")
    ap.add_argument("--search-per-condition", type=int, default=1, help="search-set draws per object and scene kind")
    ap.add_argument("--check-per-condition", type=int, default=2, help="check-set draws per object and scene kind")
    ap.add_argument("--n-points", type=int, default=None, help="planner points (default 512; quick 64)")
    ap.add_argument("--ga-population", type=int, default=None, help="planner GA population (default 50; quick 8)")
    ap.add_argument("--chunk", type=int, default=4, help="problems per compiled planner call")
    args, out = records.parse_with_out(ap, argv)
    pop = args.population or (4 if args.quick else 6)
    gens = args.generations or (1 if args.quick else 4)
    n_pts = args.n_points or (64 if args.quick else 512)
    ga_pop = args.ga_population or (8 if args.quick else 50)
    cfg = scoopjax.ModelConfig(n_points=n_pts, **({"area_grid": 32} if args.quick else {}))
    srch = scoopjax.SearchConfig(population_size=ga_pop, max_generations=2 if args.quick else 10,
                                 min_generations=1 if args.quick else 3, stall_window=1 if args.quick else 3)
    names = ["gelatin_box", "apple"] if args.quick else list(objects.table_ii_names())
    search_specs = scenario_specs(SEARCH_SEED, 1 if args.quick else args.search_per_condition, names)
    check_specs = scenario_specs(CHECK_SEED, 1 if args.quick else args.check_per_condition, names)
    assert not {s.seed for s in search_specs} & {s.seed for s in check_specs}  # the two sets are apart
    store = TrialLog(out / f"{NAME}.jsonl")
    kw = dict(objective="fo2", config=cfg, search=srch, chunk=args.chunk)
    refs = references()
    n_check = len(refs) + 2
    total = len(search_specs) * (len(refs) + pop * gens) + len(check_specs) * n_check
    t_start, load0 = time.perf_counter(), os.getloadavg()
    search_sc, check_sc = scenarios_of(search_specs), scenarios_of(check_specs)
    with progress() as prog:
        task = prog.add_task(f"co-design: design × scenario ({len(search_sc)} search, {len(check_sc)} check)", total=total)
        ev_search = Evaluator(store, "search", search_sc, jax.random.key(0), kw, prog, task)
        ev_check = Evaluator(store, "check", check_sc, jax.random.key(1), kw, prog, task)
        ev_search(stack(list(refs.values())), names=list(refs))
        gen_counter = [0]

        def score(hands):
            U = np.stack([[(float(getattr(D.design_at(hands, i), g.name)) - g.low) / g.span for g in SPACE.genes]
                          for i in range(D.n_designs(hands))])
            s = ev_search(hands, gen=gen_counter[0], units=U)
            gen_counter[0] += 1
            return s

        res = D.co_design(jax.random.key(17), score, SPACE, population=pop, generations=gens, std_init=0.3)
        # Final candidates: the best two distinct searched designs, checked with the references.
        order = np.argsort(-res.scores.reshape(-1), kind="stable")
        flat = res.population_unit.reshape(-1, len(SPACE.genes))
        picks = []
        for k in order:
            h = D.design_at(SPACE.hands(flat[k:k + 1]), 0)
            if design_key(h) not in [design_key(p) for p in picks]:
                picks.append(h)
            if len(picks) == 2:
                break
        cands = dict(refs, best=picks[0], **({"runner_up": picks[1]} if len(picks) > 1 else {}))
        ev_check(stack(list(cands.values())), names=list(cands))
    wall = time.perf_counter() - t_start
    n_new = [ev_search.evaluated + ev_check.evaluated]
    ids = [ev_search.rid(h) for h in refs.values()] + [ev_search.rid(D.design_at(SPACE.hands(flat[k:k + 1]), 0))
                                                      for k in range(len(flat))]
    ids = list(dict.fromkeys(ids))  # in order, each design once
    ref_names = {ev_search.rid(h): nm for nm, h in refs.items()}
    search = [dict(store.records[i], name=ref_names.get(i, store.records[i].get("name"))) for i in ids]
    check = [dict(store.records[ev_check.rid(h)], name=nm) for nm, h in cands.items()]
    best_search = store.records[ev_search.rid(cands["best"])]  # the searched design picked, on the set it was picked on
    default_search = store.records[ev_search.rid(refs["default"])]
    compute_s = float(sum(store.records[i]["wall_s"] for i in ids) + sum(r["wall_s"] for r in check))
    slope, se = _slope(search)
    by = {r["name"]: r for r in check}

    def frac(r):
        return f"{r['success']}/{r['n']} ({100 * r['rate']:.0f} %)"

    wall_c = lambda r, c: "{}/{}".format(*r["by_condition"][c])
    answer = [
        f"On the check set ({len(check_sc)} scenarios: {len(names)} objects × {len(CONDITIONS)} scene kinds × "
        f"{args.check_per_condition if not args.quick else 1} draws, seeds apart from the search), simulated success:",
        "",
        f"- today's default ({1e3 * float(HandParams().scoop_length):.0f} mm scoop, "
        f"{1e3 * HandParams().n_phalanges * float(HandParams().phalanx_length):.0f} mm fingers): **{frac(by['default'])}**; wall slides "
        f"{wall_c(by['default'], 'wall_wall')};",
        f"- a **longer scoop** (200 mm, same fingers): **{frac(by['longer_scoop'])}**; wall slides "
        f"{wall_c(by['longer_scoop'], 'wall_wall')};",
        f"- **shorter fingers** (4 × 28 = 112 mm, same scoop): **{frac(by['shorter_fingers'])}**; wall slides "
        f"{wall_c(by['shorter_fingers'], 'wall_wall')};",
        f"- the identified hand (82.5 mm scoop, fitted to Table I only): **{frac(by['identified'])}**; wall slides "
        f"{wall_c(by['identified'], 'wall_wall')};",
        f"- the best co-designed hand ({by['best']['genes']['scoop_length_mm']:.0f} mm scoop, "
        f"{by['best']['genes']['finger_length_mm']:.0f} mm fingers, d origin {by['best']['genes']['d_offset_mm']:.1f} mm; "
        f"{best_search['success']}/{best_search['n']} on the search set it was picked on): **{frac(by['best'])}**; wall slides "
        f"{wall_c(by['best'], 'wall_wall')}.",
        "",
        "Part of every difference is the planner: a plan whose own model finds no grasp (even after the re-plan) is "
        "not executed. Successes among the executed plans: "
        + ", ".join(f"{nm} {by[nm]['success']}/{by[nm]['n'] - by[nm]['failures'].get('planner', 0)}"
                    for nm in ("default", "longer_scoop", "shorter_fingers", "identified", "best"))
        + " (names as above).",
        "",
        f"On the search set, the best of the {len(ids) - len(refs)} searched designs scored {best_search['success']}/"
        f"{best_search['n']} against today's default {default_search['success']}/{default_search['n']}.",
        "",
        f"Across the {len(search)} designs of the search, the success rate changes by {100 * slope:+.1f} ± "
        f"{100 * se:.1f} percentage points per 10 mm of scoop length (least squares, ± one standard error; other genes "
        f"vary too). One trial is one Bernoulli draw: with n = {len(check_sc)}, a difference of two rates below "
        f"≈ {100 * 2 * math.sqrt(0.25 * 2 / max(len(check_sc), 1)):.0f} percentage points (two standard errors at 50 %) "
        f"does not rank designs.",
    ]
    mi = machine_info()
    note = (f"Produced by `benchmarks/co_design.py{' --quick' if args.quick else ''}` (commit `{git_commit()}`, "
            f"{mi['cpu_count']} CPUs, {mi['cpu']}). Planner: fo2, GA population {srch.population_size}, {cfg.n_points} "
            f"model points, designs as data (`scoopjax.workflows.trials.plan_scenarios`: one compiled program for every design); "
            f"execution: C MuJoCo with the MJCF of the same `HandParams`, default physics and controller; one re-plan "
            f"where the model finds no grasp (never executed). CMA-ES (evosax) over {', '.join(g.name for g in SPACE.genes)}"
            f" ({pop} designs × {gens} generations from the centre of the ranges, σ₀ = 0.3 of each range), after the 4 reference "
            f"designs (the identified one with d ≤ 80 mm like every design here; its fit's bound is 79.7 mm). Compute: "
            f"{compute_s / 60:.1f} min summed over the design evaluations (median {np.median([r['wall_s'] for r in search + check]):.0f} s "
            f"per design and set, 1-minute load {min(r['load1'] for r in search + check):.1f}–"
            f"{max(r['load1'] for r in search + check):.1f} on a shared 2-core machine: not a speed measurement); this "
            f"invocation {wall / 60:.1f} min (a resumed run recomputes nothing it finds in the JSONL).")
    se2 = 2 * math.sqrt(0.25 * 2 / max(len(check_sc), 1)) * len(check_sc)  # two standard errors, in trials
    d_long = by["longer_scoop"]["success"] - by["default"]["success"]
    d_short = by["shorter_fingers"]["success"] - by["default"]["success"]
    better = [nm for nm in ("longer_scoop", "shorter_fingers", "best") if by[nm]["success"] - by["default"]["success"] > se2]
    verdict = [
        "The paper's question: would \"a longer scoop (or shorter fingers)\" have avoided its wall-slide failures? "
        f"Here, on the check set, the longer scoop changes today's total by {d_long:+d} and the shorter fingers by "
        f"{d_short:+d} of {len(check_sc)} trials (two standard errors ≈ {se2:.0f} trials); on the slides down the wall "
        f"{wall_c(by['longer_scoop'], 'wall_wall')} and {wall_c(by['shorter_fingers'], 'wall_wall')} against "
        f"{wall_c(by['default'], 'wall_wall')}. "
        + ("So neither would do better in this simulation, and no searched design beats today's by more than the noise."
           if not better else f"Better than today's beyond the noise: {', '.join(better)}.")
        + " This answers it for the simulated hand and controller (issue 14's defaults, the same for every design), "
          "not for the real SSG."]
    tmp = out / f".{NAME}.md.tmp"
    tmp.write_text(markdown(search, check, note, answer, verdict))
    os.replace(tmp, out / f"{NAME}.md")
    plot(search, check, out)
    prev = out / f"{NAME}_summary.json"
    runs = []
    if prev.exists():
        try:
            runs = json.loads(prev.read_text()).get("runs", [])
        except (json.JSONDecodeError, OSError):
            runs = []
    runs.append({"wall_s": wall, "load_avg_at_start": load0, "load_avg_at_end": os.getloadavg(),
                 "designs_evaluated": n_new[0], "written": time.strftime("%Y-%m-%dT%H:%M:%S")})
    write_summary(out, NAME, {
        "runs": runs,
        "config": {"model_config": dataclasses.asdict(cfg), "search_config": dataclasses.asdict(srch),
                   "genes": [dataclasses.asdict(g) for g in SPACE.genes], "population": pop, "generations": gens,
                   "conditions": CONDITIONS, "objects": names, "search_scenarios": len(search_sc),
                   "check_scenarios": len(check_sc), "search_seed": SEARCH_SEED, "check_seed": CHECK_SEED,
                   "quick": args.quick, "chunk": args.chunk,
                   "box_fit_scoop_length_m": SPACE.genes[0].high},
        "this_run_wall_s": wall, "evaluations_compute_s": compute_s, "load_avg_at_start": load0, "load_avg_at_end": os.getloadavg(),
        "design_wall_s_median": float(np.median([r["wall_s"] for r in search + check])),
        "references": {k: genes_mm(h) for k, h in refs.items()},
        "check": [{k: r[k] for k in ("name", "genes", "success", "n", "rate", "by_condition", "failures")} for r in check],
        "best_search_rate": best_search["rate"], "default_search_rate": default_search["rate"], "rate_slope_per_10mm_scoop": slope, "rate_slope_se": se,
        "answer": answer, "verdict": verdict,
    })
    print("\n".join(answer))


if __name__ == "__main__":
    main()
