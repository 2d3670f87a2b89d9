"""Execution study on fixed plans: re-simulate committed experiment trials under physics/controller variants.

The plans are those of a committed ``table3_success.jsonl`` (default: the file as of git
revision ``--rev``, so a later re-run of the experiments does not change the study's plans). Each
selected trial's scene and view cloud are rebuilt from its record (object, pose, yaw, seed, scene)
exactly as ``scoopjax.workflows.trials.run_trials`` built them, and its pre-grasp pose ``T_world_hand`` is
recomputed from the recorded x with ``scoopjax.evaluate`` (the recorded fitness is checked). The
rebuilt trials are cached in ``--cache`` (pickle) so that every variant runs on identical plans.

    PYTHONPATH=. python benchmarks/sim_study.py --variants baseline,open_loop_d
    PYTHONPATH=. python benchmarks/sim_study.py --groups exp1 --every 2 --variants baseline

One change per variant (``VARIANTS``); success needs a finger on the object, as everywhere.
Results go to ``benchmarks/results/sim_study.jsonl`` (one line per variant and trial subset).
"""

from __future__ import annotations

import argparse
import json
import math
import pickle
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from scoopjax import cache as scoopjax_cache

sys.path.insert(0, str(Path(__file__).resolve().parent))

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

VARIANTS: dict[str, tuple[dict, dict, dict]] = {
    # name: (PhysicsConfig kwargs, ControllerConfig kwargs, HandParams kwargs)
    "baseline": ({}, {}, {}),
    "old_joints": ({"finger_gravcomp": True, "flex_backstop": 0.0, "flex_stiffness": 0.04, "phalanx_mass": 0.015,
                    "tendon_max": 0.3}, {"tendon_force": 0.12}, {}),
    "k25": ({"flex_stiffness": 0.25, "phalanx_mass": 0.008, "tendon_max": 0.5}, {"tendon_force": 0.3}, {}),
    "k25_bs60": ({"flex_stiffness": 0.25, "phalanx_mass": 0.008, "tendon_max": 0.5, "flex_backstop": 1.0472},
                 {"tendon_force": 0.3}, {}),
    "k15": ({"flex_stiffness": 0.15, "phalanx_mass": 0.008, "tendon_max": 0.5}, {"tendon_force": 0.2}, {}),
}
"""Variants, each one change from the defaults; extend on the command line with ``--variant NAME:JSON``."""


def _records(rev: str, source: Path | None) -> list[dict]:
    if source is not None:
        text = source.read_text()
    else:
        text = subprocess.run(["git", "show", f"{rev}:benchmarks/results/table3_success.jsonl"], cwd=ROOT,
                              capture_output=True, text=True, check=True).stdout
    return [json.loads(line.replace("NaN", "null")) for line in text.splitlines() if line.strip()]


def _select(recs: list[dict], groups: list[str], every: int) -> list[dict]:
    out = []
    for g in groups:
        grp = [r for r in recs if r["group"] == g and r.get("grasp_found")]
        out += grp[::every]
    return out


def build_trials(recs: list[dict]) -> list[dict]:
    """Rebuild each record's scene and plan (``x``, ``T_world_hand``, ``plane_normal``)."""
    import jax

    import scoopjax
    from scoopjax.workflows.scenario import SETUPS

    out = []
    for r in recs:
        kw = {}
        setup = r["scene"]
        if setup.startswith("wall/"):
            setup, kw = "wall", {"slide": r["scene"].split("/")[1]}
        elif setup == "cracker_box_face":
            setup = "object"
        elif setup == "open_box":
            setup = "box"
        ck = jax.random.key(r["seed"] if r.get("cloud_seed") is None else r["cloud_seed"])
        st = SETUPS[setup](jax.random.fold_in(ck, 1), r["object"], r["pose"], math.radians(r["yaw_deg"]), **kw)
        obs = st.obstacles if len(st.obstacles) else None
        ev = scoopjax.evaluate(np.asarray(r["x"], np.float32), st.cloud, st.plane_normal, objective=r.get("objective", "fo2"),
                               plane_offset=st.plane_offset, reference_axis=st.reference_axis, obstacles=obs)
        fit = float(ev.fitness)
        plan = {"x": list(r["x"]), "T_world_hand": np.asarray(ev.T_world_hand, float).tolist(),
                "plane_normal": np.asarray(st.plane_normal, float).tolist()}
        out.append({"id": r["id"], "group": r["group"], "object": r["object"], "scene": r["scene"], "plan": plan,
                    "sim_scene": st.sim_scene, "fitness_recorded": r["fitness"], "fitness_now": fit,
                    "success_recorded": r.get("success")})
    return out


def run_variant(trials: list[dict], mkw: dict, ckw: dict, hkw: dict, disturbance: bool = False,
                key: Any = None, pose_noise: tuple[float, float] = (0.0005, math.radians(0.5))) -> list[dict]:
    from scoopjax.model.hand import HandParams
    from scoopjax.sim import ControllerConfig, PhysicsConfig, simulate_batch
    from scoopjax.sim.success import SuccessConfig

    res = simulate_batch([t["plan"] for t in trials], [t["sim_scene"] for t in trials], physics=PhysicsConfig(**mkw),
                         cfg=ControllerConfig(**ckw), hand=HandParams(**hkw), nthread=1,
                         success=SuccessConfig(disturbance=disturbance), key=key, pose_noise=pose_noise)
    rows = []
    for t, r in zip(trials, res, strict=True):
        w = 9.81 * t["sim_scene"].mass
        rows.append({"id": t["id"], "group": t["group"], "object": t["object"], "success": bool(r.success),
                     "failure": r.failure, "push_mm": 1e3 * r.push if np.isfinite(r.push) else None,
                     "slide_reached": bool(r.slide_reached),
                     "d_error_mm": 1e3 * r.d_error if np.isfinite(r.d_error) else None,
                     "finger_per_weight": r.peak_finger_force / w, "finger_at_lift": bool(r.finger_at_lift),
                     "with_finger": bool(r.with_finger), "disturbance": r.disturbance,
                     "slip_mm": 1e3 * r.slip if np.isfinite(r.slip) else None})
    return rows


