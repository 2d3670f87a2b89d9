"""Segmentation time per 640 × 480 image: real RGB-D captures (target ≤ 0.5 s on 2 cores, issue 27)
and Kinect-like renders.

Run: python benchmarks/bench_segment.py  → benchmarks/results/bench_segment.json
Real: the 640 × 480 captures of tests/data/real with the defaults (noise measured, the image
segmented at 320 × 240 and carried back), against the same at full resolution
(``max_pixels`` above 640 × 480), the two variants interleaved capture by capture in one process;
loading the depth image and back-projecting it is timed apart. Synthetic: each scene is rendered
once (σ = 2 mm at 1 m, 5 % outliers); segmentation is timed after one warm-up call, median of
REPEATS runs; rendering time is reported separately. The load average before and after is
recorded (the machine is shared).
"""

from __future__ import annotations

import json
import os
import pathlib
import platform
import statistics
import subprocess
import time

import jax
import numpy as np
import scipy
import trimesh

from scoopjax.data import synthetic as scene
from scoopjax.perception import segment

REPEATS = 7
REAL_REPEATS = 3
REAL = pathlib.Path(__file__).parent.parent / "tests" / "data" / "real"
CASES = [("table", "metal_mug"), ("wall", "apple"), ("object", "candy_tube"), ("box", "gelatin_box")]
MAKERS = {"table": scene.table_scene, "wall": scene.wall_scene, "object": scene.object_scene, "box": scene.box_scene}


def _git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], text=True,
                                       cwd=pathlib.Path(__file__).parent).strip()
    except Exception:  # not a checkout
        return "unknown"


def real_rows() -> list[dict]:
    """Default vs full-resolution segmentation of each 640 × 480 real capture, interleaved."""
    from scoopjax.perception import sensors
    from scoopjax.workflows import pipeline

    rows = []
    full = segment.SegmentConfig(max_pixels=10**9)
    for d in sorted(p for p in REAL.iterdir() if (p / "intrinsics.json").exists()):
        t0 = time.perf_counter()
        cap = sensors.load_capture(d / "depth.png", d / "intrinsics.json")
        t_load = time.perf_counter() - t0
        if cap.shape != (480, 640):
            continue
        pipeline.segment_capture(cap)  # warm-up
        times = {"default": [], "full_resolution": []}
        cpu = {"default": [], "full_resolution": []}
        for _ in range(REAL_REPEATS):
            for name, cfg in (("default", None), ("full_resolution", full)):
                t0, c0 = time.perf_counter(), time.process_time()
                seg = pipeline.segment_capture(cap, config=cfg)
                times[name].append(time.perf_counter() - t0)
                cpu[name].append(time.process_time() - c0)
        split = json.loads((d / "reference.json").read_text())["split"]
        rows.append({"capture": d.name, "split": split, "load_s": t_load, "sigma_1m_mm": seg.sigma_1m * 1e3,
                     **{f"{k}_median_s": statistics.median(v) for k, v in times.items()},
                     **{f"{k}_max_s": max(v) for k, v in times.items()},
                     **{f"{k}_cpu_median_s": statistics.median(v) for k, v in cpu.items()}})
        print(f"{d.name:26s} default {rows[-1]['default_median_s']:.3f} s (CPU {rows[-1]['default_cpu_median_s']:.3f} s), "
              f"full resolution {rows[-1]['full_resolution_median_s']:.3f} s (CPU "
              f"{rows[-1]['full_resolution_cpu_median_s']:.3f} s), medians of {REAL_REPEATS}; load {t_load:.3f} s")
    return rows


def main() -> dict:
    noise = scene.DepthNoise(sigma_1m=0.002, outlier_fraction=0.05)
    load_before = os.getloadavg()  # the CI machine is a shared 2-core VM: record how busy it was
    real = real_rows()
    rows = []
    for kind, name in CASES:
        spec = MAKERS[kind](name)
        t0 = time.perf_counter()
        cloud = scene.render(jax.random.key(0), spec, spec.camera(640, 480), noise)
        t_render = time.perf_counter() - t0
        seg = segment.segment_scene(cloud, key=0)  # warm-up
        times = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            seg = segment.segment_scene(cloud, key=0)
            times.append(time.perf_counter() - t0)
        recall, precision = segment.object_metrics(seg, cloud.labels, cloud.outlier)
        rows.append({"scene": kind, "object": name, "valid_points": int(np.isfinite(cloud.depth).sum()),
                     "segment_median_s": statistics.median(times), "segment_min_s": min(times),
                     "segment_max_s": max(times), "render_s": t_render, "recall": recall,
                     "precision": precision, "n_planes": len(seg.planes), "n_candidates": len(seg.candidates)})
        print(f"{kind:6s} {name:12s} segment {rows[-1]['segment_median_s']:.3f} s (median of {REPEATS}), "
              f"render {t_render:.3f} s, recall {recall:.3f}, precision {precision:.3f}")
    out = {
        "benchmark": "segment 640x480", "target_s": 0.5, "repeats": REPEATS, "real_repeats": REAL_REPEATS,
        "warmup_excluded": True,
        "real_median_of_medians_s": {k: statistics.median(r[f"{k}_median_s"] for r in real)
                                     for k in ("default", "full_resolution")} if real else {},
        "real_cpu_median_of_medians_s": {k: statistics.median(r[f"{k}_cpu_median_s"] for r in real)
                                         for k in ("default", "full_resolution")} if real else {},
        "note": "wall time on a shared 2-core VM; CPU time (process_time: the benchmark's own core-seconds) "
                "is what a quiet core would take, the load averages say how busy the VM was",
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "jax_devices": [d.device_kind for d in jax.devices()],
                    "load_average_1_5_15min_before": [round(x, 2) for x in load_before],
                    "load_average_1_5_15min_after": [round(x, 2) for x in os.getloadavg()]},
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "trimesh": trimesh.__version__,
                     "jax": jax.__version__},
        "git_commit": _git_commit(), "noise": {"sigma_1m": noise.sigma_1m, "outlier_fraction": noise.outlier_fraction},
        "real": real, "results": rows,
    }
    from scoopjax import io

    path = pathlib.Path(__file__).parent / "results" / "bench_segment.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    io.write_json(path, out)
    return out


if __name__ == "__main__":
    main()
