"""Fitness evaluations per second: the vmapped JAX model vs the slow NumPy reference.

Batches of 50 decision vectors (the GA's population) at N = 1024 points, on the same inputs for
both: random populations over the default bounds, and "converged" ones around a plan's x (what
late generations look like). ``jax_public`` is what a user runs: ``scoopjax.evaluate(X, problem)``
on a ``scoopjax.Problem`` prepared once (host checks of X, the world-frame contacts and poses
included), timed interleaved with ``jax_exact`` (the GA-internal fitness call) as an in-process
A/B. The other JAX rows run ``objective.evaluate_batch``, as the planner does;
``jax_plain_vmap`` is the plain vmap of ``evaluate_one`` over every point and raster cell. Writes
``benchmarks/results/bench_fitness.json`` with machine info, versions, config and git commit; compile time is reported apart from run time (median of ≥ 5 warm runs).

    python benchmarks/bench_fitness.py [--reps 20] [--ref-evals 20] [--devices N] [--public-only]

The batch is split over ``--devices`` JAX CPU devices (default: one per core, see
``scoopjax.planning.parallel``); each row also reports the same batch on one device.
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

import reference as ref  # noqa: E402
from conftest import box_cloud, cylinder_cloud, sphere_cloud  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax import io  # noqa: E402
from scoopjax.model import cloud as cl  # noqa: E402
from scoopjax.model import contact
from scoopjax.model import objective as ob
from scoopjax.planning import parallel  # noqa: E402
from scoopjax.workflows.records import git_commit, machine_info  # noqa: E402


def _population(seed: int, P: int = 50) -> np.ndarray:
    b = scoopjax.Bounds.default()
    return np.random.default_rng(seed).uniform(np.asarray(b.lower), np.asarray(b.upper), (P, 5)).astype(np.float32)


def _converged(center: np.ndarray, seed: int, P: int = 50, spread: float = 0.05) -> np.ndarray:
    """A late-generation population: the plan's x plus noise of ``spread`` × the bounds' span."""
    b = scoopjax.Bounds.default()
    lo, hi = np.asarray(b.lower), np.asarray(b.upper)
    X = center + spread * (hi - lo) * np.random.default_rng(seed).normal(size=(P, 5))
    return np.clip(X, lo, hi).astype(np.float32)


def bench_jax(pts: np.ndarray, config: scoopjax.ModelConfig, reps: int, split: bool = True, mode: str = "batch",
              center: np.ndarray | None = None) -> dict:
    """Batches of 50 through ``evaluate_batch`` (``mode="batch"``, what the planner runs) or the plain
    vmap of ``evaluate_one`` (``"plain"``: every point and raster cell); random populations over the
    default bounds, or populations around ``center`` (a plan's x) when given."""
    hand = scoopjax.HandParams()
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=config.n_points)
    fp = ob.footprint(oc.points_plane, oc.mask, config)
    args = (oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, hand, config)
    if mode == "batch":
        batch = lambda X: ob.evaluate_batch(X, *args).fitness
    else:
        batch = jax.vmap(lambda x: ob.evaluate_one(x, *args).fitness)
    fit = jax.jit(parallel.split_leading(batch, 50) if split else batch)
    pop = (lambda i: _population(i)) if center is None else (lambda i: _converged(center, i))

    X = jnp.asarray(pop(0))
    t0 = time.perf_counter()
    fit.lower(X).compile()
    compile_s = time.perf_counter() - t0
    for _ in range(5):  # warm-up
        jax.block_until_ready(fit(X))
    times = []
    for i in range(reps):
        Xi = jnp.asarray(pop(i + 1))
        t = time.perf_counter()
        jax.block_until_ready(fit(Xi))
        times.append(time.perf_counter() - t)
    med = float(np.median(times))
    need = jax.jit(jax.vmap(lambda x: contact.slab_count(x, oc.points_plane, oc.mask, hand)))
    slab_max = [int(jnp.max(need(jnp.asarray(pop(i + 1))))) for i in range(reps)]
    return {"compile_s": compile_s, "batch_median_s": med, "batch_min_s": float(np.min(times)),
            "evals_per_s": 50 / med, "reps": reps, "devices": parallel.device_count() if split else 1,
            "mode": mode, "population": "random" if center is None else "converged",
            "largest_slab_per_batch_median": float(np.median(slab_max)), "covered_cells": int(fp.n_covered),
            "raster_cells": int(fp.occupancy.size)}


