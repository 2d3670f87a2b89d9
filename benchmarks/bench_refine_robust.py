"""GA vs GA + surrogate refinement at equal wall time, and nominal vs robust plans (model-based).

Objects: ``scoopjax.data.objects`` clouds from ``scene.sample_cloud`` (full surface, rest pose). For each
object and seed: the paper GA (population 50), the GA followed by ``refine`` (k starts, Adam
steps), and a GA with a larger population whose run time matches GA + refine (population chosen
from a calibration on the first object). Then nominal (fo2) vs robust (fo2_robust, K scenarios)
plans, both scored on held-out perturbation scenarios. Compile time (first call) is reported
apart; run times are medians of repeated calls after the warm-up.

Run: ``PYTHONPATH=. python benchmarks/bench_refine_robust.py`` → ``results/bench_refine_robust.json``.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time

import jax
import numpy as np

import scoopjax
from scoopjax.data import synthetic as scene
from scoopjax.planning import refine, robust

N_POINTS = int(os.environ.get("BENCH_N_POINTS", 256))
SEEDS = int(os.environ.get("BENCH_SEEDS", 3))
OBJECTS = os.environ.get("BENCH_OBJECTS", "banana,apple,metal_mug,metal_bowl,gelatin_box,chips_can").split(",")
K_ROBUST = int(os.environ.get("BENCH_K", 8))
REPEATS = 3
STEPS, K_START = 40, 5
OUT = os.path.join(os.path.dirname(__file__), "results", "bench_refine_robust.json")


def timed(fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    jax.block_until_ready(out)
    return out, time.perf_counter() - t0


def median_time(fn, *a, **kw):
    return statistics.median(timed(fn, *a, **kw)[1] for _ in range(REPEATS))


def main() -> None:
    cfg = scoopjax.ModelConfig(n_points=N_POINTS)
    normal = [0.0, 0.0, 1.0]
    clouds = {name: scene.sample_cloud(jax.random.key(7), name, 2 * N_POINTS) for name in OBJECTS}
    ga = scoopjax.SearchConfig()

    # Compile times and calibration on the first object.
    c0 = clouds[OBJECTS[0]]
    p0, t_c_ga = timed(scoopjax.plan, c0, normal, config=cfg, search=ga)
    (_, _), t_c_ref = timed(refine.refine, jax.random.key(1), p0, c0, normal, steps=STEPS, k=K_START, config=cfg)
    t_ga = median_time(scoopjax.plan, c0, normal, config=cfg, search=ga)
    t_ref = median_time(refine.refine, jax.random.key(1), p0, c0, normal, steps=STEPS, k=K_START, config=cfg)
    ratio = (t_ga + t_ref) / t_ga
    pop_eq = int(max(50, round(50 * ratio / 10) * 10))
    ga_eq = scoopjax.SearchConfig(population_size=pop_eq)
    _, t_c_eq = timed(scoopjax.plan, c0, normal, config=cfg, search=ga_eq)
    t_eq = median_time(scoopjax.plan, c0, normal, config=cfg, search=ga_eq)

    rows = []
    for name, c in clouds.items():
        for s in range(SEEDS):
            key = jax.random.key(100 + s)
            p, tg = timed(scoopjax.plan, c, normal, key=key, config=cfg, search=ga)
            (pr, rr), tr = timed(refine.refine, jax.random.fold_in(key, 1), p, c, normal, steps=STEPS, k=K_START, config=cfg)
            pe, te = timed(scoopjax.plan, c, normal, key=key, config=cfg, search=ga_eq)
            rows.append({
                "object": name, "seed": s,
                "ga": float(p.fitness), "ga_refine": float(pr.fitness), "ga_equal_time": float(pe.fitness),
                "refine_improved": bool(rr.improved),
                "time_ga_s": tg, "time_refine_s": tr, "time_ga_equal_s": te,
                "ga_gii": float(p.gii), "ga_refine_gii": float(pr.gii),
                "ga_area": float(p.area_ratio), "ga_refine_area": float(pr.area_ratio),
            })
            print(rows[-1], flush=True)

    rob_cfg = robust.RobustConfig(n_samples=K_ROBUST)
    rob_rows = []
    for name, c in clouds.items():
        out = {}
        for obj in ("fo2", "fo2_robust"):
            rp, t = timed(robust.robust_plan, c, normal, key=jax.random.key(3), objective=obj, robust=rob_cfg, config=cfg)
            h = rp.stats_heldout
            out[obj] = {"nominal": float(h.nominal), "mean": float(h.mean), "quantile_10": float(h.quantile),
                        "std": float(h.std), "success": float(h.success), "time_s": t}
        rob_rows.append({"object": name, **out})
        print(rob_rows[-1], flush=True)

    f = lambda k: np.array([r[k] for r in rows])
    gain_ref = f("ga_refine") - f("ga")
    gain_eq = f("ga_equal_time") - f("ga")
    summary = {
        "mean_fitness": {"ga": f("ga").mean(), "ga_refine": f("ga_refine").mean(), "ga_equal_time": f("ga_equal_time").mean()},
        "mean_gain_refine_over_ga": gain_ref.mean(),
        "mean_gain_equal_time_ga_over_ga": gain_eq.mean(),
        "refine_beats_equal_time_ga": int((f("ga_refine") > f("ga_equal_time")).sum()),
        "equal_time_ga_beats_refine": int((f("ga_refine") < f("ga_equal_time")).sum()),
        "runs": len(rows),
        "refine_improved_runs": int(sum(r["refine_improved"] for r in rows)),
        "robust_heldout_mean": {k: float(np.mean([r[k]["mean"] for r in rob_rows])) for k in ("fo2", "fo2_robust")},
        "robust_heldout_q10": {k: float(np.mean([r[k]["quantile_10"] for r in rob_rows])) for k in ("fo2", "fo2_robust")},
        "robust_heldout_success": {k: float(np.mean([r[k]["success"] for r in rob_rows])) for k in ("fo2", "fo2_robust")},
        "nominal_fitness": {k: float(np.mean([r[k]["nominal"] for r in rob_rows])) for k in ("fo2", "fo2_robust")},
    }
    summary = json.loads(json.dumps(summary, default=float))
    try:
        commit = subprocess.check_output(["git", "rev-parse", "HEAD"], text=True).strip()
    except Exception:  # noqa: BLE001
        commit = "unknown"
    import evosax
    import optax  # noqa: E401

    res = {
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count(),
                    "device": str(jax.devices()[0].device_kind), "note": "2 cores shared with other jobs"},
        "versions": {"python": sys.version.split()[0], "jax": jax.__version__, "optax": optax.__version__,
                     "evosax": getattr(evosax, "__version__", "?"), "numpy": np.__version__, "scoopjax": scoopjax.__version__},
        "git_commit": commit,
        "config": {"n_points": N_POINTS, "seeds": SEEDS, "objects": OBJECTS, "refine_steps": STEPS, "refine_k": K_START,
                   "ga_population": 50, "equal_time_population": pop_eq, "robust_K": K_ROBUST,
                   "perturbation": "Perturbation.default(): 5 mm, 5 deg, 1 mm noise, 10% dropout, 30% cuts at 0.3 r, 2 deg tilt"},
        "compile_s": {"plan": t_c_ga, "refine": t_c_ref, "plan_equal_time": t_c_eq},
        "calibration_run_s": {"ga": t_ga, "refine": t_ref, "ga_equal_time": t_eq},
        "summary": summary,
        "refine_rows": rows,
        "robust_rows": rob_rows,
        "sim": "not run (time); simulated success of nominal vs robust plans is future work",
    }
    with open(OUT, "w") as fh:
        json.dump(res, fh, indent=1)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
