"""Segmentation time of a 640 × 480 Kinect-like scene (target ≤ 1 s on a 2-core CPU).

Run: python benchmarks/bench_segment.py  → benchmarks/results/bench_segment.json
Each scene is rendered once (σ = 2 mm at 1 m, 5 % outliers); segmentation is timed after one
warm-up call, median of REPEATS runs; rendering time is reported separately.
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
CASES = [("table", "metal_mug"), ("wall", "apple"), ("object", "candy_tube"), ("box", "gelatin_box")]
MAKERS = {"table": scene.table_scene, "wall": scene.wall_scene, "object": scene.object_scene, "box": scene.box_scene}


def _git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], text=True,
                                       cwd=pathlib.Path(__file__).parent).strip()
    except Exception:  # not a checkout
        return "unknown"


def main() -> dict:
    noise = scene.DepthNoise(sigma_1m=0.002, outlier_fraction=0.05)
    load_before = os.getloadavg()  # the CI machine is a shared 2-core VM: record how busy it was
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
        "benchmark": "segment 640x480", "target_s": 1.0, "repeats": REPEATS, "warmup_excluded": True,
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "jax_devices": [d.device_kind for d in jax.devices()],
                    "load_average_1_5_15min_before": [round(x, 2) for x in load_before],
                    "load_average_1_5_15min_after": [round(x, 2) for x in os.getloadavg()]},
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "trimesh": trimesh.__version__,
                     "jax": jax.__version__},
        "git_commit": _git_commit(), "noise": {"sigma_1m": noise.sigma_1m, "outlier_fraction": noise.outlier_fraction},
        "results": rows,
    }
    path = pathlib.Path(__file__).parent / "results" / "bench_segment.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
