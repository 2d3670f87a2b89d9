"""Fitness evaluations per second: the vmapped JAX model vs the slow NumPy reference.

Batches of 50 decision vectors (the GA's population) at N = 1024 points, on the same inputs for
both. Writes ``benchmarks/results/bench_fitness.json`` with machine info, versions, config and
git commit; compile time is reported apart from run time (median of ≥ 5 warm runs).

    python benchmarks/bench_fitness.py [--reps 20] [--ref-evals 20] [--devices N]

The batch is split over ``--devices`` JAX CPU devices (default: one per core, see
``scoopjax.parallel``); each row also reports the same batch on one device.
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

import jax.numpy as jnp
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "benchmarks"), str(ROOT / "tests")]

import _experiments as ex  # noqa: E402
import reference as ref  # noqa: E402
from conftest import box_cloud, cylinder_cloud, sphere_cloud  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax import cloud as cl, io, objective as ob, parallel  # noqa: E402


def _population(seed: int, P: int = 50) -> np.ndarray:
    b = scoopjax.Bounds.default()
    return np.random.default_rng(seed).uniform(np.asarray(b.lower), np.asarray(b.upper), (P, 5)).astype(np.float32)


def bench_jax(pts: np.ndarray, config: scoopjax.ModelConfig, reps: int, split: bool = True) -> dict:
    hand = scoopjax.HandParams()
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=config.n_points)
    fp = ob.footprint(oc.points_plane, oc.mask, config)
    batch = jax.vmap(
        lambda x: ob.evaluate_one(x, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, hand, config).fitness
    )
    fit = jax.jit(parallel.split_leading(batch, 50) if split else batch)

    X = jnp.asarray(_population(0))
    t0 = time.perf_counter()
    fit.lower(X).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(fit(X))  # warm-up
    times = []
    for i in range(reps):
        Xi = jnp.asarray(_population(i + 1))
        t = time.perf_counter()
        jax.block_until_ready(fit(Xi))
        times.append(time.perf_counter() - t)
    med = float(np.median(times))
    return {"compile_s": compile_s, "batch_median_s": med, "evals_per_s": 50 / med, "reps": reps,
            "devices": parallel.device_count() if split else 1}


def bench_reference(pts: np.ndarray, n_evals: int) -> dict:
    dims = ref.Dims()
    pc = ref.to_plane_frame(pts, [0.0, 0.0, 1.0])
    fp = ref.footprint(pc.points)
    X = _population(1)[:n_evals]
    t = time.perf_counter()
    for x in X:
        ref.evaluate(x, pc, fp, dims)
    dt = time.perf_counter() - t
    return {"evals": n_evals, "total_s": dt, "evals_per_s": n_evals / dt}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--ref-evals", type=int, default=20)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_fitness.json"))
    ap.add_argument("--devices", type=int, default=os.cpu_count(), help="JAX CPU devices (set before JAX starts)")
    a = ap.parse_args(argv)
    N = 1024
    shapes = {"sphere": sphere_cloud(N), "box": box_cloud(N), "cylinder": cylinder_cloud(N)}
    results = {}
    for name, pts in shapes.items():
        row = {}
        for label, cfg in {
            "exact": scoopjax.ModelConfig(n_points=N),
            "slab_256": scoopjax.ModelConfig(n_points=N, finger_points=256),
        }.items():
            row[f"jax_{label}"] = bench_jax(pts, cfg, a.reps)
        row["jax_exact_one_device"] = bench_jax(pts, scoopjax.ModelConfig(n_points=N), a.reps, split=False)
        row["numpy_reference"] = bench_reference(pts, a.ref_evals)
        row["speedup_exact_vs_reference"] = row["jax_exact"]["evals_per_s"] / row["numpy_reference"]["evals_per_s"]
        results[name] = row
        print(f"{name:9s} JAX exact {row['jax_exact']['evals_per_s']:8.0f}/s on {parallel.device_count()} devices "
              f"({row['jax_exact_one_device']['evals_per_s']:.0f}/s on one)  slab-256 "
              f"{row['jax_slab_256']['evals_per_s']:8.0f}/s  NumPy ref {row['numpy_reference']['evals_per_s']:6.1f}/s  "
              f"speed-up {row['speedup_exact_vs_reference']:.0f}x  (compile {row['jax_exact']['compile_s']:.1f} s)")
    io.write_json(a.out, {
        "benchmark": "bench_fitness", "git_commit": ex.git_commit(), "machine": ex.machine_info(),
        "config": {"n_points": N, "batch": 50, "closing_step_rad": 0.05, "reps": a.reps, "ref_evals": a.ref_evals,
                   "devices": parallel.device_count(), "load_avg_1min": os.getloadavg()[0]},
        "targets": {"evals_per_s": 10_000, "speedup_vs_reference": 100},
        "results": results,
    })
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
