"""Time to evaluate one hand design on Table I (issue 17's target: ≤ 10 s on 2 cores).

One design evaluation is what ``identify_hand.py`` does for every design it scores: Table I's 11
objects × 5 GA runs × 2 objectives (110 plans), planned by ``plan_batch`` with the design passed as
data (``HandParams`` leaves with a leading axis), 512 model points, the paper's GA settings. The
first call compiles (reported apart as ``compile_s``); then ``--designs`` designs (today's default,
then random ones from ``identify_hand.GENES``' ranges, fixed seed) are timed, each
``--repeats`` times, interleaved, so every design shares the machine's state. Writes
``benchmarks/results/bench_design_eval.json`` with the machine, the load average before and after,
versions and the git commit.

Usage: ``python benchmarks/bench_design_eval.py [--designs 4] [--repeats 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import identify_hand as IH  # noqa: E402
import jax  # noqa: E402

import scoopjax  # noqa: E402
from scoopjax.data import objects  # noqa: E402
from scoopjax.workflows.records import RESULTS, git_commit, machine_info  # noqa: E402


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=4, help="designs timed (today's default, then random ones)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(RESULTS / "bench_design_eval.json"))
    a = ap.parse_args(argv)
    cfg = scoopjax.ModelConfig(n_points=512)
    srch = scoopjax.SearchConfig()
    names = list(objects.table_ii_names())
    pr = {o: IH.table1_problems(names, IH.RUNS, o) for o in ("fo1", "fo2")}
    rng = np.random.default_rng(0)
    designs = [IH.default_genes()]
    while len(designs) < a.designs:
        designs.append(IH.genes_of_unit(rng.random(len(IH.GENES))))
    designs = designs[: a.designs]

    def one(g) -> float:
        t = time.perf_counter()
        for o in ("fo1", "fo2"):
            IH.plan_design(pr[o], g, "mm", o, cfg=cfg, srch=srch)
        return time.perf_counter() - t

    load0 = os.getloadavg()
    compile_s = one(designs[0])
    print(f"first call (compiles both objectives' programs): {compile_s:.1f} s", flush=True)
    times = [[] for _ in designs]
    for r in range(a.repeats):
        for i, g in enumerate(designs):
            times[i].append(one(g))
            print(f"repeat {r}, design {i}: {times[i][-1]:.2f} s (load {os.getloadavg()[0]:.2f})", flush=True)
    flat = [t for ts in times for t in ts]
    out = {"benchmark": "bench_design_eval", "machine": machine_info(), "commit": git_commit(),
           "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "jax": jax.__version__,
           "plans_per_design": sum(len(p.clouds) for p in pr.values()), "n_points": cfg.n_points,
           "population": srch.population_size, "compile_s": compile_s, "designs": designs,
           "seconds": times, "median_s": float(np.median(flat)), "max_s": float(np.max(flat)),
           "loadavg_before": list(load0), "loadavg_after": list(os.getloadavg()), "target_s": 10.0}
    path = pathlib.Path(a.out)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(out, indent=2) + "\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    print(f"one design (110 plans): median {out['median_s']:.2f} s, max {out['max_s']:.2f} s over "
          f"{len(flat)} evaluations; wrote {path}")


if __name__ == "__main__":
    main()
