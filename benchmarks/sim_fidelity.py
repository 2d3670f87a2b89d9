"""Physical-fidelity study: which execution/model changes let round, heavy and short objects be grasped.

Runs a fixed grid of 12 hand-chosen plans per object under each variant with the C backend and
writes the success counts to ``benchmarks/results/sim_fidelity_table.md`` (the narrative lives in
``benchmarks/results/sim_fidelity.md``).

    python benchmarks/sim_fidelity.py              # the variant table (C backend)
    python benchmarks/sim_fidelity.py --backends   # C vs MJX success labels on ``agreement_plans``
    python benchmarks/sim_fidelity.py --settings   # labels of cheaper physics settings vs the default
    python benchmarks/sim_fidelity.py --fingerprint OUT.json   # outcomes of 382 fixed rollouts
    python benchmarks/sim_fidelity.py --compare A.json B.json  # are two fingerprints identical?

``--fingerprint`` records, for every rollout of fixed sets (the 50 random plans of
``bench_sim.py``, ``agreement_plans``, the 4 × 64 plans of ``--settings`` and the 5 × 12 grid of
the variant table), the success label, lift, slip, reason, contact events and a SHA-1 of the
recorded trajectories; ``--compare`` counts equal labels and fully identical rollouts per set.
Run it before and after a change meant to be physics-neutral (e.g. a speed-up of the C backend).

The ``--backends`` mode runs the 16 fixed plans of ``scoopjax.sim.agreement_plans`` on the
default box with C MuJoCo and with MJX, with and without the capsule–edge guard of
``scoopjax.sim.mjx_collision``, and writes ``benchmarks/results/sim_fidelity_backends.json``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from pathlib import Path

import numpy as np

from scoopjax.sim import ControllerConfig, PhysicsConfig, SimScene, agreement_plans, plan_for, simulate_batch

OBJECTS = {
    "box 60x60x40 100 g": lambda **kw: SimScene.box((0.06, 0.06, 0.04), 0.1, **kw),
    "sphere r40 200 g (apple)": lambda **kw: SimScene.sphere(0.04, 0.2, **kw),
    "lying capsule r20 L160 120 g": lambda **kw: SimScene.capsule(0.02, 0.12, 0.12, **kw),
    "heavy box 70x90x60 510 g": lambda **kw: SimScene.box((0.07, 0.09, 0.06), 0.51, **kw),
    "short box 80x40x20 60 g": lambda **kw: SimScene.box((0.08, 0.04, 0.02), 0.06, **kw),
}

VARIANTS = {
    "baseline": ({}, {}, {}),
    "slow slide (0.1 m/s instead of 0.2)": ({}, {"slide_speed": 0.1}, {}),
    "first release's scoop (3 mm, 20 mm bevel)": ({}, {}, {"hand": {"scoop_thickness": 0.003, "scoop_wedge_length": 0.02}}),
    "soft object contact (solref 0.05)": ({"object_solref": (0.05, 1.0)}, {}, {}),
    "scoop friction 0.15 (instead of 0.3)": ({"scoop_friction": 0.15}, {}, {}),
    "stronger tendon (0.2 N m instead of 0.12)": ({}, {"tendon_force": 0.2}, {}),
    "larger normal force (10 N instead of 6)": ({}, {"normal_force": 10.0}, {}),
    "wall backstop": ({}, {}, {"wall": 0.0}),
}

def plans(scene: SimScene) -> list[dict]:
    grid = itertools.product((0.0, 0.02, 0.04), (0.0, 0.6), ((-0.5, 0.5), (-1.2, 1.2)))
    return [plan_for(scene, [th[0], th[1], d, g, math.radians(8.0)]) for d, g, th in grid]


def backends(out: Path) -> None:
    """C vs MJX success labels on the fixed agreement plans, MJX with and without the edge guard."""
    import platform

    import jax
    import mujoco

    scene = SimScene.box((0.06, 0.06, 0.04), 0.1)
    plans = agreement_plans(scene)
    runs = {"mujoco": ("mujoco", PhysicsConfig()), "mjx_guarded": ("mjx", PhysicsConfig()),
            "mjx_unguarded": ("mjx", PhysicsConfig(mjx_capsule_guard=False))}
    labels, detail, timings = {}, {}, {}
    for name, (backend, mc) in runs.items():
        t0 = time.perf_counter()
        res = simulate_batch(plans, scene, backend=backend, physics=mc)
        timings[name] = {"wall_s": time.perf_counter() - t0, **res[0].timings}
        labels[name] = [r.success for r in res]
        detail[name] = [{"success": r.success, "failure": r.failure, "lift_m": r.lift, "slip_m": r.slip, "reason": r.reason,
                         "push_m": r.push, "peak_finger_force_n": r.peak_finger_force, "steps": r.steps} for r in res]
        print(name, sum(labels[name]), "/", len(res), "successes", flush=True)
    agree = {k: sum(a == b for a, b in zip(labels["mujoco"], labels[k], strict=True)) for k in ("mjx_guarded", "mjx_unguarded")}
    for k, n in agree.items():
        print(f"C vs {k}: {n}/{len(plans)} agree")
    out.write_text(json.dumps({
        "benchmark": "sim_fidelity --backends", "scene": "box 60x60x40 mm, 100 g", "n_plans": len(plans),
        "dt": PhysicsConfig().timestep, "agreement": agree, "labels": labels, "detail": detail, "timings": timings,
        "versions": {"jax": jax.__version__, "mujoco": mujoco.__version__}, "machine": platform.platform(),
        "note": "2-core machine shared with other jobs: timings are inflated by load",
    }, indent=1))
    print(f"wrote {out}")


SETTINGS = {
    "baseline (dt 2 ms, Newton 20/10, tol 1e-8)": PhysicsConfig(),
    "islands off (numerically different, physically equal: the chaos floor)": "noisland",
    "dt 4 ms": PhysicsConfig(timestep=0.004),
    "Newton 12 / line search 6": PhysicsConfig(iterations=12, ls_iterations=6),
}
"""Physics settings compared by ``--settings`` (label agreement with the baseline, speed)."""


def settings(out: Path, n_plans: int = 64) -> None:
    """Success labels of cheaper settings against the baseline on random plans, four scenes."""
    import mujoco

    from scoopjax.sim import build_model

    scenes = {"box 60x60x40 100 g": SimScene.box((0.06, 0.06, 0.04), 0.1), "prism r35 h80 12-gon 150 g": SimScene.prism(),
              "heavy box 70x90x60 510 g": SimScene.box((0.07, 0.09, 0.06), 0.51),
              "sphere r40 + wall": SimScene.sphere(wall=0.0)}
    rows = []
    for sname, scene in scenes.items():
        rng = np.random.default_rng(1)
        plans = [plan_for(scene, [rng.uniform(-1.5, 0), rng.uniform(0, 1.5), rng.uniform(0, 0.06), rng.uniform(-3, 3),
                                  rng.uniform(-0.3, 0.3)]) for _ in range(n_plans)]
        base = None
        for vname, mc in SETTINGS.items():
            if mc == "noisland":  # same MJCF, island discovery switched off on the compiled model
                mc = PhysicsConfig()
                m = build_model(scene, None, mc)
                m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
                res = simulate_batch(plans, scene, physics=mc)
                m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
            else:
                res = simulate_batch(plans, scene, physics=mc)
            lab = [r.success for r in res]
            base = lab if base is None else base
            rows.append({"scene": sname, "setting": vname, "successes": sum(lab), "n": n_plans,
                         "agree_with_baseline": sum(a == b for a, b in zip(lab, base, strict=True))})
            print(json.dumps(rows[-1]), flush=True)
    lines = ["| scene | setting | successes | labels equal to baseline |", "|---|---|---|---|"]
    lines += [f"| {r['scene']} | {r['setting']} | {r['successes']}/{r['n']} | {r['agree_with_baseline']}/{r['n']} |" for r in rows]
    out.with_suffix(".md").write_text(
        f"Success labels of {n_plans} random plans (seed 1; d ∈ [0, 60] mm, |α| ≤ 0.3 rad) per scene, C backend, "
        "against the baseline settings. Written by `python benchmarks/sim_fidelity.py --settings`.\n\n"
        + "\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    print("\n".join(lines))


def fingerprint_sets() -> dict[str, tuple[SimScene, list]]:
    """The fixed (scene, plans) sets of ``--fingerprint`` (382 rollouts)."""
    from scoopjax.sim import box_plan

    box = SimScene.box((0.06, 0.06, 0.04), mass=0.1)
    rng = np.random.default_rng(0)  # the plans of benchmarks/bench_sim.py
    sets = {"bench_sim 50 box": (box, [box_plan(box, d=rng.uniform(0, 0.05), gamma=rng.uniform(-3, 3),
                                                alpha=rng.uniform(-0.3, 0.3), theta=(rng.uniform(-1.5, 0), rng.uniform(0, 1.5)))
                                       for _ in range(50)]),
            "agreement_plans 16 box": (box, agreement_plans(box))}
    for sname, scene in {"box": SimScene.box((0.06, 0.06, 0.04), 0.1), "prism": SimScene.prism(),
                         "heavy box": SimScene.box((0.07, 0.09, 0.06), 0.51), "sphere+wall": SimScene.sphere(wall=0.0)}.items():
        rng = np.random.default_rng(1)  # the plans of --settings
        sets[f"settings 64 {sname}"] = (scene, [plan_for(scene, [rng.uniform(-1.5, 0), rng.uniform(0, 1.5), rng.uniform(0, 0.06),
                                                                 rng.uniform(-3, 3), rng.uniform(-0.3, 0.3)]) for _ in range(64)])
    for oname, make in OBJECTS.items():
        scene = make()
        sets[f"grid 12 {oname}"] = (scene, plans(scene))
    return sets


def fingerprint(out: Path) -> None:
    """Outcomes of the fixed sets (labels, lift, slip, events, trajectory hashes) with the C backend."""
    import hashlib

    rows = {}
    for name, (scene, ps) in fingerprint_sets().items():
        res = simulate_batch(ps, scene)
        rows[name] = [{"success": r.success, "lift": r.lift, "slip": r.slip, "reason": r.reason, "failure": r.failure,
                       "push": r.push, "peak_finger_force": r.peak_finger_force, "peak_scoop_force": r.peak_scoop_force,
                       "events": [[e.name, e.time] for e in r.contact_events],
                       "traj_sha1": hashlib.sha1(np.ascontiguousarray(
                           np.c_[r.object_trajectory, r.hand_trajectory, r.wrist_force]).tobytes()).hexdigest()}
                      for r in res]
        print(name, sum(r.success for r in res), "/", len(res), flush=True)
    out.write_text(json.dumps(rows, indent=0))
    print(f"wrote {out}")


def compare(a: Path, b: Path) -> list[str]:
    """Markdown rows: per set, equal labels and fully identical rollouts between two fingerprints."""
    fa, fb = json.loads(a.read_text()), json.loads(b.read_text())
    lines = ["| set | labels equal | identical (labels, lift, slip, events, trajectories) | successes A → B | max abs Δlift (m) | max abs Δslip (m) |",
             "|---|---|---|---|---|---|"]
    for k in fa:
        ra, rb = fa[k], fb[k]
        lab = sum(x["success"] == y["success"] for x, y in zip(ra, rb, strict=True))
        same = sum(x == y for x, y in zip(ra, rb, strict=True))
        dl = max(abs(x["lift"] - y["lift"]) for x, y in zip(ra, rb, strict=True))
        ds = max(abs(x["slip"] - y["slip"]) for x, y in zip(ra, rb, strict=True))
        lines.append(f"| {k} | {lab}/{len(ra)} | {same}/{len(ra)} | {sum(x['success'] for x in ra)} → "
                     f"{sum(y['success'] for y in rb)} | {dl:.2g} | {ds:.2g} |")
    print("\n".join(lines))
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", action="store_true", help="compare C MuJoCo and MJX labels instead")
    ap.add_argument("--settings", action="store_true", help="compare cheaper physics settings' labels instead")
    ap.add_argument("--fingerprint", metavar="OUT", help="write the outcomes of the fixed sets to OUT (JSON)")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two --fingerprint files")
    args = ap.parse_args()
    if args.fingerprint:
        fingerprint(Path(args.fingerprint))
        return
    if args.compare:
        compare(Path(args.compare[0]), Path(args.compare[1]))
        return
    if args.backends:
        backends(Path(__file__).parent / "results" / "sim_fidelity_backends.json")
        return
    if args.settings:
        settings(Path(__file__).parent / "results" / "sim_fidelity_settings")
        return
    rows = {}
    t0 = time.time()
    from scoopjax.model.hand import HandParams

    for vname, (mkw, ckw, skw) in VARIANTS.items():
        for oname, make in OBJECTS.items():
            scene_kw = dict(skw)
            hand = HandParams(**scene_kw.pop("hand", {}))
            scene = make(**scene_kw)
            cfg = ControllerConfig(**ckw)
            res = simulate_batch(plans(scene), scene, physics=PhysicsConfig(**mkw), cfg=cfg, hand=hand)
            rows[(vname, oname)] = rollout_stats(res, scene.mass)
            print(vname, "|", oname, json.dumps(rows[(vname, oname)]), flush=True)
    objs = list(OBJECTS)
    lines = ["| variant | " + " | ".join(objs) + " |", "|---|" + "---|" * len(objs)]
    cell = lambda r: (f"{r['successes']}/{r['n']} (push {r['median_push_mm']:.0f} mm, F {r['median_peak_finger_per_weight']:.1f}×w, "
                      f"no finger {r['caught_without_fingers']})")
    for v in VARIANTS:
        lines.append(f"| {v} | " + " | ".join(cell(rows[(v, o)]) for o in objs) + " |")
    out = Path(__file__).parent / "results" / "sim_fidelity_table.md"
    out.write_text("Successes out of 12 plans (d ∈ {0, 20, 40} mm × γ ∈ {0, 0.6} rad × θ ∈ {±0.5, ±1.2} rad,"
                   " α = 8°), C backend, dt 2 ms; in brackets the median push during the slide, the median peak finger"
                   " contact force over the object's weight, and the lifted-without-fingers count.\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"{time.time() - t0:.0f} s; wrote {out}")
    (out.with_suffix(".json")).write_text(json.dumps({f"{v} | {o}": n for (v, o), n in rows.items()}, indent=1))


def rollout_stats(res, mass: float) -> dict:
    """Successes, failure kinds and the median push (mm) and peak forces (× weight) of a list of ``SimResult``."""
    w = 9.81 * mass
    med = lambda v: float(np.median(v)) if len(v) else float("nan")
    push = [1e3 * r.push for r in res if np.isfinite(r.push)]
    ff = [r.peak_finger_force / w for r in res if r.peak_finger_force > 0]
    fs = [r.peak_scoop_force / w for r in res if r.peak_scoop_force > 0]
    kinds = {k: sum(r.failure == k for r in res) for k in sorted({r.failure for r in res} - {""})}
    return {"successes": int(sum(r.success for r in res)), "n": len(res), "median_push_mm": med(push),
            "median_peak_finger_per_weight": med(ff), "median_peak_scoop_per_weight": med(fs),
            "caught_without_fingers": kinds.get("caught_without_fingers", 0), "failures": kinds,
            "start_collisions": int(sum(bool(r.start_collisions) for r in res))}


if __name__ == "__main__":
    main()
