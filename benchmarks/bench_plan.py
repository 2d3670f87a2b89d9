"""Planner speed and search quality.

* warm ``plan`` latency (median of ≥ 20 calls) and compile time, N = 1024, population 50;
* ``plan_batch`` throughput for 55 problems (11 objects × 5 seeds) in one compiled call;
* the GA comparison: the paper's GA vs evosax's CMA_ES, DE, PSO and SimpleGA — best fitness
  against evaluations over the object set (fixed 10-generation budget, no stall stop);
* the stall-rule measurement behind ``SearchConfig``'s defaults (generations run, fitness reached).

Writes ``benchmarks/results/bench_plan.json`` (machine, versions, config, git commit) and a PNG.

    python benchmarks/bench_plan.py [--quick] [--devices N]

Batched work is split over ``--devices`` JAX CPU devices (default: one per core; see
``scoopjax.planning.parallel``).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import jax

if __name__ == "__main__":  # the device count must be set before JAX starts
    _dev = sys.argv[sys.argv.index("--devices") + 1] if "--devices" in sys.argv else os.cpu_count()
    jax.config.update("jax_num_cpu_devices", int(_dev or 1))

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "benchmarks")]


import scoopjax  # noqa: E402
from scoopjax import io  # noqa: E402
from scoopjax.data import objects  # noqa: E402
from scoopjax.data import synthetic as scene
from scoopjax.planning.search import SearchConfig  # noqa: E402
from scoopjax.workflows.records import git_commit, machine_info  # noqa: E402


def _clouds(n: int, names) -> dict[str, np.ndarray]:
    return {nm: scene.sample_cloud(jax.random.key(i), nm, n) for i, nm in enumerate(names)}


def bench_latency(cloud, reps: int, config) -> dict:
    t0 = time.perf_counter()
    jax.block_until_ready(scoopjax.plan(cloud, [0, 0, 1], config=config))
    first = time.perf_counter() - t0
    times = []
    for i in range(reps):
        t = time.perf_counter()
        jax.block_until_ready(scoopjax.plan(cloud, [0, 0, 1], key=jax.random.key(i + 1), config=config))
        times.append(time.perf_counter() - t)
    return {"first_call_s": first, "compile_s_approx": first - float(np.median(times)),
            "warm_median_s": float(np.median(times)), "warm_p90_s": float(np.percentile(times, 90)), "reps": reps}


def bench_batch(clouds: dict, seeds: int, config) -> dict:
    items = [c for c in clouds.values() for _ in range(seeds)]
    keys = jax.random.split(jax.random.key(0), len(items))
    t0 = time.perf_counter()
    jax.block_until_ready(scoopjax.plan_batch(items, [0, 0, 1], keys=keys, config=config))
    first = time.perf_counter() - t0
    times = []
    for r in range(3):
        keys = jax.random.split(jax.random.key(r + 1), len(items))
        t = time.perf_counter()
        ps = scoopjax.plan_batch(items, [0, 0, 1], keys=keys, config=config)
        jax.block_until_ready(ps)
        times.append(time.perf_counter() - t)
    return {"problems": len(items), "first_call_s": first, "warm_median_s": float(np.median(times)),
            "plans_per_s": len(items) / float(np.median(times)), "mean_fitness": float(np.mean(np.asarray(ps.fitness)))}


def ga_comparison(clouds: dict, seeds: int, config, generations: int) -> dict:
    out = {}
    for alg in ("ga", "cma_es", "de", "pso", "simple_ga"):
        search = SearchConfig(algorithm=alg, max_generations=generations, min_generations=generations)
        items = [c for c in clouds.values() for _ in range(seeds)]
        keys = jax.random.split(jax.random.key(11), len(items))
        ps = scoopjax.plan_batch(items, [0, 0, 1], keys=keys, config=config, search=search)
        hist = np.asarray(ps.history)  # (B, G + 1) best so far
        out[alg] = {
            "evaluations": ((np.arange(generations + 1) + 1) * search.population_size).tolist(),
            "mean_best_fitness": hist.mean(0).tolist(),
            "final_mean": float(hist[:, -1].mean()),
            "final_per_object": {nm: float(hist[i * seeds:(i + 1) * seeds, -1].mean()) for i, nm in enumerate(clouds)},
        }
        print(f"  {alg:9s} final mean best fitness {out[alg]['final_mean']:.4f}")
    return out


def stall_study(clouds: dict, seeds: int, config) -> dict:
    """Generations run and fitness reached under stall windows W (δ = 0.05), vs a 30-generation run."""
    items = [c for c in clouds.values() for _ in range(seeds)]
    keys = jax.random.split(jax.random.key(5), len(items))
    long = scoopjax.plan_batch(items, [0, 0, 1], keys=keys, config=config,
                               search=SearchConfig(max_generations=30, min_generations=30, stall_window=1))
    ref = np.asarray(long.fitness)
    rows = {}
    for W, gmin in ((1, 1), (2, 2), (3, 3), (5, 5)):
        s = SearchConfig(max_generations=30, min_generations=gmin, stall_window=W)
        ps = scoopjax.plan_batch(items, [0, 0, 1], keys=keys, config=config, search=s)
        g = np.asarray(ps.generations)
        rows[f"W={W}"] = {"generations_mean": float(g.mean()), "generations_max": int(g.max()),
                          "fitness_vs_30_generations": float(np.mean(np.asarray(ps.fitness) / np.maximum(ref, 1e-9)))}
        print(f"  stall W={W}: generations mean {g.mean():.1f} max {g.max()}, fitness / 30-gen "
              f"{rows[f'W={W}']['fitness_vs_30_generations']:.3f}")
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 objects, fewer repetitions")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_plan.json"))
    ap.add_argument("--devices", type=int, default=os.cpu_count(), help="JAX CPU devices (set before JAX starts)")
    a = ap.parse_args(argv)
    names = objects.table_ii_names()[:3] if a.quick else objects.table_ii_names()
    cfg = scoopjax.ModelConfig(n_points=1024)
    clouds = _clouds(1024, names)
    print("latency (chips can, N = 1024, population 50)")
    lat = bench_latency(clouds.get("chips_can", next(iter(clouds.values()))), 5 if a.quick else 20, cfg)
    print(f"  first call {lat['first_call_s']:.1f} s, warm median {1e3 * lat['warm_median_s']:.0f} ms")
    seeds = 2 if a.quick else 5
    print(f"plan_batch: {len(clouds)} objects × {seeds} seeds")
    batch = bench_batch(clouds, seeds, cfg)
    print(f"  warm {batch['warm_median_s']:.2f} s for {batch['problems']} plans ({batch['plans_per_s']:.1f} plans/s)")
    print("GA comparison (10 generations, population 50)")
    cmp_ = ga_comparison(clouds, seeds, cfg, 10)
    print("stall rule")
    stall = stall_study(clouds, seeds, cfg)
    io.write_json(a.out, {
        "benchmark": "bench_plan", "git_commit": git_commit(), "machine": machine_info(),
        "config": {"n_points": 1024, "population": 50, "objects": list(names), "seeds": seeds, "quick": a.quick,
                   "devices": len(jax.devices()), "load_avg_1min": os.getloadavg()[0]},
        "targets": {"warm_plan_s": 0.1, "compile_s": 30, "batch_55_warm_s": 3.0},
        "latency": lat, "batch": batch, "ga_comparison": cmp_, "stall_rule": stall,
    })
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        for alg, r in cmp_.items():
            ax.plot(r["evaluations"], r["mean_best_fitness"], "-o", ms=3, label=alg)
        ax.set_xlabel("fitness evaluations")
        ax.set_ylabel("mean best fo2 over the object set")
        ax.grid(alpha=0.3)
        ax.legend()
        png = pathlib.Path(a.out).with_suffix(".png")
        fig.savefig(png, dpi=110, bbox_inches="tight")
        print(f"wrote {png}")
    except Exception as e:  # noqa: BLE001 - the JSON is the result; the plot is a courtesy
        print(f"plot skipped: {e}")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
