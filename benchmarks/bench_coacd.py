"""CoACD decomposition time against face count, with ``scoopjax.sim.mesh``'s settings.

Measures :func:`scoopjax.sim.mesh.convex_parts` (no cache, CoACD in its child process as the
command line runs it, with a budget: ``--budget S``, default 150) on concave meshes made by trimesh
(tori, a ring, and open, non-watertight versions with every 16th/20th face removed, as many
third-party meshes are), and fits the line ``seconds = a + b * faces`` over the watertight runs that
:data:`scoopjax.sim.mesh.COACD_FIT` holds. A run that reaches the budget is recorded as such (its
time is a lower bound). Writes ``benchmarks/results/bench_coacd.json`` with the machine, its load
and each run.

Run: ``python benchmarks/bench_coacd.py`` (needs ``pip install "scoopjax[mesh]"``; ~9 min on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

from scoopjax.sim import mesh as mesh_lib


def _open(m: trimesh.Trimesh, every: int) -> trimesh.Trimesh:
    """``m`` with every ``every``-th face removed (holes: not watertight)."""
    keep = np.ones(len(m.faces), bool)
    keep[::every] = False
    return trimesh.Trimesh(m.vertices, m.faces[keep], process=False)


def meshes() -> dict[str, trimesh.Trimesh]:
    """The measured meshes (m), 256 to 1920 faces."""
    t15 = trimesh.creation.torus(0.04, 0.015, major_sections=32, minor_sections=15)
    ring = trimesh.creation.annulus(0.03, 0.04, 0.08, sections=64)
    return {
        "torus_16x8": trimesh.creation.torus(0.04, 0.015, major_sections=16, minor_sections=8),
        "ring_64": ring,
        "torus_32x15": t15,
        "torus_60x16": trimesh.creation.torus(0.04, 0.015, major_sections=60, minor_sections=16),
        "torus_16x8_open": _open(trimesh.creation.torus(0.04, 0.015, major_sections=16, minor_sections=8), 16),
        "torus_32x15_open": _open(t15, 20),
        "ring_64_open": _open(ring, 16),
    }


def _coacd_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("coacd")
    except metadata.PackageNotFoundError:
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=150.0, help="CoACD budget per mesh (s)")
    budget = ap.parse_args().budget
    runs = []
    for name, m in meshes().items():
        lines: list[str] = []
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        parts = mesh_lib.convex_parts(m, cache=False, budget_s=budget, progress=lines.append, label=name)
        dt = time.perf_counter() - t0
        runs.append({"mesh": name, "faces": int(len(m.faces)), "watertight": bool(m.is_watertight),
                     "seconds": round(dt, 2), "budget_reached": any("budget on" in ln for ln in lines),
                     "parts": len(parts), "load1_before": round(load, 2)})
        print(runs[-1], flush=True)
    done = [r for r in runs if r["watertight"] and not r["budget_reached"]]
    f = np.array([r["faces"] for r in done], float)
    s = np.array([r["seconds"] for r in done], float)
    b, a = np.polyfit(f, s, 1)
    out = {
        "what": f"scoopjax.sim.mesh.convex_parts(mesh, cache=False, budget_s={budget:g}): CoACD in a child process, "
                "threshold 0.05, max 16 parts, 64 vertices per part, decimate, seed 0",
        "coacd": _coacd_version(),
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": os.cpu_count(),
                    "load1_end": round(os.getloadavg()[0], 2)},
        "runs": runs,
        "fit_seconds_a_plus_b_faces_watertight": {"a": round(float(a), 2), "b": round(float(b), 5)},
        "note": "time depends on the shape more than on the face count (CoACD's tree search); open "
                "(non-watertight) meshes took far longer; the 2-core VM was shared (load in each run)",
    }
    path = Path(__file__).parent / "results" / "bench_coacd.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"fit: {a:.2f} + {b:.5f} * faces s; wrote {path}")


if __name__ == "__main__":
    main()
