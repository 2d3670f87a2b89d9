"""Simulated success of nominal vs robust plans under perturbed object poses (issue 8's last check).

For each object: S seeds of a nominal fo2 plan (``scoopjax.plan``) and of a robust plan
(``scoopjax.robust.robust_plan``, objective ``fo2_robust``), each executed R times in C MuJoCo with
the object's start pose perturbed (σ = 5 mm in x, y and 5° in yaw: the robust planner's default
perturbation scale). Writes ``benchmarks/results/bench_robust_sim.json`` and ``.md``.

    python benchmarks/bench_robust_sim.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time
from collections import Counter

import jax
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "benchmarks")]


import scoopjax  # noqa: E402
from scoopjax import io, sim  # noqa: E402
from scoopjax.data import synthetic as scene  # noqa: E402
from scoopjax.planning import robust  # noqa: E402
from scoopjax.workflows.outcomes import reason_kind  # noqa: E402
from scoopjax.workflows.records import git_commit, machine_info, progress  # noqa: E402

OBJECTS = ("gelatin_box", "chips_can", "banana", "metal_mug", "spring_clamp", "apple")
POSE_NOISE = (0.005, math.radians(5.0))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_robust_sim.json"))
    a = ap.parse_args(argv)
    names = OBJECTS[:2] if a.quick else OBJECTS
    seeds, reps = (1, 2) if a.quick else (3, 8)
    rows = {}
    t0 = time.perf_counter()
    with progress() as prog:
        task = prog.add_task("objects", total=len(names))
        for i, name in enumerate(names):
            cloud = scene.sample_cloud(jax.random.key(100 + i), name, 1024)
            sc = sim.SimScene.from_object(name)
            row = {}
            for kind in ("nominal", "robust"):
                plans, fits = [], []
                for s in range(seeds):
                    k = jax.random.key(s)
                    if kind == "nominal":
                        p = scoopjax.plan(cloud, [0, 0, 1], key=k)
                    else:
                        p = robust.robust_plan(cloud, [0, 0, 1], key=k, objective="fo2_robust").plan
                    plans.append(p)
                    fits.append(float(p.fitness))
                rollouts = [p for p in plans for _ in range(reps)]
                found = [bool(p.grasp_found) for p in rollouts]  # no plan executed that cannot grasp
                run = [p for p, f in zip(rollouts, found, strict=True) if f]
                res = sim.simulate_batch(run, sc, key=jax.random.key(1000 + i), pose_noise=POSE_NOISE) if run else []
                ok = [bool(r.success) for r in res]
                fails = Counter(r.failure for r in res if not r.success)
                fails["planner"] = len(rollouts) - len(run)
                row[kind] = {"successes": int(sum(ok)), "trials": len(rollouts), "nominal_fitness_mean": float(np.mean(fits)),
                             "with_finger": int(sum(bool(r.with_finger) for r in res)),
                             "failures": dict(fails), "reasons": sorted({reason_kind(r.reason) for r in res if not r.success})}
            rows[name] = row
            prog.advance(task)
    tot = {k: (sum(r[k]["successes"] for r in rows.values()), sum(r[k]["trials"] for r in rows.values()),
               sum(r[k]["with_finger"] for r in rows.values())) for k in ("nominal", "robust")}
    summary = {"benchmark": "bench_robust_sim", "git_commit": git_commit(), "machine": machine_info(),
               "config": {"objects": list(names), "seeds": seeds, "reps_per_plan": reps,
                          "pose_noise_m_rad": POSE_NOISE, "quick": a.quick},
               "per_object": rows, "total": {k: {"successes": v[0], "trials": v[1], "with_finger": v[2]} for k, v in tot.items()},
               "success_rule": "paper (scoopjax.sim.success; with_finger beside it)",
               "wall_s": time.perf_counter() - t0}
    io.write_json(a.out, summary)
    md = ["| object | nominal fo2 plans | robust plans | nominal failures | robust failures |", "|---|---|---|---|---|"]
    fk = lambda f: ", ".join(f"{k} {v}" for k, v in sorted(f.items()) if v) or "–"
    for n, r in rows.items():
        md.append(f"| {n} | {r['nominal']['successes']}/{r['nominal']['trials']} | {r['robust']['successes']}/{r['robust']['trials']} "
                  f"| {fk(r['nominal']['failures'])} | {fk(r['robust']['failures'])} |")
    md.append(f"| **total** | **{tot['nominal'][0]}/{tot['nominal'][1]}** | **{tot['robust'][0]}/{tot['robust'][1]}** | | |")
    md.append(f"| with a finger at the end of the lift | {tot['nominal'][2]}/{tot['nominal'][1]} | {tot['robust'][2]}/{tot['robust'][1]} | | |")
    md.append("")
    md.append("Previous release (open-loop execution, success without the finger rule): nominal 64/144, robust 68/144.")
    pathlib.Path(a.out).with_suffix(".md").write_text(
        f"Simulated success (C MuJoCo, the paper's rule: picked up and held at the final position) under object-pose "
        f"noise σ = 5 mm, 5°; {seeds} seeds × {reps} "
        f"perturbed executions per object and planner. Commit {summary['git_commit']}.\n\n" + "\n".join(md) + "\n")
    print("\n".join(md))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
