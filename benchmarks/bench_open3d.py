"""Would Open3D do a perception step better than our code? Measured on the real captures (issue 27).

Issue 27 asked to use a well-kept library "where it does a step better than our code (e.g.
Open3D's depth→cloud and outlier removal), decided by measuring on real captures". This script
measures the three steps Open3D offers for our pipeline, on every capture of ``tests/data/real``
(tune and held-out alike: nothing here is tuned), each variant interleaved with ours capture by
capture in one process:

1. **depth → cloud**: ``sensors.load_capture`` (PNG read + NumPy back-projection) against
   ``open3d.io.read_image`` + ``PointCloud.create_from_depth_image``; the two clouds are compared
   point for point (max |Δ|, m).
2. **the table plane**: our whole segmentation (``pipeline.segment_capture``, defaults: noise
   measured on the capture, the image decimated to 320 × 240) against Open3D's RANSAC
   ``segment_plane`` run on the same decimated cloud, peeling off up to ``O3D_PLANES`` planes, with
   the plane nearest the reference chosen *by the oracle* (Open3D has no notion of which plane is
   the table: that choice is in Open3D's favour; the same oracle pick among our planes is reported
   beside it, which separates the fit from the labelling). Error = angle and offset to the hand-checked
   reference fit, as in ``tests/test_real_captures.py`` (targets 5° and 2 cm).
3. **objects**: our clusters against ``cluster_dbscan`` on the points off Open3D's planes (its
   tutorial settings scaled to the decimated cloud), scored on the reference boxes: pairs of
   different reference objects whose box centres fall in one cluster (*merged*, lower is better),
   and boxes whose centre pixel is in no cluster (*missed*). Statistical outlier removal
   (``remove_statistical_outlier``, 20 neighbours, 2 σ) is timed on the full cloud: the cost it
   would add (our segmentation has no separate step: flying pixels are cut from clusters by depth).

Run: ``pip install open3d`` (on Debian also ``apt-get install libusb-1.0-0``), then
``python benchmarks/bench_open3d.py`` → ``benchmarks/results/bench_open3d.json``. Open3D is not a
dependency of scoopjax: this script is the measurement behind that decision (``docs/perception.md``).
"""

from __future__ import annotations

import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

from scoopjax.io import write_json
from scoopjax.perception import sensors
from scoopjax.workflows import pipeline

REAL = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "real"
OUT = pathlib.Path(__file__).resolve().parent / "results" / "bench_open3d.json"
REPEATS = 3  # timing repeats per capture and variant (median)
O3D_PLANES = 4  # planes peeled off by segment_plane, each holding >= O3D_MIN_PLANE of the points
O3D_MIN_PLANE = 0.03
O3D_DIST = 0.01  # segment_plane's inlier distance (m): Open3D's tutorial value
O3D_ITERS = 1000  # segment_plane's RANSAC iterations: Open3D's tutorial value
DBSCAN_EPS = 0.02  # m: Open3D's tutorial eps at its 0.02 m spacing; the decimated clouds are 2-4 mm apart at 0.6-1 m
DBSCAN_MIN = 10


def _git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], text=True, cwd=REAL).strip()
    except Exception:  # not a checkout
        return "unknown"


def _median_time(fn, *args, repeats=REPEATS):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def _plane_error(n, d, ref) -> tuple[float, float]:
    """Angle (deg) and offset difference (m) of the plane n·p = d to the reference (the test's metric)."""
    n_ref, d_ref = np.asarray(ref["normal"], float), float(ref["offset"])
    n = np.asarray(n, float)
    s = float(np.linalg.norm(n))
    n, d = n / s, d / s
    c = float(n @ n_ref)
    angle = float(np.degrees(np.arccos(np.clip(abs(c), 0.0, 1.0))))
    return angle, float((d if c > 0 else -d) - d_ref)


def _box_scores(cluster_at, boxes) -> tuple[int, int]:
    """(merged pairs, missed boxes) from a function (u, v) -> cluster id or -1."""
    ids = {k: cluster_at(int((b[0] + b[2]) / 2), int((b[1] + b[3]) / 2)) for k, b in boxes.items()}
    names = sorted(ids)
    merged = sum(1 for i, a in enumerate(names) for b in names[i + 1:] if ids[a] >= 0 and ids[a] == ids[b])
    return merged, sum(1 for k in names if ids[k] < 0)