def bench_public(pts: np.ndarray, config: scoopjax.ModelConfig, reps: int) -> dict:
    """``scoopjax.evaluate(X, problem)`` on a prepared Problem, interleaved with the GA-internal
    fitness call on the same X (an in-process A/B under the same machine load)."""
    problem = scoopjax.Problem.build(pts, [0.0, 0.0, 1.0], config=config)
    hand = scoopjax.HandParams()
    oc = problem.cloud
    args = (oc.points_plane, oc.mask, oc.center_plane, oc.radius, problem.footprint, hand, config)
    internal = jax.jit(parallel.split_leading(lambda X: ob.evaluate_batch(X, *args).fitness, 50))
    X = _population(0)
    t0 = time.perf_counter()
    jax.block_until_ready(scoopjax.evaluate(X, problem))
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(internal(jnp.asarray(X)))
    for _ in range(5):  # warm-up
        jax.block_until_ready(scoopjax.evaluate(X, problem))
        jax.block_until_ready(internal(jnp.asarray(X)))
    t_pub, t_int = [], []
    for i in range(reps):
        Xi = _population(i + 1)
        t = time.perf_counter()
        jax.block_until_ready(scoopjax.evaluate(Xi, problem))
        t_pub.append(time.perf_counter() - t)
        t = time.perf_counter()
        jax.block_until_ready(internal(jnp.asarray(Xi)))
        t_int.append(time.perf_counter() - t)
    pub, intl = float(np.median(t_pub)), float(np.median(t_int))
    return {"compile_s": compile_s, "batch_median_s": pub, "batch_min_s": float(np.min(t_pub)),
            "evals_per_s": 50 / pub, "internal_batch_median_s": intl, "internal_evals_per_s": 50 / intl,
            "public_over_internal": pub / intl, "reps": reps, "devices": parallel.device_count(),
            "path": "scoopjax.evaluate(X, Problem.build(...))", "population": "random"}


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
    ap.add_argument("--public-only", action="store_true",
                    help="only the public-path A/B (jax_public), no reference or other rows")
    a = ap.parse_args(argv)
    N = 1024
    shapes = {"sphere": sphere_cloud(N), "box": box_cloud(N), "cylinder": cylinder_cloud(N)}
    results = {}
    cfg = scoopjax.ModelConfig(n_points=N)
    for name, pts in shapes.items():
        if a.public_only:
            row = {"jax_public": bench_public(pts, cfg, a.reps)}
            results[name] = row
            r = row["jax_public"]
            print(f"{name:9s} public evaluate(X, problem) {r['evals_per_s']:6.0f}/s, GA-internal "
                  f"{r['internal_evals_per_s']:6.0f}/s (ratio {r['public_over_internal']:.2f}) on "
                  f"{parallel.device_count()} devices, load {os.getloadavg()[0]:.1f}", flush=True)
            continue
        x_plan = np.asarray(scoopjax.plan(pts, [0.0, 0.0, 1.0], config=cfg, key=jax.random.key(0)).x)
        row = {
            "jax_public": bench_public(pts, cfg, a.reps),
            "jax_exact": bench_jax(pts, cfg, a.reps),
            "jax_exact_converged": bench_jax(pts, cfg, a.reps, center=x_plan),
            "jax_exact_one_device": bench_jax(pts, cfg, a.reps, split=False),
            "jax_plain_vmap": bench_jax(pts, cfg, a.reps, mode="plain"),
            "numpy_reference": bench_reference(pts, a.ref_evals),
        }
        row["speedup_exact_vs_reference"] = row["jax_exact"]["evals_per_s"] / row["numpy_reference"]["evals_per_s"]
        results[name] = row
        print(f"{name:9s} public {row['jax_public']['evals_per_s']:6.0f}/s, JAX {row['jax_exact']['evals_per_s']:6.0f}/s on {parallel.device_count()} devices "
              f"(converged population {row['jax_exact_converged']['evals_per_s']:.0f}/s, one device "
              f"{row['jax_exact_one_device']['evals_per_s']:.0f}/s, plain vmap "
              f"{row['jax_plain_vmap']['evals_per_s']:.0f}/s)  NumPy ref {row['numpy_reference']['evals_per_s']:5.1f}/s"
              f"  speed-up {row['speedup_exact_vs_reference']:.0f}x  (compile {row['jax_exact']['compile_s']:.1f} s)",
              flush=True)
    io.write_json(a.out, {
        "benchmark": "bench_fitness", "git_commit": git_commit(), "machine": machine_info(),
        "config": {"n_points": N, "batch": 50, "closing_step_rad": 0.05, "reps": a.reps, "ref_evals": a.ref_evals,
                   "devices": parallel.device_count(), "load_avg_1min": os.getloadavg()[0]},
        "load_avg_end": list(os.getloadavg()),
        "targets": {"evals_per_s": 10_000, "speedup_vs_reference": 100},
        "results": results,
    })
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
