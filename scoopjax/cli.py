"""The ``scoopjax`` command line: ``demo``, ``plan``, ``simulate``, ``grasp``.

Degrees and millimetres appear only here, in printed summaries and JSON (labelled fields).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

DEMO_OBJECT = "chips_can"


def _summary(plan, name: str = "object") -> str:
    d = plan.to_dict()
    kinds = ", ".join(d["contact_kinds"]) or "none"
    return "\n".join(
        [
            f"plan for {name}:",
            f"  θR = {d['theta_r_deg']:8.2f} deg    θL = {d['theta_l_deg']:8.2f} deg",
            f"  d  = {d['d_mm']:8.2f} mm     γ  = {d['gamma_deg']:8.2f} deg    α = {d['alpha_deg']:7.2f} deg",
            f"  fitness = {d['fitness']:.4f}   GII = {d['gii']:.5f}   A_scoop/A_tot = {d['area_ratio']:.3f}",
            f"  contacts: {kinds}",
            f"  generations: {d['generations']}, evaluations: {d['evaluations']}",
        ]
    )


def _write_outputs(cloud, plan, json_out, png_out, extra=None):
    from scoopjax import io, viz

    if json_out:
        d = plan.to_dict()
        if extra:
            d.update(extra)
        io.write_json(json_out, d)
        print(f"wrote {json_out}")
    if png_out:
        fig = viz.plot_plan(cloud, plan)
        viz.save(fig, png_out)
        print(f"wrote {png_out}")


def cmd_demo(args) -> int:
    """``scoopjax demo``: plan for a built-in object on a table, print the plan, write JSON and PNG.

    Plans twice (to report the compile and the warm time) with the default settings, writes
    ``demo_plan.json`` and ``demo_plan.png`` into ``args.out`` and, with ``--simulate``, executes
    the plan in C MuJoCo.

    Args:
      args: the parsed ``demo`` arguments (``object``, ``points``, ``objective``, ``seed``,
        ``out``, ``simulate``; see :func:`build_parser`).

    Returns:
      0.

    Raises:
      ValueError: an unknown object name (``main`` prints it and returns 1).

    Example:
      >>> args = build_parser().parse_args(["demo", "--points", "512"])
      >>> args.func is cmd_demo, args.object, args.points, args.out
      (True, 'chips_can', 512, 'scoopjax_demo')
      >>> cmd_demo(build_parser().parse_args(["demo", "--object", "teapot"]))
      Traceback (most recent call last):
      ...
      ValueError: unknown object 'teapot'; known objects: ...
    """
    import jax

    import scoopjax
    from scoopjax import objects, scene

    obj = args.object
    cloud = scene.sample_cloud(jax.random.key(args.seed), obj, args.points)
    print(f"demo: planning a scoop grasp of the built-in '{obj}' ({objects.load(obj).mass_kg * 1e3:.0f} g) on a table")
    t0 = time.perf_counter()
    p = scoopjax.plan(cloud, [0.0, 0.0, 1.0], key=jax.random.key(args.seed), objective=args.objective)
    jax.block_until_ready(p)
    t1 = time.perf_counter()
    p = scoopjax.plan(cloud, [0.0, 0.0, 1.0], key=jax.random.key(args.seed), objective=args.objective)
    jax.block_until_ready(p)
    t2 = time.perf_counter()
    print(_summary(p, obj))
    print(f"  first call (with compile) {t1 - t0:.1f} s, warm call {1e3 * (t2 - t1):.0f} ms")
    out = Path(args.out)
    _write_outputs(cloud, p, out / "demo_plan.json", out / "demo_plan.png")
    if args.simulate:
        from scoopjax import sim

        r = sim.simulate(p, sim.SimScene.from_object(obj))
        print(f"  simulated execution (C MuJoCo): {'SUCCESS' if r.success else 'FAILURE'} ({r.reason})")
    return 0


def cmd_plan(args) -> int:
    """``scoopjax plan FILE``: plan for an object cloud or mesh file and print the plan.

    ``--gamma-range`` (deg) and ``--d-range`` (mm) narrow the default bounds; ``--json`` and
    ``--png`` write the plan (SI fields plus labelled ``_deg`` / ``_mm`` ones) and a picture.

    Args:
      args: the parsed ``plan`` arguments (``file``, ``plane_normal`` (3,) in the file's frame,
        ``objective``, ``seed``, ``scale``, ``gamma_range``, ``d_range``, ``json``, ``png``).

    Returns:
      0.

    Raises:
      ValueError: an unreadable file or invalid inputs, checked before anything compiles.

    Example:
      >>> import os, tempfile, numpy as np
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     path = os.path.join(tmp, "ball.npy")
      ...     np.save(path, 0.03 * np.random.default_rng(0).normal(size=(100, 3)))
      ...     args = build_parser().parse_args(["plan", path, "--plane-normal", "0", "0", "0"])
      ...     cmd_plan(args)
      Traceback (most recent call last):
      ...
      ValueError: plane_normal is zero: give the sliding plane's normal (unit vector)
    """
    import jax

    import scoopjax
    from scoopjax import io

    cloud = io.load_points(args.file, scale=args.scale)
    bounds = None
    if args.gamma_range or args.d_range:
        bounds = scoopjax.Bounds.default()
        if args.gamma_range:
            bounds = bounds.narrowed(gamma=tuple(np.radians(args.gamma_range)))
        if args.d_range:
            if max(abs(v) for v in args.d_range) > 1000.0:
                raise ValueError(f"--d-range {args.d_range} mm exceeds 1000 mm (it takes millimetres)")
            bounds = bounds.narrowed(d=tuple(np.asarray(args.d_range) * 1e-3))
    p = scoopjax.plan(
        cloud, args.plane_normal, key=jax.random.key(args.seed), objective=args.objective, bounds=bounds
    )
    print(_summary(p, Path(args.file).name))
    _write_outputs(cloud, p, args.json, args.png)
    return 0


def cmd_simulate(args) -> int:
    """``scoopjax simulate PLAN.json``: execute a plan in MuJoCo and print SUCCESS or FAILURE.

    Args:
      args: the parsed ``simulate`` arguments (``plan`` file, ``object``, ``scene`` (``table`` or
        ``wall``), ``pose``, ``backend`` (``mujoco`` or ``mjx``), optional ``video`` path).

    Returns:
      0 when the object was lifted, 2 when the execution failed.

    Raises:
      ValueError: an unreadable plan file or an invalid plan.

    Example:
      >>> import json, os, tempfile
      >>> from scoopjax import sim
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     path = os.path.join(tmp, "plan.json")
      ...     with open(path, "w") as f:
      ...         json.dump(sim.box_plan(sim.SimScene.from_object("box")), f)
      ...     cmd_simulate(build_parser().parse_args(["simulate", path, "--object", "box"]))
      SUCCESS
      0
    """
    from scoopjax import sim

    try:
        d = json.loads(Path(args.plan).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{args.plan}: not a readable plan JSON ({e})") from None
    wall = {"table": None, "wall": 0.0}[args.scene]
    sc = sim.SimScene.from_object(args.object, pose=args.pose, wall=wall)
    r = sim.simulate(d, sc, backend=args.backend)
    print(f"{'SUCCESS' if r.success else 'FAILURE'}" + (f": {r.reason}" if r.reason else ""))
    if args.video:
        from scoopjax.sim import render

        print(f"wrote {render.render_video(d, sc, args.video, result=r)}")
    return 0 if r.success else 2


def cmd_grasp(args) -> int:
    """``scoopjax grasp SCENE``: segment a scene, plan on each candidate plane, keep the best plan.

    ``SCENE`` is a scene cloud file (segmented from ``--viewpoint``) or a built-in scene
    ``KIND:OBJECT`` rendered with a seeded camera; ``--plane`` picks ``auto`` (all candidates),
    a plane kind or an index. Planning on one candidate plane, the other candidates are obstacle
    planes for the hand. The best plan is printed and written to ``--json`` and ``--png``.

    Args:
      args: the parsed ``grasp`` arguments (``scene``, ``plane``, ``viewpoint`` (3,) in m,
        ``seed``, ``json``, ``png``).

    Returns:
      0.

    Raises:
      ValueError: a bad scene name, no candidate plane, or no candidate of the asked kind/index.

    Example:
      >>> args = build_parser().parse_args(["grasp", "table:apple", "--plane", "wall"])
      >>> cmd_grasp(args)  # an apple on a table: the only candidate plane is the table
      Traceback (most recent call last):
      ...
      ValueError: no candidate plane of kind 'wall'; candidates: table
    """
    import jax

    import scoopjax
    from scoopjax import scene as scene_lib, segment

    src = args.scene
    if Path(src).exists():
        from scoopjax import io

        cloud = io.load_points(src)
        viewpoint = np.asarray(args.viewpoint, float)
        seg = segment.segment(cloud, viewpoint)
    else:
        kind, _, obj = src.partition(":")
        makers = {"table": scene_lib.table_scene, "wall": scene_lib.wall_scene,
                  "object": scene_lib.object_scene, "box": scene_lib.box_scene}
        if kind not in makers or not obj:
            raise ValueError(f"scene {src!r}: give a file or KIND:OBJECT with KIND in {sorted(makers)}")
        sc = scene_lib.render(jax.random.key(args.seed), makers[kind](obj))
        seg = segment.segment_scene(sc)
    planes = list(seg.candidates)
    if not planes:
        raise ValueError("no candidate sliding plane touches the object")
    if args.plane != "auto":
        if args.plane.isdigit():
            if int(args.plane) >= len(planes):
                raise ValueError(f"plane index {args.plane} out of range: {len(planes)} candidate plane(s)")
            planes = [planes[int(args.plane)]]
        else:
            kinds = sorted({pl.kind for pl in planes})
            planes = [pl for pl in planes if pl.kind == args.plane]
            if not planes:
                raise ValueError(f"no candidate plane of kind {args.plane!r}; candidates: {', '.join(kinds)}")
    cloud = seg.object_cloud
    best = None
    for i, pl in enumerate(planes):
        # The other surfaces the object touches bound the hand: its fingers, scoop and palm must
        # stay on their free (object) side while sliding on this one.
        others = [[*q.normal, q.offset] for q in seg.candidates if q is not pl]
        p = scoopjax.plan(cloud, pl.normal, key=jax.random.key(args.seed), obstacles=others or None)
        print(f"plane {i} ({pl.kind}, {pl.evidence} contact): normal {np.round(pl.normal, 3).tolist()}, "
              f"fitness {float(p.fitness):.4f}")
        if best is None or float(p.fitness) > float(best[1].fitness):
            best = (pl, p)
    pl, p = best
    print(_summary(p, f"scene object (plane: {pl.kind})"))
    _write_outputs(cloud, p, args.json, args.png,
                   extra={"sliding_plane": pl.kind, "sliding_plane_normal": [float(c) for c in pl.normal],
                          "sliding_plane_offset": float(pl.offset), "sliding_plane_evidence": pl.evidence})
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``scoopjax`` command line (sub-commands demo, plan, simulate, grasp).

    Each sub-command stores its handler in ``func``. Degrees and millimetres are accepted only
    where the option says so (``--gamma-range`` deg, ``--d-range`` mm); the rest is SI.

    Returns:
      An ``argparse.ArgumentParser``.

    Example:
      >>> args = build_parser().parse_args(["plan", "mug.ply", "--plane-normal", "0", "0", "1",
      ...                                   "--d-range", "0", "40"])
      >>> args.func is cmd_plan, args.plane_normal, args.d_range, args.objective
      (True, [0.0, 0.0, 1.0], [0.0, 40.0], 'fo2')
    """
    ap = argparse.ArgumentParser(prog="scoopjax", description="Grasp planning for the Soft ScoopGripper.")
    sub = ap.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="plan for a built-in object on a table, print it and draw it")
    d.add_argument("--object", default=DEMO_OBJECT, help=f"built-in object (default {DEMO_OBJECT})")
    d.add_argument("--points", type=int, default=2048, help="surface samples of the object")
    d.add_argument("--objective", choices=("fo1", "fo2"), default="fo2")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", default="scoopjax_demo", help="folder for demo_plan.json and demo_plan.png")
    d.add_argument("--simulate", action="store_true", help="also execute the plan in MuJoCo")
    d.set_defaults(func=cmd_demo)

    p = sub.add_parser("plan", help="plan for an object cloud or mesh file")
    p.add_argument("file", help="cloud (.ply .pcd .xyz .txt .csv .npy) or mesh (.obj .stl .ply) in metres")
    p.add_argument("--plane-normal", nargs=3, type=float, required=True, metavar=("NX", "NY", "NZ"),
                   help="sliding-plane normal in the file's frame, pointing toward the object")
    p.add_argument("--objective", choices=("fo1", "fo2"), default="fo2")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scale", type=float, default=1.0, help="coordinate scale (1e-3 for a file in mm)")
    p.add_argument("--gamma-range", nargs=2, type=float, metavar=("LO_DEG", "HI_DEG"), help="γ bounds (deg)")
    p.add_argument("--d-range", nargs=2, type=float, metavar=("LO_MM", "HI_MM"), help="d bounds (mm)")
    p.add_argument("--json", help="write the plan as JSON (SI fields plus _deg/_mm fields)")
    p.add_argument("--png", help="write a 3D picture of the plan")
    p.set_defaults(func=cmd_plan)

    s = sub.add_parser("simulate", help="execute a plan JSON in MuJoCo")
    s.add_argument("plan", help="plan JSON written by 'scoopjax plan --json'")
    s.add_argument("--object", required=True, help="built-in object name")
    s.add_argument("--scene", choices=("table", "wall"), default="table",
                   help="the object alone on a table, or touching a wall beyond it")
    s.add_argument("--pose", default="default", help="rest pose of the object (see scoopjax.objects)")
    s.add_argument("--backend", choices=("mujoco", "mjx"), default="mujoco")
    s.add_argument("--video", help="write a video (MP4, or GIF without imageio-ffmpeg)")
    s.set_defaults(func=cmd_simulate)

    g = sub.add_parser("grasp", help="segment a scene, plan on each candidate plane, keep the best")
    g.add_argument("scene", help="scene cloud file, or a built-in scene KIND:OBJECT (table:apple, wall:banana, object:candy_tube, box:box)")
    g.add_argument("--plane", default="auto", help="auto, a plane kind (table, wall, ...) or an index")
    g.add_argument("--viewpoint", nargs=3, type=float, default=(0.0, 0.0, 0.0), help="camera position for a scene file (m)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--json", default="grasp_plan.json")
    g.add_argument("--png", default="grasp_plan.png")
    g.set_defaults(func=cmd_grasp)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``scoopjax`` console script.

    Parses ``argv``, exposes one JAX CPU device per core (when JAX has not started yet) and runs
    the sub-command; a ``ValueError`` is printed to stderr as ``scoopjax CMD: error: ...``.

    Args:
      argv: the arguments after the program name (default ``sys.argv[1:]``).

    Returns:
      The exit status: 0 on success, 1 on a user error, 2 when a simulated execution failed.

    Example:
      >>> import contextlib, sys
      >>> with contextlib.redirect_stderr(sys.stdout):
      ...     main(["grasp", "shelf:apple"])
      scoopjax grasp: error: scene 'shelf:apple': give a file or KIND:OBJECT with KIND in ['box', 'object', 'table', 'wall']
      1
    """
    args = build_parser().parse_args(argv)
    # One JAX CPU device per core, so batched work is split over all of them (scoopjax.parallel);
    # a no-op when JAX is already running (tests, notebooks) or has an accelerator.
    from scoopjax import parallel

    parallel.use_all_cpu_cores()
    try:
        return int(args.func(args) or 0)
    except ValueError as e:
        print(f"scoopjax {args.command}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
