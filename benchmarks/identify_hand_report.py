"""The markdown report of ``benchmarks/identify_hand.py`` (its summary JSON as tables)."""

from __future__ import annotations


def markdown(s: dict, best: dict) -> str:
    from table1_fo1_vs_fo2 import PAPER_D_MM

    b = s["best"]
    L = ["# Identifying the SSG's unpublished dimensions from Table I (fit) and Fig. 9 (held out)", "",
         "Produced by `benchmarks/identify_hand.py`; numbers from `identify_hand_summary.json`.", "",
         "How to read it: every design is planned on Table I's 11 view clouds with Table I's GA keys (5 runs per "
         "objective, fixed seeds, 512 model points, plane offset = the lowest cloud point, so the default's row "
         "differs from `table1_fo1_vs_fo2.md`). The loss of one design carries the GA's run-to-run noise (5 runs); "
         "neighbouring designs differ by a few mm for that reason alone, so losses closer than ~3 mm do not rank "
         "designs. The palm-gap reading of d is the distance along the scoop axis from the hinge line (H's origin) "
         "to the nearest cloud point; it is negative where a pitched palm (α < 0) lets the object reach behind "
         "the hinge. The sensitivity moves one gene to each end of its range with the others at the optimum.", "",
         "## Best design (fit on Table I only)", "", "| gene | value |", "|---|---|"]
    L += [f"| {k} | {v:.3g} |" for k, v in b["genes"].items()]
    L += [f"| GII length normalisation | {b['norm']} |", f"| d reading | {b['reading']} |", "",
          f"Loss {b['loss']:.2f} mm (RMS {b['rms_mm']:.2f} mm); fo2 lower mean d {b['fo2_lower_mean']}/11, lower std "
          f"{b['fo2_lower_std']}/11; mean fo2 d {b['fo2_mean_d_mm']:.1f} mm (paper 5.6 mm). GA runs whose best improved "
          f"after generation 1: {100 * b['improved_after_gen1']:.0f} %.", "",
          "| baseline (today's design, d ≥ 0) | loss (mm) | RMS (mm) | fo2 lower mean | fo2 lower std | fo2 mean d (mm) |",
          "|---|---|---|---|---|---|"]
    for k, v in s["defaults"].items():
        L.append(f"| {k} ({v['reading']}) | {v['loss']:.2f} | {v['rms_mm']:.2f} | {v['fo2_lower_mean']}/11 | "
                 f"{v['fo2_lower_std']}/11 | {v['fo2_mean_d_mm']:.1f} |")
    pairs = s.get("norm_pairs", [])
    if pairs:
        L += ["", f"GII normalisation, the same Latin-hypercube designs: millimetres give the lower loss in "
              f"{sum(a < b for _, a, b in pairs)}/{len(pairs)} (" + ", ".join(f"{a:.1f} vs {b:.1f}" for _, a, b in pairs) +
              " mm, mm vs radius). Better d reading per design (fit stage): " +
              ", ".join(f"{k} {v}" for k, v in s["reading_wins"].items()) + "."]
    L += ["", f"Generations run by the GA with the best design (Table I, 110 runs; index = generations): "
          f"{b['generations_hist']}."]
    L += ["", "| object | paper fo1 | fit fo1 | paper fo2 | fit fo2 |", "|---|---|---|---|---|"]
    for nm, st in best["stats"].items():
        p = PAPER_D_MM[nm]
        L.append(f"| {nm} | {p[0][0]} ± {p[0][1]} | {st['fo1'][0]:.1f} ± {st['fo1'][1]:.1f} | {p[1][0]} ± {p[1][1]} | "
                 f"{st['fo2'][0]:.1f} ± {st['fo2'][1]:.1f} |")
    if s["validation_fig9"]:
        L += ["", "## Validation: Fig. 9 statistics (held out; 110 Experiment 1 plans, fo2)", "",
              "| design | reading | θ in ±21° (paper 76/110) | d ∈ [0, 5] mm (paper 56.4 %) | ρ(θR, h) (−0.82) | ρ(θL, h) (0.79) | distinct plans |",
              "|---|---|---|---|---|---|---|"]
        for k, v in s["validation_fig9"].items():
            for rd, f in v["fig9"].items():
                L.append(f"| {k} | {rd} | {f['theta_within_21deg']}/{f['n']} | {100 * f['d_in_0_5mm_share']:.1f} % | "
                         f"{f['rho_theta_r_h']:.2f} | {f['rho_theta_l_h']:.2f} | {v['distinct_plans']} |")
    if s["sensitivity"]:
        L += ["", "## Sensitivity (Table I loss, mm, one gene at its range's low / high end, the optimum between)", "",
              "| gene | loss along the range | spread |", "|---|---|---|"]
        for k, c in s["sensitivity"].items():
            L.append(f"| {k} | " + ", ".join(f"{u:.2f}: {v:.2f}" for u, v in zip(c["unit"], c["loss"], strict=True)) +
                     f" | {max(c['loss']) - min(c['loss']):.2f} |")
    if s["strong_optimum"]:
        so = s["strong_optimum"]
        L += ["", f"## Search quality: GA against a {so['evaluations_per_problem']}-evaluation CMA-ES per problem", "",
              f"GA / strong fitness: mean {so['ga_over_strong_mean']:.3f}, min {so['ga_over_strong_min']:.3f} "
              f"(target ≥ 0.97) over {len(so['ga_fitness'])} fo2 problems (run 0 of each object)."]
        sd = s.get("strong_optimum_default")
        if sd:
            L += ["", f"Today's default design (GII in mm, d ≥ 0): mean {sd['ga_over_strong_mean']:.3f}, "
                  f"min {sd['ga_over_strong_min']:.3f} over the same problems."]
    v9 = s["validation_fig9"].get("identified", {}).get("fig9", {}).get(b["reading"])
    so = s["strong_optimum"]
    if v9 and so:
        T = s["targets"]
        ok = lambda c: "met" if c else "**missed**"
        L += ["", "## Targets of issue 17", "", "| target | measured | |", "|---|---|---|",
              f"| fo2 lower mean d on ≥ {T['fo2_lower_mean_min']}/11 (fit) | {b['fo2_lower_mean']}/11 | "
              f"{ok(b['fo2_lower_mean'] >= T['fo2_lower_mean_min'])} |",
              f"| mean fo2 d ≤ {T['fo2_mean_d_max_mm']} mm (fit) | {b['fo2_mean_d_mm']:.1f} mm ({b['reading']}) | "
              f"{ok(b['fo2_mean_d_mm'] <= T['fo2_mean_d_max_mm'])} |",
              f"| θ in ±21° on ≥ {T['theta21_min']}/110 (held out) | {v9['theta_within_21deg']}/{v9['n']} | "
              f"{ok(v9['theta_within_21deg'] >= T['theta21_min'])} |",
              f"| ρ(θR, h) ≤ −{T['rho_abs_min']}, ρ(θL, h) ≥ {T['rho_abs_min']} (held out) | "
              f"{v9['rho_theta_r_h']:.2f}, {v9['rho_theta_l_h']:.2f} | "
              f"{ok(v9['rho_theta_r_h'] <= -T['rho_abs_min'] and v9['rho_theta_l_h'] >= T['rho_abs_min'])} |",
              f"| different objects get different plans | {s['validation_fig9']['identified']['distinct_plans']}/110 distinct | "
              f"{ok(s['validation_fig9']['identified']['distinct_plans'] > 100)} |",
              f"| best fitness improves after generation 1 in most runs | {100 * b['improved_after_gen1']:.0f} % | "
              f"{ok(b['improved_after_gen1'] > 0.5)} |",
              f"| GA ≥ 97 % of the strong optimum | mean {so['ga_over_strong_mean']:.3f}, min {so['ga_over_strong_min']:.3f} | "
              f"{ok(so['ga_over_strong_mean'] >= 0.97)} |",
              f"| one design (110 plans) ≤ 10 s | median {s['design_eval_s']['median']:.1f} s at load "
              f"{s['design_eval_s']['loadavg_median']:.1f} on 2 cores (not a quiet machine) | not measured quiet |"]
    L += ["", f"Design evaluation (11 objects × {s['config']['runs']} runs × 2 objectives): median "
          f"{s['design_eval_s']['median']:.1f} s at load {s['design_eval_s']['loadavg_median']:.1f} "
          f"(first calls include compiles)."]
    return "\n".join(L) + "\n"
