"""Physical-fidelity study: which execution/model changes let round, heavy and short objects be grasped.

Runs a fixed grid of 12 hand-chosen plans per object under each variant with the C backend and
writes the success counts to ``benchmarks/results/sim_fidelity_table.md`` (the narrative lives in
``benchmarks/results/sim_fidelity.md``).

    python benchmarks/sim_fidelity.py              # the variant table (C backend)
    python benchmarks/sim_fidelity.py --backends   # C vs MJX success labels on ``agreement_plans``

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

from scoopjax.sim import ControllerConfig, ModelConfig, SimScene, agreement_plans, plan_for, simulate_batch

OBJECTS = {
    "box 60x60x40 100 g": lambda **kw: SimScene.box((0.06, 0.06, 0.04), 0.1, **kw),
    "sphere r40 200 g (apple)": lambda **kw: SimScene.sphere(0.04, 0.2, **kw),
    "lying capsule r20 L160 120 g": lambda **kw: SimScene.capsule(0.02, 0.12, 0.12, **kw),
    "heavy box 70x90x60 510 g": lambda **kw: SimScene.box((0.07, 0.09, 0.06), 0.51, **kw),
    "short box 80x40x20 60 g": lambda **kw: SimScene.box((0.08, 0.04, 0.02), 0.06, **kw),
}

VARIANTS = {
    "baseline": ({}, {}, {}),
    "slow slide (1.6 s)": ({}, {"t_slide": 1.6}, {}),
    "finger pre-flexion 0.03": ({}, {"preflex": 0.03}, {}),
    "finger pre-flexion 0.06": ({}, {"preflex": 0.06}, {}),
    "soft object contact (solref 0.05)": ({"object_solref": (0.05, 1.0)}, {}, {}),
    "scoop friction 0.1": ({"scoop_friction": 0.1}, {}, {}),
    "larger press (25 mm, 10 N)": ({}, {"press_depth": 0.025}, {}),
    "wall backstop": ({}, {}, {"wall": 0.0}),
    "wall + slow + pre-flexion 0.03": ({}, {"t_slide": 1.6, "preflex": 0.03}, {"wall": 0.0}),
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
    runs = {"mujoco": ("mujoco", ModelConfig()), "mjx_guarded": ("mjx", ModelConfig()),
            "mjx_unguarded": ("mjx", ModelConfig(mjx_capsule_guard=False))}
    labels, detail, timings = {}, {}, {}
    for name, (backend, mc) in runs.items():
        t0 = time.perf_counter()
        res = simulate_batch(plans, scene, backend=backend, model_cfg=mc)
        timings[name] = {"wall_s": time.perf_counter() - t0, **res[0].timings}
        labels[name] = [r.success for r in res]
        detail[name] = [{"success": r.success, "lift_m": r.lift, "slip_m": r.slip, "reason": r.reason} for r in res]
        print(name, sum(labels[name]), "/", len(res), "successes", flush=True)
    agree = {k: sum(a == b for a, b in zip(labels["mujoco"], labels[k])) for k in ("mjx_guarded", "mjx_unguarded")}
    for k, n in agree.items():
        print(f"C vs {k}: {n}/{len(plans)} agree")
    out.write_text(json.dumps({
        "benchmark": "sim_fidelity --backends", "scene": "box 60x60x40 mm, 100 g", "n_plans": len(plans),
        "dt": ModelConfig().timestep, "agreement": agree, "labels": labels, "detail": detail, "timings": timings,
        "versions": {"jax": jax.__version__, "mujoco": mujoco.__version__}, "machine": platform.platform(),
        "note": "2-core machine shared with other jobs: timings are inflated by load",
    }, indent=1))
    print(f"wrote {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", action="store_true", help="compare C MuJoCo and MJX labels instead")
    args = ap.parse_args()
    if args.backends:
        backends(Path(__file__).parent / "results" / "sim_fidelity_backends.json")
        return
    rows = {}
    t0 = time.time()
    for vname, (mkw, ckw, skw) in VARIANTS.items():
        for oname, make in OBJECTS.items():
            scene = make(**skw)
            cfg = ControllerConfig(**ckw)
            res = simulate_batch(plans(scene), scene, model_cfg=ModelConfig(**mkw), cfg=cfg)
            rows[(vname, oname)] = sum(r.success for r in res)
            print(vname, "|", oname, rows[(vname, oname)], "/", len(res), flush=True)
    objs = list(OBJECTS)
    lines = ["| variant | " + " | ".join(objs) + " |", "|---|" + "---|" * len(objs)]
    for v in VARIANTS:
        lines.append(f"| {v} | " + " | ".join(f"{rows[(v, o)]}/12" for o in objs) + " |")
    out = Path(__file__).parent / "results" / "sim_fidelity_table.md"
    out.write_text("Successes out of 12 plans (d ∈ {0, 20, 40} mm × γ ∈ {0, 0.6} rad × θ ∈ {±0.5, ±1.2} rad,"
                   " α = 8°), C backend, dt 2 ms.\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"{time.time() - t0:.0f} s; wrote {out}")
    (out.with_suffix(".json")).write_text(json.dumps({f"{v} | {o}": n for (v, o), n in rows.items()}, indent=1))


if __name__ == "__main__":
    main()
