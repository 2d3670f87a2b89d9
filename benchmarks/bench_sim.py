"""Rollouts per second of the simulated scoop grasp, per backend and batch size.

Full rollouts (the whole closed-loop execution: approach, slide, flex, cage, lift, transport, hold;
a rollout whose object was not lifted stops at the end of the lift, its failure decided)
of a 60 × 60 × 40 mm, 100 g box with random plans. Warm-up excluded, median of ``--repeats`` runs,
MJX compile time reported apart. Writes ``benchmarks/results/bench_sim.json``.

    python benchmarks/bench_sim.py [--backends mujoco mjx] [--batches 1 16 50] [--dt 0.002 0.004]
    python benchmarks/bench_sim.py --ab REF [--batches 50] [--dt 0.002] [--repeats 9] [--scenes 4]

``--ab REF`` compares the C backend of the working tree with that of git revision ``REF``
(``scoopjax/sim/rollout.py`` and ``controller.py`` loaded from ``git show REF:...`` under other
module names; the MJCF, scene and MuJoCo are shared) as an interleaved A/B in one process: the
calls alternate REF, new, REF, new, … on the same plans, the order of each pair alternating too,
and each variant's median wall and CPU time (``time.process_time``, all threads) are reported with
the median of the per-pair ratios. Both variants' outcomes are checked to be the same
(success, failure, lift, slip, push and steps of every rollout; ``--changed-ok`` times a change meant
to alter them and records each side's successes instead). The rows go to ``--out`` (under
its key ``"ab"``, the file's other keys kept) only when it is given explicitly; otherwise the A/B is
printed. ``--scenes M`` spreads each batch over M
perturbed copies of the scene (B / M plans, each in every copy), the shape of ``verify``'s batch.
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

import numpy as np


def _git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, text=True).strip()
    except Exception:  # noqa: BLE001 - not a checkout
        return "unknown"


def reference_simulate_batch(ref: str, with_mjcf: bool = False):
    """``simulate_batch`` of the C backend as it was at git revision ``ref`` (its rollout and controller
    modules; with ``with_mjcf`` its MJCF generator and ``PhysicsConfig`` too, so that the reference is
    that revision's whole default rollout). Returns ``(simulate_batch, PhysicsConfig)``."""
    import sys
    import types

    root = Path(__file__).resolve().parent.parent
    mods = {}
    parts = ("mjcf", "controller", "rollout") if with_mjcf else ("controller", "rollout")
    for part in parts:
        src = subprocess.check_output(["git", "show", f"{ref}:scoopjax/sim/{part}.py"], cwd=root, text=True)
        name = f"scoopjax.sim._ref_{part}"
        mod = types.ModuleType(name)
        mod.__file__ = f"<{ref}:scoopjax/sim/{part}.py>"
        sys.modules[name] = mod  # dataclasses look their module up while the class is made
        src = src.replace("scoopjax.sim.controller", "scoopjax.sim._ref_controller")
        if with_mjcf:
            src = src.replace("scoopjax.sim.mjcf", "scoopjax.sim._ref_mjcf")
        exec(compile(src, mod.__file__, "exec"), mod.__dict__)
        mods[part] = mod
    from scoopjax.sim import PhysicsConfig

    return mods["rollout"].simulate_batch, (mods["mjcf"].PhysicsConfig if with_mjcf else PhysicsConfig)


def _outcomes(res) -> str:
    """The outcomes of a batch as text (repr round-trips floats exactly, and NaN equals NaN)."""
    return repr([(r.success, r.failure, r.lift, r.slip, r.push, r.steps) for r in res])


def workload(plans, scene, B: int, n_scenes: int):
    """B plans and their scenes: one scene, or (as ``verify`` does) B / n_scenes plans each in n_scenes perturbed copies."""
    if n_scenes <= 1:
        return plans[:B], scene
    import jax

    from scoopjax.workflows.verify import perturbed_scenes

    worlds = perturbed_scenes(scene, jax.random.key(0), n_scenes, (0.005, 0.1))
    K = max(B // n_scenes, 1)
    return [p for p in plans[:K] for _ in worlds], [w for _ in range(K) for w in worlds]


def ab(ref: str, batches: list[int], dts: list[float], repeats: int, plans, scene, n_scenes: int = 1,
       changed_ok: bool = False, ref_mjcf: bool = False, ref_hand: dict | None = None) -> list[dict]:
    """Interleaved A/B of the C backend at ``ref`` against the working tree (see the module docstring).

    With ``changed_ok`` (a change meant to alter the physics) the outcomes may differ: the row then
    records each variant's successes and how many success labels agree instead of stopping.
    """
    from scoopjax.model.hand import HandParams
    from scoopjax.sim import PhysicsConfig, simulate_batch

    ref_sb, ref_pc = reference_simulate_batch(ref, ref_mjcf)
    hands = {"ref": HandParams(**(ref_hand or {})), "new": HandParams()}
    rows = []
    for dt in dts:
        pcs = {"ref": ref_pc(timestep=dt), "new": PhysicsConfig(timestep=dt)}
        sbs = {"ref": ref_sb, "new": simulate_batch}
        variants = {k: (lambda ps, scs, physics=None, k=k, sbs=sbs, pcs=pcs: sbs[k](ps, scs, physics=pcs[k], hand=hands[k]))
                    for k in sbs}
        mc = None
        for B in batches:
            ps, scs = workload(plans, scene, B, n_scenes)
            first = {name: f(ps, scs, physics=mc) for name, f in variants.items()}  # warm-up
            outs = {name: _outcomes(r) for name, r in first.items()}
            identical = outs["ref"] == outs["new"]
            if not identical and not changed_ok:
                raise SystemExit(f"dt {dt} batch {B}: the two variants' outcomes differ (--changed-ok to time them anyway)")
            wall = {name: [] for name in variants}
            cpu = {name: [] for name in variants}
            loads = [os.getloadavg()[0]]
            for rep in range(repeats):
                order = ("ref", "new") if rep % 2 == 0 else ("new", "ref")
                for name in order:
                    c0, t0 = time.process_time(), time.perf_counter()
                    res = variants[name](ps, scs, physics=mc)
                    wall[name].append(time.perf_counter() - t0)
                    cpu[name].append(time.process_time() - c0)
                    if _outcomes(res) != outs[name]:
                        raise SystemExit(f"{name}: outcomes changed between repeats")
                loads.append(os.getloadavg()[0])
            med = {k: statistics.median(v) for k, v in wall.items()}
            row = {"backend": "mujoco", "dt": dt, "batch": len(ps), "scenes": n_scenes, "ref": ref, "repeats": repeats,
                   "wall_s_median": {k: round(v, 4) for k, v in med.items()},
                   "rollouts_per_s": {k: round(len(ps) / v, 2) for k, v in med.items()},
                   "rollouts_per_s_best": {k: round(len(ps) / min(v), 2) for k, v in wall.items()},
                   "cpu_s_median": {k: round(statistics.median(v), 4) for k, v in cpu.items()},
                   "speedup_median_of_pairs": round(statistics.median(a / b for a, b in zip(wall["ref"], wall["new"], strict=True)), 3),
                   "cpu_ratio_median_of_pairs": round(statistics.median(a / b for a, b in zip(cpu["ref"], cpu["new"], strict=True)), 3),
                   "walls_s": {k: [round(x, 3) for x in v] for k, v in wall.items()},
                   "load_1min": [round(x, 2) for x in loads], "outcomes_identical": identical,
                   "successes": {k: int(sum(r.success for r in v)) for k, v in first.items()},
                   "labels_equal": int(sum(a.success == b.success for a, b in zip(first["ref"], first["new"], strict=True))),
                   "ref_mjcf": ref_mjcf, "ref_hand": ref_hand or {},
                   "steps_total": {k: int(sum(r.steps for r in v)) for k, v in first.items()}}
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", nargs="+", default=["mujoco", "mjx"])
    ap.add_argument("--batches", nargs="+", type=int, default=[1, 16, 50])
    ap.add_argument("--dt", nargs="+", type=float, default=[0.002, 0.004])
    ap.add_argument("--mjx-dt", nargs="+", type=float, default=[0.004])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--mjx-repeats", type=int, default=1)
    ap.add_argument("--out", default=None, help="default benchmarks/results/bench_sim.json (not written by --ab unless given)")
    ap.add_argument("--ab", metavar="REF", help="interleaved A/B of the C backend: git revision REF against the working tree")
    ap.add_argument("--changed-ok", action="store_true",
                    help="with --ab: time the variants even if their outcomes differ (a change meant to alter the physics)")
    ap.add_argument("--scenes", type=int, default=1,
                    help="with --ab: spread each batch over this many perturbed copies of the scene, as verify does")
    ap.add_argument("--ref-mjcf", action="store_true",
                    help="with --ab: the reference also uses REF's MJCF generator and PhysicsConfig (REF's whole default rollout)")
    ap.add_argument("--ref-hand", default=None, help='with --ab: HandParams fields of the reference as JSON, e.g. \'{"phalanx_length": 0.035}\'')
    ap.add_argument("--keep-other-backends", action="store_true",
                    help="keep the rows of backends not run now from the existing --out file (marked with their commit)")
    args = ap.parse_args()

    import jax
    import mujoco

    from scoopjax.sim import ControllerConfig, PhysicsConfig, SimScene, box_plan, simulate_batch

    scene = SimScene.box((0.06, 0.06, 0.04), mass=0.1)
    rng = np.random.default_rng(0)
    plans = [box_plan(scene, d=rng.uniform(0, 0.05), gamma=rng.uniform(-3, 3), alpha=rng.uniform(-0.3, 0.3),
                      theta=(rng.uniform(-1.5, 0), rng.uniform(0, 1.5))) for _ in range(max(args.batches))]
    cfg = ControllerConfig()
    if args.ab:
        rows = ab(args.ab, args.batches, args.dt, args.repeats, plans, scene, args.scenes, args.changed_ok, args.ref_mjcf,
                  json.loads(args.ref_hand) if args.ref_hand else None)
        if args.out:  # kept under "ab" (one entry per REF and scene count), the file's other keys stay
            out = Path(args.out)
            doc = json.loads(out.read_text()) if out.exists() else {"benchmark": "bench_sim"}
            key = f"{args.ab} scenes={args.scenes}" + (" ref_mjcf" if args.ref_mjcf else "")
            doc.setdefault("ab", {})[key] = {"git_commit": _git_commit(), "dirty": _dirty(),
                                             "machine": {"platform": platform.platform(), "processor": platform.processor(),
                                                         "cpu_count": os.cpu_count(), "mujoco": mujoco.__version__},
                                             "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "results": rows}
            out.write_text(json.dumps(doc, indent=2))
            print(f"wrote {out} (ab[{key!r}])")
        return
    args.out = args.out or str(Path(__file__).parent / "results" / "bench_sim.json")
    rows = []
    for backend in args.backends:
        for dt in (args.dt if backend == "mujoco" else args.mjx_dt):
            mc = PhysicsConfig(timestep=dt)
            for B in args.batches:
                t0 = time.perf_counter()
                res = simulate_batch(plans[:B], scene, backend=backend, physics=mc)  # warm-up / compile
                first = time.perf_counter() - t0
                compile_s = res[0].timings["compile_s"]
                reps = args.repeats if backend == "mujoco" else args.mjx_repeats
                walls, runs = [], []
                load0 = os.getloadavg()[0]
                for _ in range(reps):
                    t0 = time.perf_counter()
                    res = simulate_batch(plans[:B], scene, backend=backend, physics=mc)
                    walls.append(time.perf_counter() - t0)
                    runs.append(res[0].timings["run_s"])
                wall = statistics.median(walls)
                row = {
                    "backend": backend, "dt": dt, "batch": B, "nstep_mean": float(np.mean([r.steps for r in res])),
                    "sim_time_s_mean": float(np.mean([r.steps for r in res])) * dt, "compile_s": compile_s, "first_call_s": first,
                    "run_s_median": statistics.median(runs), "wall_s_median": wall,
                    "rollouts_per_s": B / wall, "rollouts_per_s_run_only": B / statistics.median(runs),
                    "rollouts_per_s_best": B / min(walls), "repeats": reps,
                    "load_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)],
                    "successes": int(sum(r.success for r in res)),
                }
                rows.append(row)
                print(json.dumps(row))
    if args.keep_other_backends and Path(args.out).exists():
        old = json.loads(Path(args.out).read_text())
        kept = [dict(r, measured_at_commit=r.get("measured_at_commit", old.get("git_commit")))
                for r in old.get("results", []) if r["backend"] not in args.backends]
        rows = rows + kept
    out = {
        "benchmark": "bench_sim",
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
                    "jax_devices": [str(d) for d in jax.devices()]},
        "versions": {"python": platform.python_version(), "jax": jax.__version__, "mujoco": mujoco.__version__,
                     "mujoco_mjx": _mjx_version(), "numpy": np.__version__},
        "git_commit": _git_commit(),
        "note": ("2-core machine shared with other jobs; rates may be lowered by their load (see each row's "
                 "load_1min_before_after: 1-minute load average, which includes this benchmark's own 2 threads). "
                 "rollouts_per_s = batch / median wall time of the full simulate_batch call; _best uses the fastest repeat"),
        "config": {"scene": "box 60x60x40 mm, 100 g", "plans": "random x (seed 0)", "threads": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
                   "controller": cfg.__dict__ | {"transport": list(cfg.transport)}},
        "results": rows,
    }
    if Path(args.out).exists():  # the A/B entries of --ab runs are kept
        old_ab = json.loads(Path(args.out).read_text()).get("ab")
        if old_ab:
            out["ab"] = old_ab
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


def _dirty() -> bool:
    try:
        return bool(subprocess.check_output(["git", "status", "--porcelain", "scoopjax"], cwd=Path(__file__).parent, text=True).strip())
    except Exception:  # noqa: BLE001 - not a checkout
        return False


def _mjx_version() -> str:
    from importlib.metadata import version

    try:
        return version("mujoco-mjx")
    except Exception:  # noqa: BLE001
        return "unknown"


if __name__ == "__main__":
    main()