def summarise(rows: list[dict]) -> dict:
    med = lambda v: float(np.median(v)) if v else float("nan")
    kinds: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            kinds[r["failure"]] = kinds.get(r["failure"], 0) + 1
    dist = [r.get("disturbance") for r in rows]
    return {"success": sum(r["success"] for r in rows), "n": len(rows), "failures": kinds,
            "with_finger": sum(bool(r.get("with_finger")) for r in rows),
            "disturbance": "not run" if all(v is None for v in dist) else sum(bool(v) for v in dist),
            "reached": sum(r["slide_reached"] for r in rows),
            "median_push_mm": med([r["push_mm"] for r in rows if r["push_mm"] is not None]),
            "median_finger_per_weight": med([r["finger_per_weight"] for r in rows if r["finger_per_weight"] > 0])}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default="2076300", help="git revision whose table3_success.jsonl gives the plans")
    ap.add_argument("--source", default=None, help="a JSONL file instead of --rev")
    ap.add_argument("--groups", default="exp1,exp2_wall,exp2_table")
    ap.add_argument("--every", type=int, default=2, help="take every k-th executed trial of each group")
    ap.add_argument("--cache", default="/tmp/scoopjax_sim_study.pkl")
    ap.add_argument("--variants", default="baseline")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME:JSON",
                    help='an extra variant, e.g. \'flat:{"model": {"scoop_friction": 0.2}}\' (keys model, controller, hand)')
    ap.add_argument("--out", default=str(RESULTS / "sim_study.jsonl"))
    ap.add_argument("--per-trial", action="store_true", help="also print every trial's outcome")
    ap.add_argument("--disturbance", action="store_true", help="run the disturbance phase (SuccessConfig.disturbance)")
    ap.add_argument("--jitter-seed", type=int, default=None,
                    help="perturb every object's start pose by 0.5 mm / 0.5 deg normal noise with this seed (label noise)")
    args = ap.parse_args(argv)
    variants = dict(VARIANTS)
    for v in args.variant:
        name, js = v.split(":", 1)
        d = json.loads(js)
        variants[name] = (d.get("model", {}), d.get("controller", {}), d.get("hand", {}))
    groups = args.groups.split(",")
    cache = Path(args.cache)
    key = (args.rev, args.source, tuple(groups), args.every)
    trials = None
    if cache.exists():
        # A pickle runs code when loaded: only the user's own file in the user's own folder (issue 30).
        why = scoopjax_cache.unsafe_reason(cache) or scoopjax_cache.unsafe_reason(cache.resolve().parent)
        if why:
            print(f"not loading --cache {cache}: {why}; rebuilding the trials", flush=True)
        else:
            blob = pickle.loads(cache.read_bytes())
            if blob["key"] == key:
                trials = blob["trials"]
    if trials is None:
        t0 = time.time()
        trials = build_trials(_select(_records(args.rev, Path(args.source) if args.source else None), groups, args.every))
        cache.write_bytes(pickle.dumps({"key": key, "trials": trials}))
        bad = [t["id"] for t in trials if abs(t["fitness_now"] - t["fitness_recorded"]) > 1e-3 * max(1.0, abs(t["fitness_recorded"]))]
        print(f"rebuilt {len(trials)} trials in {time.time() - t0:.0f} s; fitness differs from the record on {len(bad)}: {bad[:8]}",
              flush=True)
    for name in args.variants.split(","):
        mkw, ckw, hkw = variants[name]
        t0 = time.time()
        import jax

        key = None if args.jitter_seed is None else jax.random.key(args.jitter_seed)
        rows = run_variant(trials, mkw, ckw, hkw, args.disturbance, key)
        wall = time.time() - t0
        per_group = {g: summarise([r for r in rows if r["group"] == g]) for g in groups}
        load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
        line = {"variant": name, "model": mkw, "controller": ckw, "hand": hkw, "rev": args.rev, "every": args.every,
                "jitter_seed": args.jitter_seed, "disturbance": args.disturbance,
                "groups": per_group, "wall_s": wall, "loadavg": load, "rows": rows}
        with open(args.out, "a") as f:
            f.write(json.dumps(line) + "\n")
        print(f"{name}: " + "; ".join(f"{g} {s['success']}/{s['n']} finger {s['with_finger']} dist {s['disturbance']} "
                                      f"reached {s['reached']} push {s['median_push_mm']:.1f} "
                                      f"F/w {s['median_finger_per_weight']:.1f} {s['failures']}" for g, s in per_group.items())
              + f"  ({wall:.0f} s, load {' '.join(load)})", flush=True)
        if args.per_trial:
            for r in rows:
                print("  ", r["id"], r["success"], r["failure"], r["push_mm"], r["d_error_mm"], flush=True)


if __name__ == "__main__":
    main()
