"""Wall time of the ``scoopjax plan`` command as a user runs it: a cold cache, a warm cache, many files.

Runs the console entry point in fresh processes with its own cache folder:

1. ``scoopjax plan ONE`` with an empty cache (compiles; fills the cache);
2. the same command again (loads the compiled programs from the cache);
3. ``scoopjax plan FOLDER`` with 20 files in one process (warm cache);
4. ``scoopjax plan ONE`` with ``SCOOPJAX_CACHE_DIR=off`` (compiles, as before the cache);
5. ``--repeats`` more rounds of (2) and (3), interleaved (one file, 20 files, one file, …), so the
   ratio of their medians is not skewed by the VM's speed drifting between the two.

Writes ``benchmarks/results/bench_cli.json`` with the machine, the load average before and after
each run (the machine may be shared), versions and the git commit.

Usage: ``python benchmarks/bench_cli.py [--files 20] [--repeats 4] [--out benchmarks/results]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _load() -> list[float]:
    try:
        return [float(v) for v in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        return []


def _run(argv: list[str], env: dict) -> dict:
    l0 = _load()
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", "import sys; from scoopjax.cli import main; sys.exit(main())", *argv],
                       env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    return {"argv": argv[:1] + [Path(a).name if os.sep in a else a for a in argv[1:]], "wall_s": round(wall, 2),
            "rc": r.returncode, "loadavg_before": l0, "loadavg_after": _load(), "stdout_tail": r.stdout[-400:],
            "stderr_tail": r.stderr[-400:]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=4, help="interleaved warm rounds of one file / all files")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = ap.parse_args()
    import jax

    from scoopjax.data import synthetic as scene

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        folder = tmp / "clouds"
        folder.mkdir()
        names = ["chips_can", "apple", "banana", "gelatin_box", "metal_mug"]
        for i in range(args.files):
            cloud = scene.sample_cloud(jax.random.key(i), names[i % len(names)], 1500 + 37 * i)  # varied point counts
            np.save(folder / f"cloud_{i:02d}.npy", cloud)
        one = str(folder / "cloud_00.npy")
        env = dict(os.environ, SCOOPJAX_CACHE_DIR=str(tmp / "cache"))
        common = ["--plane-normal", "0", "0", "1"]
        runs = {
            "cold_cache_one_file": _run(["plan", one, *common], env),
            "warm_cache_one_file": _run(["plan", one, *common], env),
            "warm_cache_one_file_again": _run(["plan", one, *common], env),
            f"warm_cache_{args.files}_files": _run(["plan", str(folder), *common], env),
            "no_cache_one_file": _run(["plan", one, *common], dict(env, SCOOPJAX_CACHE_DIR="off")),
            f"no_cache_{args.files}_files": _run(["plan", str(folder), *common], dict(env, SCOOPJAX_CACHE_DIR="off")),
        }
        one_s, many_s = [runs["warm_cache_one_file"]["wall_s"]], [runs[f"warm_cache_{args.files}_files"]["wall_s"]]
        for i in range(args.repeats):
            one_s.append(_run(["plan", one, *common], env)["wall_s"])
            many_s.append(_run(["plan", str(folder), *common], env)["wall_s"])
            print(f"round {i + 1}/{args.repeats}: one file {one_s[-1]:.2f} s, {args.files} files {many_s[-1]:.2f} s",
                  flush=True)
        interleaved = {"one_file_s": one_s, f"{args.files}_files_s": many_s,
                       "one_file_median_s": float(np.median(one_s)), f"{args.files}_files_median_s": float(np.median(many_s)),
                       "ratio_of_medians": round(float(np.median(many_s) / np.median(one_s)), 3),
                       "note": "warm cache; the first entry of each list is the run above, then alternating rounds"}
        cache_bytes = sum(f.stat().st_size for f in (tmp / "cache").rglob("*") if f.is_file())
    import jax as _jax
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent).stdout.strip()
    except OSError:
        commit = ""
    out = {
        "benchmark": "bench_cli",
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
        "jax": _jax.__version__, "commit": commit, "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "cache_bytes": cache_bytes, "runs": runs, "interleaved_warm": interleaved,
        "note": "fresh processes of the console entry point; the wall time includes Python and JAX start-up",
    }
    Path(args.out).mkdir(parents=True, exist_ok=True)
    path = Path(args.out) / "bench_cli.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    for k, v in runs.items():
        print(f"{k:28s} {v['wall_s']:7.1f} s  rc {v['rc']}  load {v['loadavg_before']} -> {v['loadavg_after']}")
    print(f"warm, interleaved: one file median {interleaved['one_file_median_s']:.2f} s, "
          f"{args.files} files median {interleaved[f'{args.files}_files_median_s']:.2f} s, "
          f"ratio {interleaved['ratio_of_medians']:.2f}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
