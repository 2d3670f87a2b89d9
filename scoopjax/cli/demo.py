"""``scoopjax demo``: plan for a built-in object on a table, print the plan, write JSON and PNG."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from scoopjax.cli.format import EXIT_NO_GRASP, EXIT_OK, EXIT_SIM_FAILED, sim_line, summary, write_outputs

DEMO_OBJECT = "metal_bowl"
"""The demo's object: the one the simulated Exp. 1 grasps in 10 of 10 trials (``benchmarks/results/table3_success.md``);
the chips can, the demo's object before the closed-loop physics, is grasped in 5 of 10 and its demo plan fails."""


def add_parser(sub) -> argparse.ArgumentParser:
    """``scoopjax demo``'s parser, added to ``sub`` (``add_subparsers()``'s result); its handler,
    :func:`run`, is in ``func``.

    Example:
      >>> ap = argparse.ArgumentParser(); d = add_parser(ap.add_subparsers())
      >>> a = ap.parse_args(["demo", "--seed", "2"]); a.object, a.seed, a.func is run
      ('metal_bowl', 2, True)
    """
    d = sub.add_parser("demo", help="plan for a built-in object on a table, print it and draw it")
    d.add_argument("--object", default=DEMO_OBJECT, help=f"built-in object (default {DEMO_OBJECT}; see 'scoopjax objects')")
    d.add_argument("--points", type=int, default=2048, help="surface samples of the object")
    d.add_argument("--objective", choices=("fo1", "fo2"), default="fo2", help="planning objective (default fo2, the paper's)")
    d.add_argument("--seed", type=int, default=0, help="seed of the object's samples and of the search (default 0)")
    d.add_argument("--out", default="scoopjax_demo",
                   help="folder for demo_plan.json and demo_plan.png (default ./scoopjax_demo; the demo prints it)")
    d.add_argument("--simulate", action="store_true", help="also execute the plan in MuJoCo")
    d.set_defaults(func=run)
    return d


def run(args) -> int:
    """``scoopjax demo``: plan for a built-in object on a table, print the plan, write JSON and PNG.

    Plans twice (to report the compile and the warm time) with the default settings, writes
    ``demo_plan.json`` and ``demo_plan.png`` into ``args.out`` (it says where, as an absolute
    path, before it plans) and, with ``--simulate``, executes the plan in C MuJoCo.

    Args:
      args: the parsed ``demo`` arguments (``object``, ``points``, ``objective``, ``seed``,
        ``out``, ``simulate``; see :func:`add_parser`).

    Returns:
      0, 3 when the model found no grasp, 4 when the simulated execution failed.

    Raises:
      ValueError: an unknown object name (``main`` prints it and returns 1).

    Example:
      >>> from scoopjax.cli import build_parser
      >>> args = build_parser().parse_args(["demo", "--points", "512"])
      >>> args.func is run, args.object, args.points, args.out
      (True, 'metal_bowl', 512, 'scoopjax_demo')
      >>> run(build_parser().parse_args(["demo", "--object", "teapot"]))
      Traceback (most recent call last):
      ...
      ValueError: unknown object 'teapot'; known objects: ...
    """
    import jax

    import scoopjax
    from scoopjax.data import objects
    from scoopjax.data import synthetic as scene

    obj = args.object
    cloud = scene.sample_cloud(jax.random.key(args.seed), obj, args.points)
    out = Path(args.out)
    print(f"demo: planning a scoop grasp of the built-in '{obj}' ({objects.load(obj).mass_kg * 1e3:.0f} g) on a table")
    print(f"demo: writes demo_plan.json and demo_plan.png into {out.resolve()} (another folder: --out DIR)", flush=True)
    t0 = time.perf_counter()
    p = scoopjax.plan(cloud, [0.0, 0.0, 1.0], key=jax.random.key(args.seed), objective=args.objective)
    jax.block_until_ready(p)
    t1 = time.perf_counter()
    p = scoopjax.plan(cloud, [0.0, 0.0, 1.0], key=jax.random.key(args.seed), objective=args.objective)
    jax.block_until_ready(p)
    t2 = time.perf_counter()
    print(summary(p, obj))
    print(f"  first call (with compile or cache load) {t1 - t0:.1f} s, warm call {1e3 * (t2 - t1):.0f} ms")
    write_outputs(cloud, p, out / "demo_plan.json", out / "demo_plan.png")
    code = EXIT_OK if bool(p.grasp_found) else EXIT_NO_GRASP
    if args.simulate:
        from scoopjax import sim

        r = sim.simulate(p, sim.SimScene.from_object(obj))
        print(sim_line(r))
        if not r.success:
            code = EXIT_SIM_FAILED
    return code
