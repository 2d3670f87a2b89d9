"""Rollouts per second of the simulated scoop grasp, per backend and batch size.

Full rollouts (the whole closed-loop execution: approach, slide, flex, cage, lift, transport, hold;
a rollout whose object was not lifted stops at the end of the lift, its failure decided)
of a 60 × 60 × 40 mm, 100 g box with random plans. Warm-up excluded, median of ``--repeats`` runs,
MJX compile time reported apart. Writes ``benchmarks/results/bench_sim.json``.

    python benchmarks/bench_sim.py [--backends mujoco mjx] [--batches 1 16 50] [--dt 0.002 0.004]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np


def _git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, text=True).strip()
    except Exception:  # noqa: BLE001 - not a checkout
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", nargs="+", default=["mujoco", "mjx"])
    ap.add_argument("--batches", nargs="+", type=int, default=[1, 16, 50])
    ap.add_argument("--dt", nargs="+", type=float, default=[0.002, 0.004])
    ap.add_argument("--mjx-dt", nargs="+", type=float, default=[0.004])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--mjx-repeats", type=int, default=1)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_sim.json"))
    ap.add_argument("--keep-other-backends", action="store_true",
                    help="keep the rows of backends not run now from the existing --out file (marked with their commit)")
    args = ap.parse_args()

    import jax
    import mujoco

    from scoopjax.sim import ControllerConfig, PhysicsConfig, SimScene, box_plan, simulate_batch

    scene = SimScene.box((0.06, 0.06, 0.04), mass=0.1)
    rng = np.random.default_rng(0)
    plans = [box_plan(scene, d=rng.uniform(0, 0.05), gamma=rng.uniform(-3, 3), alpha=rng.uniform(-0.3, 0.3),
                      theta=(rng.uniform(-1.5, 0), rng.uniform(0, 1.5))) for _ in range(max(args.batches))]
    cfg = ControllerConfig()
    rows = []
    for backend in args.backends:
        for dt in (args.dt if backend == "mujoco" else args.mjx_dt):
            mc = PhysicsConfig(timestep=dt)
            for B in args.batches:
                t0 = time.perf_counter()
                res = simulate_batch(plans[:B], scene, backend=backend, physics=mc)  # warm-up / compile
                first = time.perf_counter() - t0
                compile_s = res[0].timings["compile_s"]
                reps = args.repeats if backend == "mujoco" else args.mjx_repeats
                walls, runs = [], []
                load0 = os.getloadavg()[0]
                for _ in range(reps):
                    t0 = time.perf_counter()
                    res = simulate_batch(plans[:B], scene, backend=backend, physics=mc)
                    walls.append(time.perf_counter() - t0)
                    runs.append(res[0].timings["run_s"])
                wall = statistics.median(walls)
                row = {
                    "backend": backend, "dt": dt, "batch": B, "nstep_mean": float(np.mean([r.steps for r in res])),
                    "sim_time_s_mean": float(np.mean([r.steps for r in res])) * dt, "compile_s": compile_s, "first_call_s": first,
                    "run_s_median": statistics.median(runs), "wall_s_median": wall,
                    "rollouts_per_s": B / wall, "rollouts_per_s_run_only": B / statistics.median(runs),
                    "rollouts_per_s_best": B / min(walls), "repeats": reps,
                    "load_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)],
                    "successes": int(sum(r.success for r in res)),
                }
                rows.append(row)
                print(json.dumps(row))
    if args.keep_other_backends and Path(args.out).exists():
        old = json.loads(Path(args.out).read_text())
        kept = [dict(r, measured_at_commit=r.get("measured_at_commit", old.get("git_commit")))
                for r in old.get("results", []) if r["backend"] not in args.backends]
        rows = rows + kept
    out = {
        "benchmark": "bench_sim",
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
                    "jax_devices": [str(d) for d in jax.devices()]},
        "versions": {"python": platform.python_version(), "jax": jax.__version__, "mujoco": mujoco.__version__,
                     "mujoco_mjx": _mjx_version(), "numpy": np.__version__},
        "git_commit": _git_commit(),
        "note": ("2-core machine shared with other jobs; rates may be lowered by their load (see each row's "
                 "load_1min_before_after: 1-minute load average, which includes this benchmark's own 2 threads). "
                 "rollouts_per_s = batch / median wall time of the full simulate_batch call; _best uses the fastest repeat"),
        "config": {"scene": "box 60x60x40 mm, 100 g", "plans": "random x (seed 0)", "threads": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
                   "controller": cfg.__dict__ | {"transport": list(cfg.transport)}},
        "results": rows,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


def _mjx_version() -> str:
    from importlib.metadata import version

    try:
        return version("mujoco-mjx")
    except Exception:  # noqa: BLE001
        return "unknown"


if __name__ == "__main__":
    main()
