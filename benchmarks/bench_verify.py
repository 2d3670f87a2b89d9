"""Cost of sim-verified planning against K candidates and M perturbations (issue 15).

One object (the apple's partial view cloud on the table), the default planner; for each (K, M) the
verifier's own work is timed apart from the search: the cloud model (``model_s``) and the K × M
C-MuJoCo batch (``simulate_s``, model builds included). Each setting runs ``--repeats`` times after
a warm-up (compiles and imports excluded; the planner's top-k compile is reported once). Writes
``benchmarks/results/bench_verify.json`` with the machine, the load average before and after each
setting (the machine may be shared), versions and the git commit.

Usage: ``python benchmarks/bench_verify.py [--K 1 4 8] [--M 1 4 8] [--repeats 3]``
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

import jax


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--K", nargs="+", type=int, default=[1, 4, 8])
    ap.add_argument("--M", nargs="+", type=int, default=[1, 4, 8])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_verify.json"))
    args = ap.parse_args()
    import mujoco

    from scoopjax.data import synthetic as scene
    from scoopjax.workflows.verify import VerifyConfig, plan_verified

    cloud = scene.sample_cloud(jax.random.key(0), "apple", 1500)
    rows, compile_s = [], {}
    for K in args.K:
        t0 = time.perf_counter()
        plan_verified(cloud, [0, 0, 1], key=jax.random.key(99), verify=VerifyConfig(candidates=K, perturbations=1))
        compile_s[K] = time.perf_counter() - t0  # the top-k search's compile for this K (and imports)
        for M in args.M:
            l0 = os.getloadavg()
            runs = [plan_verified(cloud, [0, 0, 1], key=jax.random.key(r), verify=VerifyConfig(candidates=K, perturbations=M)).timings
                    for r in range(args.repeats)]
            med = {k: statistics.median(t[k] for t in runs) for k in runs[0]}
            rows.append({"K": K, "M": M, "rollouts": K * M, **{k: round(v, 4) for k, v in med.items()},
                         "verification_s": round(med["model_s"] + med["simulate_s"], 4),
                         "loadavg_before": l0, "loadavg_after": os.getloadavg()})
            print(f"K {K:2d} M {M:2d}: verification {rows[-1]['verification_s']:.2f} s (model {med['model_s']:.3f}, "
                  f"simulate {med['simulate_s']:.2f}), search {med['plan_s']:.2f} s, load {l0[0]:.1f}", flush=True)
    try:
        commit = subprocess.check_output(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, text=True).strip()
    except Exception:  # noqa: BLE001 - not a checkout
        commit = "unknown"
    out = {"benchmark": "bench_verify", "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
           "jax": jax.__version__, "mujoco": mujoco.__version__, "commit": commit,
           "first_call_s_per_K": {str(k): round(v, 2) for k, v in compile_s.items()}, "rows": rows,
           "target": "K = 8 x M = 4 adds <= 1.5 s to a plan (2-core CPU)"}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(args.out).with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    os.replace(tmp, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