def _ours(cap, ref):
    seg = pipeline.segment_capture(cap)
    tables = [p for p in seg.planes if p.kind == "table"]
    err = _plane_error(tables[0].normal, tables[0].offset, ref["table_plane"]) if tables else (float("nan"),) * 2
    errs = [_plane_error(p.normal, p.offset, ref["table_plane"]) for p in seg.planes]
    oracle = min(errs, key=lambda e: abs(e[0]) + 100 * abs(e[1])) if errs else (float("nan"),) * 2
    idx = seg.object_index.reshape(cap.shape)
    return err, oracle, _box_scores(lambda u, v: int(idx[v, u]), ref["objects"])


def _o3d_cloud(o3d, d, K, scale):
    depth = o3d.io.read_image(str(d / "depth.png"))
    intr = o3d.camera.PinholeCameraIntrinsic(K.width or 640, K.height or 480, K.fx, K.fy, K.cx, K.cy)
    return o3d.geometry.PointCloud.create_from_depth_image(depth, intr, depth_scale=scale, depth_trunc=1e3,
                                                           stride=1, project_valid_depth_only=True)


def _o3d_segment(o3d, P, shape, ref):
    """Open3D on the 2x-decimated organised cloud: peeled planes (oracle pick), DBSCAN on the rest."""
    H, W = shape
    sub = P[::2, ::2].reshape(-1, 3)
    pix = np.stack(np.mgrid[0:H:2, 0:W:2][::-1], -1).reshape(-1, 2)  # (u, v) of each point
    ok = np.isfinite(sub).all(1)
    sub, pix = sub[ok], pix[ok]
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sub))
    rest = np.arange(len(sub))
    best = (float("inf"), float("inf"))
    for _ in range(O3D_PLANES):
        if len(rest) < O3D_MIN_PLANE * len(sub):
            break
        model, inl = pc.select_by_index(rest.tolist()).segment_plane(O3D_DIST, 3, O3D_ITERS)
        if len(inl) < O3D_MIN_PLANE * len(sub):
            break
        err = _plane_error(model[:3], -model[3], ref["table_plane"])  # Open3D: n·p + d = 0
        if abs(err[0]) + 100 * abs(err[1]) < abs(best[0]) + 100 * abs(best[1]):
            best = err
        rest = np.delete(rest, np.asarray(inl))
    labels = np.asarray(pc.select_by_index(rest.tolist()).cluster_dbscan(DBSCAN_EPS, DBSCAN_MIN))
    grid = np.full((H // 2 + 1, W // 2 + 1), -1)
    grid[pix[rest, 1] // 2, pix[rest, 0] // 2] = labels
    return best, _box_scores(lambda u, v: int(grid[v // 2, u // 2]), ref["objects"])


def main() -> None:
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    o3d.utility.random.seed(0)  # Open3D's RANSAC draws from its own generator: fixed for a repeatable run
    load0 = os.getloadavg()
    rows = []
    for d in sorted(p for p in REAL.iterdir() if (p / "reference.json").exists()):
        ref = json.loads((d / "reference.json").read_text())
        K, scale = sensors.load_intrinsics(d / "intrinsics.json")
        scale = 1000.0 if scale is None else scale
        t_load, cap = _median_time(sensors.load_capture, d / "depth.png", d / "intrinsics.json")
        t_o3d_load, pc = _median_time(_o3d_cloud, o3d, d, K, scale)
        mine = cap.points.reshape(-1, 3)
        mine = mine[np.isfinite(mine).all(1)]
        theirs = np.asarray(pc.points)
        same = mine.shape == theirs.shape
        dmax = float(np.abs(mine - theirs).max()) if same else float("nan")
        pipeline.segment_capture(cap)  # warm-up
        t_ours, (err, err_oracle, boxes) = _median_time(_ours, cap, ref)
        t_o3d, (o_err, o_boxes) = _median_time(_o3d_segment, o3d, cap.points, cap.shape, ref)
        t_sor, _ = _median_time(pc.remove_statistical_outlier, 20, 2.0)
        row = {"capture": d.name, "split": ref["split"], "shape": list(cap.shape), "n_valid": int(len(mine)),
               "load_s": {"ours": t_load, "open3d": t_o3d_load}, "cloud_same_size": same, "cloud_max_abs_diff_m": dmax,
               "segment_s": {"ours": t_ours, "open3d_planes_dbscan": t_o3d},
               "statistical_outlier_removal_s": t_sor,
               "table_plane_error": {"ours": {"deg": err[0], "m": err[1]},
                                     "ours_oracle": {"deg": err_oracle[0], "m": err_oracle[1]},
                                     "open3d_oracle": {"deg": o_err[0], "m": o_err[1]}},
               "reference_boxes": len(ref["objects"]),
               "merged_pairs": {"ours": boxes[0], "open3d": o_boxes[0]},
               "missed_boxes": {"ours": boxes[1], "open3d": o_boxes[1]}}
        rows.append(row)
        print(f"{d.name:26s} load {t_load:.3f}/{t_o3d_load:.3f} s  segment {t_ours:.2f}/{t_o3d:.2f} s  "
              f"SOR {t_sor:.2f} s  plane {err[0]:.1f}°,{1e3 * err[1]:.0f} mm (best of ours {err_oracle[0]:.1f}°,"
              f"{1e3 * err_oracle[1]:.0f} mm) / {o_err[0]:.1f}°,{1e3 * o_err[1]:.0f} mm  "
              f"merged {boxes[0]}/{o_boxes[0]} missed {boxes[1]}/{o_boxes[1]} of {len(ref['objects'])}", flush=True)

    def ok(e):
        return abs(e["deg"]) <= 5 and abs(e["m"]) <= 0.02

    summary = {
        "captures": len(rows),
        "table_plane_within_5deg_2cm": {"ours": sum(ok(r["table_plane_error"]["ours"]) for r in rows),
                                        "ours_oracle": sum(ok(r["table_plane_error"]["ours_oracle"]) for r in rows),
                                        "open3d_oracle": sum(ok(r["table_plane_error"]["open3d_oracle"]) for r in rows)},
        "median_table_plane_error_deg": {k: statistics.median(abs(r["table_plane_error"][k]["deg"]) for r in rows)
                                         for k in ("ours", "ours_oracle", "open3d_oracle")},
        "median_table_plane_error_mm": {k: 1e3 * statistics.median(abs(r["table_plane_error"][k]["m"]) for r in rows)
                                        for k in ("ours", "ours_oracle", "open3d_oracle")},
        "merged_pairs": {k: sum(r["merged_pairs"][k] for r in rows) for k in ("ours", "open3d")},
        "missed_boxes": {k: sum(r["missed_boxes"][k] for r in rows) for k in ("ours", "open3d")},
        "reference_boxes": sum(r["reference_boxes"] for r in rows),
        "median_load_s": {k: statistics.median(r["load_s"][k] for r in rows) for k in ("ours", "open3d")},
        "median_segment_s": {k: statistics.median(r["segment_s"][k] for r in rows) for k in ("ours", "open3d_planes_dbscan")},
        "median_statistical_outlier_removal_s": statistics.median(r["statistical_outlier_removal_s"] for r in rows),
        "clouds_identical_to_1um": all(r["cloud_same_size"] and r["cloud_max_abs_diff_m"] < 1e-6 for r in rows),
    }
    out = {"benchmark": "bench_open3d", "commit": _git_commit(),
           "written_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(), "python": sys.version.split()[0],
                       "open3d": o3d.__version__, "numpy": np.__version__,
                       "load_avg_before": load0, "load_avg_after": os.getloadavg()},
           "settings": {"repeats": REPEATS, "o3d_planes": O3D_PLANES, "o3d_min_plane": O3D_MIN_PLANE,
                        "o3d_distance_m": O3D_DIST, "o3d_iterations": O3D_ITERS, "dbscan_eps_m": DBSCAN_EPS,
                        "dbscan_min_points": DBSCAN_MIN},
           "summary": summary, "rows": rows}
    write_json(OUT, out)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
