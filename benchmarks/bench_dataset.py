"""Dataset throughput: labelled grasps per second against workers, perception, and engine.

For the built-in objects (first rest pose, the four scene kinds, one seed; the first ``--units``
units) it makes the same dataset with

* the embedded engine on 1 and 2 local worker processes, with rendering + segmentation
  (``perception="segment"``) and without (``perception="none"``);
* a local Ray cluster (``ray.init(num_cpus=2)`` on 127.0.0.1) with 2 task slots, ``perception="none"``,

all in one run, after a warm-up that compiles the planner into a shared JAX compilation cache (its
time is reported as ``compile_s``); the timed runs load the compiled program from that cache, so
their wall time holds process start, imports and the cache load but no compilation. A "labelled
grasp" is one dataset row (a unit planned, and executed in C MuJoCo when a grasp was found).
Each run records its wall time, rate, the per-stage medians from the rows, the largest worker RSS
and the load average before and after (the machine is shared). ``grasps_per_s`` is rows over the
whole wall time (process start, imports and the planner's trace included: ~10 s a worker on a
quiet 2-core machine, far more under load); ``steady_grasps_per_s`` counts only the rows finished
after every worker finished its first shard; the ratios in ``summary`` compare steady rates.

Usage: ``python benchmarks/bench_dataset.py [--units 32] [--quick]`` → ``benchmarks/results/bench_dataset.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import statistics
import tempfile
import time

from scoopjax.model.config import ModelConfig
from scoopjax.planning.search import SearchConfig
from scoopjax.workflows import dataset
from scoopjax.workflows.records import RESULTS, dirty_files, git_commit, machine_info

STAGES = ("render_s", "segment_s", "plan_s", "sim_s", "total_s")


def _one(name: str, out: pathlib.Path, cache: pathlib.Path, cfg, units: int, **kw) -> dict:
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    m = dataset.run("builtin", out, cfg=cfg, max_poses=1, max_units=units, shard_size=2, progress=False,
                    cache_dir=cache, **kw)
    wall = time.perf_counter() - t0
    rows = dataset.read_dataset(out).to_pylist()
    status = {}
    for r in rows:
        status[r["status"]] = status.get(r["status"], 0) + 1
    # Steady state: once every worker has finished its first shard (process start, imports, the
    # planner's trace and the cache load are behind it), the rows finished per second until the end.
    sh = list(m["shards"].values())
    first = {}
    for x in sorted(sh, key=lambda x: x["finished_unix"]):
        first.setdefault(x["pid"], x["finished_unix"])
    t_ready, t_end = max(first.values()), max(x["finished_unix"] for x in sh)
    after = sum(x["rows"] for x in sh if x["finished_unix"] > t_ready)
    steady = after / (t_end - t_ready) if t_end > t_ready and after else None
    res = {
        "name": name, "units": len(rows), "wall_s": round(wall, 2), "grasps_per_s": round(len(rows) / wall, 3),
        "steady_grasps_per_s": None if steady is None else round(steady, 3), "steady_rows": after,
        "processes": len(first),
        "engine": m["engine"], "perception": cfg.perception, "status": status,
        "sim_success": sum(1 for r in rows if r["sim_success"]), "executed": sum(1 for r in rows if r["sim_executed"]),
        "stage_median_s": {k: round(statistics.median(r[k] for r in rows), 4) for k in STAGES},
        "stage_sum_s": {k: round(sum(r[k] for r in rows), 2) for k in STAGES},
        "max_worker_rss_mib": max(s["worker_rss_mib"] for s in m["shards"].values()),
        "loadavg_before": list(load0), "loadavg_after": list(os.getloadavg()),
    }
    print(json.dumps(res), flush=True)
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--units", type=int, default=32, help="units per run (built-in objects × 4 scene kinds)")
    ap.add_argument("--quick", action="store_true", help="8 units and a tiny GA (a smoke run)")
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--out", default=str(RESULTS / "bench_dataset.json"))
    a = ap.parse_args(argv)
    units = 8 if a.quick else a.units
    base = dataset.JobConfig()
    if a.quick:
        base = dataclasses.replace(base, model=ModelConfig(n_points=64),
                                   search=SearchConfig(population_size=16, max_generations=3, min_generations=2))
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_dataset_") as tmp:
        tmp = pathlib.Path(tmp)
        cache = tmp / "jax_cache"
        t0 = time.perf_counter()  # warm-up: one worker compiles into the shared cache (one unit)
        dataset.run("builtin", tmp / "warm", cfg=dataclasses.replace(base, perception="none"), max_poses=1,
                    max_units=1, workers=1, progress=False, cache_dir=cache)
        compile_s = time.perf_counter() - t0
        print(f"warm-up (compile into the cache, one unit): {compile_s:.1f} s", flush=True)
        for perception in ("segment", "none"):
            cfg = dataclasses.replace(base, perception=perception)
            for w in (1, 2):
                runs.append(_one(f"{perception}, {w} worker(s)", tmp / f"{perception}_{w}", cache, cfg, units,
                                 workers=w))
        if not a.no_ray:
            import ray

            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            t0 = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
            ray_start = time.perf_counter() - t0
            try:
                r = _one("none, ray local (2 CPUs)", tmp / "ray", cache, dataclasses.replace(base, perception="none"),
                         units, ray="auto")
                r["ray_init_s"] = round(ray_start, 2)
                runs.append(r)
            finally:
                ray.shutdown()
    by = {r["name"]: r for r in runs}

    def ratio(a_, b_, key="steady_grasps_per_s"):
        if a_ not in by or b_ not in by or not by[a_][key] or not by[b_][key]:
            return None
        return round(by[a_][key] / by[b_][key], 3)

    summary = {
        "speedup_2_vs_1_segment": ratio("segment, 2 worker(s)", "segment, 1 worker(s)"),
        "speedup_2_vs_1_none": ratio("none, 2 worker(s)", "none, 1 worker(s)"),
        "ray_vs_embedded_none": ratio("none, ray local (2 CPUs)", "none, 2 worker(s)"),
        "targets": {"segment_2_workers_per_s": 3.0, "none_2_workers_per_s": 15.0, "speedup": 1.7,
                    "ray_within": 0.15, "worker_rss_mib": 2048},
    }
    doc = {"benchmark": "bench_dataset", "git_commit": git_commit(), "dirty_files": dirty_files(),
           "machine": machine_info(), "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "config": {"units": units, "job": dataclasses.asdict(base), "shard_size": 2, "max_poses": 1},
           "compile_s": round(compile_s, 2), "runs": runs, "summary": summary}
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
