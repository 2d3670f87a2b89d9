"""The ``scoopjax`` command line: ``demo``, ``plan``, ``simulate``, ``grasp``, ``objects``, ``view``.

Degrees and millimetres appear only here, in printed summaries and JSON (labelled fields).

Exit codes (the one place they are defined; the README's table copies it):

====  ==========================================================================================
0     success: a grasp was found (and, with ``--simulate``, the simulated execution lifted it)
1     bad input: a file or option value is wrong; one line on stderr names it and the fix
2     usage error: unknown option, missing argument (argparse)
3     no grasp found: the model found no grasp (infeasible, no finger contact, zero fitness);
      the plan is still printed and written, marked ``"grasp_found": false``
4     simulation failed: the plan was executed in physics and the object was not lifted and held
      (with ``--verify``: no candidate lifted the cloud model in the verifier's simulation)
====  ==========================================================================================

With several input files the exit code is the most serious one over the files, in the order
1 > 4 > 3 > 0; every file is still planned. JAX's persistent compilation cache is on for every
command (``scoopjax.cache``: ``SCOOPJAX_CACHE_DIR`` moves it, ``SCOOPJAX_CACHE_DIR=off`` disables
it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

DEMO_OBJECT = "metal_bowl"
"""The demo's object: the one the simulated Exp. 1 grasps in 10 of 10 trials (``benchmarks/results/table3_success.md``);
the chips can, the demo's object before the closed-loop physics, is grasped in 5 of 10 and its demo plan fails."""

EXIT_OK = 0
"""A grasp was found (and, when simulated, the execution succeeded)."""
EXIT_BAD_INPUT = 1
"""A file or option value is wrong (one line on stderr says which and how to fix it)."""
EXIT_USAGE = 2
"""argparse's usage error."""
EXIT_NO_GRASP = 3
"""The model found no grasp (the plan is written, marked ``grasp_found: false``)."""
EXIT_SIM_FAILED = 4
"""The simulated execution did not lift and hold the object."""
_SEVERITY = (EXIT_OK, EXIT_NO_GRASP, EXIT_SIM_FAILED, EXIT_BAD_INPUT)


def worst(codes: list[int]) -> int:
    """The most serious of several exit codes (1 > 4 > 3 > 0).

    Args:
      codes: exit codes of the files of one call.

    Returns:
      The code to exit with (0 for an empty list).

    Example:
      >>> worst([0, 3, 0]), worst([3, 4]), worst([4, 1, 0]), worst([])
      (3, 4, 1, 0)
    """
    return max(codes, key=_SEVERITY.index, default=EXIT_OK)


def _err(command: str, msg: str) -> None:
    print(f"scoopjax {command}: error: {msg}", file=sys.stderr)


# --------------------------------------------------------------------------------------------
# Summaries and outputs
# --------------------------------------------------------------------------------------------


def _verdict(d: dict) -> str:
    if d["grasp_found"]:
        return "GRASP FOUND"
    return f"NO GRASP FOUND ({d['no_grasp_reason']}): do not execute this plan"


def _summary(plan, name: str = "object") -> str:
    """The printed block of one plan: verdict, x in degrees and mm, scores, contacts, search."""
    d = plan.to_dict()
    kinds = ", ".join(d["contact_kinds"]) or "none"
    init = d["initial_best_fitness"]
    search = f"  search: {d['generations']} generations, {d['evaluations']} evaluations; best fitness {d['fitness']:.4f}"
    if init is not None:
        search += f", initial population {init:.4f} (improvement {d['improvement_over_initial']:+.4f})"
    return "\n".join(
        [
            f"plan for {name}: {_verdict(d)}",
            f"  θR = {d['theta_r_deg']:8.2f} deg    θL = {d['theta_l_deg']:8.2f} deg",
            f"  d  = {d['d_mm']:8.2f} mm     γ  = {d['gamma_deg']:8.2f} deg    α = {d['alpha_deg']:7.2f} deg",
            f"  fitness = {d['fitness']:.4f}   GII = {d['gii']:.5f}   A_scoop/A_tot = {d['area_ratio']:.3f}",
            f"  contacts: {kinds}",
            search,
        ]
    )


def _one_line(plan, name: str) -> str:
    d = plan.to_dict()
    return (f"{name}: {'grasp' if d['grasp_found'] else 'NO GRASP (' + d['no_grasp_reason'] + ')'}, "
            f"fitness {d['fitness']:.4f}, {d['generations']} generations, "
            f"improvement {d['improvement_over_initial']:+.4f}")


def _candidates_table(cands) -> str:
    rows = ["  rank  fitness  grasp  θR(deg)  θL(deg)   d(mm)  γ(deg)  α(deg)"]
    for i, d in enumerate(cands.to_dict()):
        rows.append(f"  {i + 1:4d}  {d['fitness']:7.4f}  {'yes' if d['grasp_found'] else 'no ':>5}  "
                    f"{d['theta_r_deg']:7.1f}  {d['theta_l_deg']:7.1f}  {d['d_mm']:6.1f}  "
                    f"{d['gamma_deg']:6.1f}  {d['alpha_deg']:6.1f}")
    return "\n".join(rows)


def _write_outputs(cloud, plan, json_out, png_out, extra=None, *, candidates=None, obstacles=None,
                   trajectory_out=None, up=(0.0, 0.0, 1.0)):
    from scoopjax import io, viz

    if json_out:
        d = plan.to_dict()
        if extra:
            d.update(extra)
        if candidates is not None:
            d["candidates"] = candidates.to_dict()
        io.write_json(json_out, d)
        print(f"wrote {json_out}")
    if png_out:
        import matplotlib

        matplotlib.use("Agg")  # files only: no display needed
        import matplotlib.pyplot as plt

        fig = viz.plot_report(cloud, plan, obstacles=obstacles)
        viz.save(fig, str(png_out))
        plt.close(fig)
        print(f"wrote {png_out}")
    if trajectory_out:
        from scoopjax.workflows import trajectory

        io.write_json(trajectory_out, trajectory.from_plan(plan, cloud, up=up))
        print(f"wrote {trajectory_out}")


def _sim_line(r) -> str:
    return f"  simulated execution (C MuJoCo): {'SUCCESS' if r.success else 'FAILURE'}" + (f" ({r.reason})" if r.reason else "")


# --------------------------------------------------------------------------------------------
# Planning options shared by plan (and the lead's dataset command)
# --------------------------------------------------------------------------------------------


def add_planning_options(p: argparse.ArgumentParser) -> None:
    """Add the options that configure ``scoopjax.plan`` to a sub-command's parser.

    Args:
      p: the sub-command's parser (see :func:`planning_kwargs` for how they are read).

    Example:
      >>> ap = argparse.ArgumentParser()
      >>> add_planning_options(ap)
      >>> a = ap.parse_args(["--obstacle", "1", "0", "0", "0.1", "0", "0", "--points", "256"])
      >>> a.obstacle, a.points
      ([[1.0, 0.0, 0.0, 0.1, 0.0, 0.0]], 256)
    """
    p.add_argument("--objective", choices=("fo1", "fo2"), default="fo2",
                   help="planning objective: fo2 (the paper's, default) or fo1")
    p.add_argument("--seed", type=int, default=0, help="PRNG seed of the search (default 0)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--plane-offset", type=float, metavar="C",
                   help="sliding plane n·p = C (m); default: the plane through the cloud's lowest point along n")
    g.add_argument("--plane-point", nargs=3, type=float, metavar=("PX", "PY", "PZ"),
                   help="a point of the sliding plane (m), instead of --plane-offset")
    p.add_argument("--reference-axis", nargs=3, type=float, metavar=("AX", "AY", "AZ"),
                   help="world axis that fixes γ = 0 (e.g. toward the robot base)")
    p.add_argument("--obstacle", nargs=6, type=float, action="append", metavar=("NX", "NY", "NZ", "PX", "PY", "PZ"),
                   help="a plane the hand must stay on the free side of: normal toward the free side, a point "
                        "(m); repeatable (e.g. the table for a wall plan)")
    p.add_argument("--gamma-range", nargs=2, type=float, metavar=("LO_DEG", "HI_DEG"), help="γ bounds (deg)")
    p.add_argument("--d-range", nargs=2, type=float, metavar=("LO_MM", "HI_MM"), help="d bounds (mm)")
    p.add_argument("--points", type=int, default=1024, help="points of the planning model (default 1024)")
    p.add_argument("--population", type=int, default=50, help="search population per generation (default 50)")
    p.add_argument("--generations", type=int, default=10, help="most generations of the search (default 10)")
    p.add_argument("--thorough", action="store_true",
                   help="a 4x larger search (population 200, all 10 generations; SearchConfig.thorough): "
                        "0.977 instead of 0.889 of a strong optimum on Table I, ~4x the time")
    p.add_argument("--algorithm", choices=("ga", "cma_es", "de", "pso", "simple_ga"), default="ga",
                   help="search algorithm (default: the paper's GA)")
    p.add_argument("--refine", action="store_true", help="refine the GA's best x by gradient steps on a surrogate")
    p.add_argument("--robust", action="store_true", help="plan on the fitness averaged over pose/cloud perturbations")
    p.add_argument("--top-k", type=int, metavar="K", help="also report the K best distinct candidates (ranked)")


def planning_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of ``scoopjax.plan`` from the options of :func:`add_planning_options`.

    Converts degrees and millimetres to SI and checks values before anything compiles.

    Args:
      args: the parsed options.

    Returns:
      dict with ``objective``, ``bounds``, ``config``, ``search``, ``plane_offset``,
      ``reference_axis`` and ``obstacles`` (the key and ``top_k`` are the caller's).

    Raises:
      ValueError: out-of-range values, naming the option.

    Example:
      >>> ap = argparse.ArgumentParser(); add_planning_options(ap)
      >>> kw = planning_kwargs(ap.parse_args(["--d-range", "0", "30", "--plane-point", "0", "0", "0.7"]))
      >>> round(float(kw["bounds"].upper[2]), 3), kw["plane_point"]
      (0.03, [0.0, 0.0, 0.7])
      >>> planning_kwargs(ap.parse_args(["--d-range", "0", "3000"]))
      Traceback (most recent call last):
      ...
      ValueError: --d-range [0.0, 3000.0] mm exceeds 1000 mm (it takes millimetres; the default range is 0 80)
    """
    import scoopjax
    from scoopjax.planning.search import SearchConfig

    bounds = None
    if args.gamma_range or args.d_range:
        bounds = scoopjax.Bounds.default()
        if args.gamma_range:
            if max(abs(v) for v in args.gamma_range) > 360.0:
                raise ValueError(f"--gamma-range {args.gamma_range} deg: give degrees in [-180, 180]")
            bounds = bounds.narrowed(gamma=tuple(np.radians(args.gamma_range)))
        if args.d_range:
            if max(abs(v) for v in args.d_range) > 1000.0:
                raise ValueError(f"--d-range {args.d_range} mm exceeds 1000 mm (it takes millimetres; the default range is 0 80)")
            bounds = bounds.narrowed(d=tuple(np.asarray(args.d_range) * 1e-3))
    if args.points < 32:
        raise ValueError(f"--points {args.points}: give at least 32 (default 1024)")
    if args.population < 4:
        raise ValueError(f"--population {args.population}: give at least 4 (default 50)")
    if args.generations < 1:
        raise ValueError(f"--generations {args.generations}: give at least 1 (default 10)")
    if args.top_k is not None and args.top_k < 1:
        raise ValueError(f"--top-k {args.top_k}: give a positive number of candidates")
    if args.robust and (args.top_k or args.refine):
        raise ValueError("--robust cannot be combined with --top-k or --refine")
    if args.thorough and (args.population != 50 or args.generations != 10):
        raise ValueError("--thorough sets the population (200) and the generations (10): drop --population/--generations")
    window = min(3, args.generations)
    search = SearchConfig(algorithm=args.algorithm, population_size=args.population, max_generations=args.generations,
                          min_generations=min(3, args.generations), stall_window=window)
    if args.thorough:
        search = SearchConfig.thorough(args.algorithm)
    obstacles = None
    if args.obstacle:
        obstacles = []
        for row in args.obstacle:
            nrm, pt = np.asarray(row[:3], float), np.asarray(row[3:], float)
            if np.linalg.norm(nrm) < 1e-9:
                raise ValueError(f"--obstacle {' '.join(f'{v:g}' for v in row)}: the normal (first three numbers) is zero")
            obstacles.append((nrm.tolist(), pt.tolist()))
    return dict(
        objective=args.objective,
        bounds=bounds,
        config=scoopjax.ModelConfig(n_points=args.points),
        search=search,
        plane_offset=args.plane_offset,
        plane_point=args.plane_point,
        reference_axis=args.reference_axis,
        obstacles=obstacles,
    )


def _plan_one(cloud, normal, kw: dict, args) -> tuple[Any, Any, str, Any]:
    """(plan, candidates or None, extra report lines, VerifiedPlan or None) for one cloud."""
    import jax

    import scoopjax

    kw = dict(kw)
    point = kw.pop("plane_point")
    if point is not None:
        n = np.asarray(normal, float)
        if np.linalg.norm(n) > 0:
            kw["plane_offset"] = float(np.dot(n / np.linalg.norm(n), point))
    key = jax.random.key(args.seed)
    if getattr(args, "verify", None):
        vc = scoopjax.VerifyConfig(candidates=args.verify, perturbations=args.verify_perturbations,
                                   fresh=args.verify_fresh, mass=args.mass, density=args.density)
        vp = scoopjax.plan(cloud, normal, key=key, verify=vc, **kw)  # the API's path: a VerifiedPlan
        return vp.plan, None, _verify_table(vp), vp
    if args.robust:
        from scoopjax.planning import robust

        kw["objective"] = kw["objective"] + "_robust"
        rp = robust.robust_plan(cloud, normal, key=key, **kw)
        st = rp.stats_heldout
        note = "  robust (held-out perturbations): " + ", ".join(
            f"{k} {float(v):.4f}" for k, v in vars(st).items() if np.ndim(v) == 0) if hasattr(st, "__dict__") else ""
        return rp.plan, None, note, None
    if args.top_k:
        cands = scoopjax.plan(cloud, normal, key=key, refine=args.refine or None, top_k=args.top_k, **kw)
        best = jax.tree_util.tree_map(lambda v: v[0], cands)
        return best, cands, "", None
    return scoopjax.plan(cloud, normal, key=key, refine=args.refine or None, **kw), None, "", None


def _verify_table(vp) -> str:
    """The verification's candidates as printed lines (degrees and mm)."""
    t = vp.timings
    lines = [f"  verification: {len(vp.candidates)} candidates × {vp.candidates[vp.chosen].trials or '-'} perturbations "
             f"in C MuJoCo on the cloud model ({vp.model.model}, {vp.model.mass * 1e3:.0f} g): "
             f"{t['simulate_s']:.2f} s (+ model {t['model_s']:.2f} s)"]
    for i, c in enumerate(vp.candidates):
        x = c.x
        mark = "→" if i == vp.chosen else " "
        sim_ = f"{c.successes}/{c.trials}" if c.trials else "not simulated (no model grasp)"
        fails = ", ".join(sorted({r for r in c.reasons if r != "success"}))
        lines.append(f"  {mark} #{c.rank}  θR {np.degrees(x[0]):7.1f}  θL {np.degrees(x[1]):7.1f} deg  d {x[2] * 1e3:5.1f} mm"
                     f"  γ {np.degrees(x[3]):7.1f}  α {np.degrees(x[4]):6.1f} deg  fitness {c.fitness:.4f}  sim {sim_}"
                     + (f"  ({fails})" if fails else ""))
    if vp.fresh_trials:
        lines.append(f"  chosen plan on {vp.fresh_trials} fresh perturbations: {vp.fresh_successes}/{vp.fresh_trials}")
    if not vp.verified:
        lines.append("  NOT VERIFIED: no candidate lifted the cloud model in simulation")
    return "\n".join(lines)


def _plane_below_warning(cloud, normal, kw) -> None:
    """Refuse a plane offset that puts the plane above points of the object (flipped normal)."""
    n = np.asarray(normal, float)
    if np.linalg.norm(n) == 0:
        return
    n = n / np.linalg.norm(n)
    off = kw.get("plane_offset")
    if kw.get("plane_point") is not None:
        off = float(n @ np.asarray(kw["plane_point"], float))
    if off is None:
        return
    h = np.asarray(cloud, float) @ n - off
    if (h < -0.005).mean() > 0.5:
        raise ValueError(
            f"most of the object lies below the sliding plane (n·p < C by up to {-h.min() * 1e3:.0f} mm): "
            "flip --plane-normal (it points out of the surface toward the object) or fix the plane offset/point"
        )


# --------------------------------------------------------------------------------------------
# Sub-commands
# --------------------------------------------------------------------------------------------


def cmd_demo(args) -> int:
    """``scoopjax demo``: plan for a built-in object on a table, print the plan, write JSON and PNG.

    Plans twice (to report the compile and the warm time) with the default settings, writes
    ``demo_plan.json`` and ``demo_plan.png`` into ``args.out`` (it says where, as an absolute
    path, before it plans) and, with ``--simulate``, executes the plan in C MuJoCo.

    Args:
      args: the parsed ``demo`` arguments (``object``, ``points``, ``objective``, ``seed``,
        ``out``, ``simulate``; see :func:`build_parser`).

    Returns:
      0, 3 when the model found no grasp, 4 when the simulated execution failed.

    Raises:
      ValueError: an unknown object name (``main`` prints it and returns 1).

    Example:
      >>> args = build_parser().parse_args(["demo", "--points", "512"])
      >>> args.func is cmd_demo, args.object, args.points, args.out
      (True, 'metal_bowl', 512, 'scoopjax_demo')
      >>> cmd_demo(build_parser().parse_args(["demo", "--object", "teapot"]))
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
    print(_summary(p, obj))
    print(f"  first call (with compile or cache load) {t1 - t0:.1f} s, warm call {1e3 * (t2 - t1):.0f} ms")
    _write_outputs(cloud, p, out / "demo_plan.json", out / "demo_plan.png")
    code = EXIT_OK if bool(p.grasp_found) else EXIT_NO_GRASP
    if args.simulate:
        from scoopjax import sim

        r = sim.simulate(p, sim.SimScene.from_object(obj))
        print(_sim_line(r))
        if not r.success:
            code = EXIT_SIM_FAILED
    return code


def _expand_inputs(files: list[str]) -> list[Path]:
    from scoopjax import io

    out: list[Path] = []
    for f in files:
        p = Path(f)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in io.SUFFIXES)
            if not found:
                raise ValueError(f"{p}: folder holds no cloud or mesh file ({' '.join(io.SUFFIXES)})")
            out += found
        else:
            out.append(p)
    return out


def _out_path(opt: str | None, src: Path, suffix: str, many: bool) -> Path | None:
    if not opt:
        return None
    return Path(opt) / f"{src.stem}{suffix}" if many else Path(opt)


def cmd_plan(args) -> int:
    """``scoopjax plan FILE [FILE ...]``: plan for object cloud or mesh files (or folders of them).

    Every file is planned in one process with one compile (the clouds are resampled to
    ``--points``). With one file, ``--json``, ``--png`` and ``--trajectory`` name the output
    files; with several (or a folder), they name folders that receive ``<stem>.json``,
    ``<stem>.png`` and ``<stem>_trajectory.json``. ``--simulate`` executes each plan in MuJoCo
    with the file's mesh (convex parts by CoACD).

    Args:
      args: the parsed ``plan`` arguments (``files``, ``plane_normal`` (3,) in the file's frame,
        ``scale``, the planning options of :func:`add_planning_options`, outputs, simulation).

    Returns:
      The exit code (see the module docstring; the worst over the files).

    Raises:
      ValueError: bad options, checked before anything compiles (a bad file is reported on its
        own line and the others are still planned).

    Example:
      >>> import contextlib, io, os, tempfile, numpy as np
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     path = os.path.join(tmp, "ball.npy")
      ...     np.save(path, 0.03 * np.random.default_rng(0).normal(size=(100, 3)))
      ...     args = build_parser().parse_args(["plan", path, "--plane-normal", "0", "0", "0"])
      ...     with contextlib.redirect_stderr(io.StringIO()) as err:
      ...         code = cmd_plan(args)
      >>> code, err.getvalue().split(": error: ")[1].strip()
      (1, "ball.npy: plane_normal is zero: give the sliding plane's normal (unit vector)")
    """
    from scoopjax import io
    from scoopjax.perception.plausibility import NoGrasp

    kw = planning_kwargs(args)
    n, up = np.asarray(args.plane_normal, float), np.asarray(args.up, float)
    if np.linalg.norm(up) == 0:
        raise ValueError("--up 0 0 0: give the world direction against gravity (default 0 0 1)")
    if np.linalg.norm(n) > 0 and n @ up / (np.linalg.norm(n) * np.linalg.norm(up)) < -0.7:
        raise ValueError(
            f"--plane-normal {' '.join(f'{v:g}' for v in n)} points down (against --up {' '.join(f'{v:g}' for v in up)}):"
            " the scoop would slide under a ceiling; the normal points out of the surface toward the object, so flip"
            " it (or set --up if your file's frame is not z-up)")
    if args.verify is not None:
        if args.verify < 1 or args.verify_perturbations < 1 or args.verify_fresh < 0:
            raise ValueError(f"--verify {args.verify} --verify-perturbations {args.verify_perturbations} --verify-fresh "
                             f"{args.verify_fresh}: give K >= 1 candidates, M >= 1 perturbations, F >= 0 (e.g. --verify 8)")
        if args.robust or args.top_k or args.refine:
            raise ValueError("--verify cannot be combined with --robust, --top-k or --refine")
    files = _expand_inputs(args.files)
    many = len(files) > 1
    if args.simulate and (args.mass is not None and args.density is not None):
        raise ValueError("give --mass or --density, not both")
    codes = []
    t_start = time.perf_counter()
    for i, f in enumerate(files):
        label = f.name if not many else f"[{i + 1}/{len(files)}] {f.name}"
        try:
            n_samples = max(4096, args.points)
            cloud = io.load_points(f, scale=args.scale, n_samples=n_samples)
            io.check_extent(cloud, f)
            _plane_below_warning(cloud, args.plane_normal, kw)
            try:
                p, cands, note, verified = _plan_one(cloud, args.plane_normal, kw, args)
            except ValueError as e:
                if isinstance(e, NoGrasp):
                    raise
                msg = str(e)
                if "millimetres" in msg and "--scale" not in msg:
                    msg += " (pass --scale 1e-3 for a file in mm)"
                raise ValueError(f"{f.name}: {msg}") from None
        except NoGrasp as e:  # the target is no object the hand could grasp on this plane: said so, exit 3
            print(f"{f.name}: NO GRASP FOUND ({e.reason})", flush=True)
            codes.append(EXIT_NO_GRASP)
            continue
        except ValueError as e:
            _err("plan", str(e))
            codes.append(EXIT_BAD_INPUT)
            continue
        if many:
            print(_one_line(p, label) + f"  ({time.perf_counter() - t_start:.1f} s so far)", flush=True)
        else:
            print(_summary(p, f.name))
            if note:
                print(note)
        if cands is not None and not many:
            print(_candidates_table(cands))
        d = p.to_dict()
        code = EXIT_OK if d["grasp_found"] else EXIT_NO_GRASP
        extra = {"source_file": str(f), "scale": args.scale}
        if verified is not None:
            extra["verification"] = verified.to_dict()
            if code == EXIT_OK and not verified.verified:
                code = EXIT_SIM_FAILED
        if args.simulate:
            try:
                r = _simulate_mesh(d, f, args)
            except ValueError as e:
                _err("plan", f"{f.name}: --simulate: {e}")
                codes.append(EXIT_BAD_INPUT)
                continue
            print(_sim_line(r))
            extra["simulation"] = {"success": bool(r.success), "reason": r.reason, "lift_m": float(r.lift)}
            if not r.success:
                code = EXIT_SIM_FAILED
        _write_outputs(cloud, p, _out_path(args.json, f, ".json", many), _out_path(args.png, f, ".png", many), extra,
                       candidates=cands, obstacles=_obstacle_rows(kw["obstacles"]),
                       trajectory_out=_out_path(args.trajectory, f, "_trajectory.json", many), up=args.up)
        codes.append(code)
    if many:
        n_ok = sum(c == EXIT_OK for c in codes)
        print(f"{len(files)} files in {time.perf_counter() - t_start:.1f} s: {n_ok} with a grasp, "
              f"{codes.count(EXIT_NO_GRASP)} without, {codes.count(EXIT_SIM_FAILED)} failed in simulation, "
              f"{codes.count(EXIT_BAD_INPUT)} unreadable or invalid")
    return worst(codes)


def _obstacle_rows(obstacles) -> np.ndarray | None:
    if not obstacles:
        return None
    return np.array([[*n, float(np.dot(np.asarray(n) / np.linalg.norm(n), pt))] for n, pt in obstacles]) if obstacles else None


def _simulate_mesh(plan_dict: dict, mesh_file: Path, args):
    from scoopjax import sim
    from scoopjax.sim import mesh as mesh_lib

    m = mesh_lib.load_mesh(mesh_file, scale=args.scale)
    if args.mass is None and args.density is None:
        print(f"  note: no --mass or --density given; using {mesh_lib.DEFAULT_DENSITY:g} kg/m³", file=sys.stderr)
    sc, T = mesh_lib.scene_from_mesh(m, mass=args.mass, density=args.density, plane_normal=plan_dict["plane_normal"],
                                     name=mesh_file.stem, **_collision_kw(args, mesh_file.name, indent="  "))
    print(f"  {len(sc.parts)} convex parts, mass {sc.mass * 1e3:.0f} g")
    return sim.simulate(mesh_lib.transform_plan(plan_dict, T), sc, backend=getattr(args, "backend", "mujoco"))


def _collision_kw(args, label: str, indent: str = "") -> dict[str, Any]:
    """``convex_parts`` settings from ``--collision`` and ``--coacd-budget``, progress on stderr."""
    budget = getattr(args, "coacd_budget", None)
    if budget is not None and not budget > 0:
        raise ValueError(f"--coacd-budget {budget:g}: give a positive number of seconds (inf: no budget)")

    def progress(line: str) -> None:
        print(indent + line.lstrip(), file=sys.stderr, flush=True)

    return {"collision": getattr(args, "collision", "coacd"), "budget_s": budget, "progress": progress, "label": label}


def _read_plan_json(p: Path) -> dict:
    """A plan JSON file, size-checked before it is read and validated (``sim.controller.as_plan``)."""
    from scoopjax import io
    from scoopjax.sim.controller import as_plan

    if p.is_dir():
        raise ValueError(f"{p}: is a folder; give the plan JSON written by 'scoopjax plan --json'")
    io.check_input_size(p, "plan")  # from its size, before it is read
    try:
        d = json.loads(p.read_text())
    except OSError as e:
        raise ValueError(f"{p}: cannot read the plan ({e.strerror or e})") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ValueError(f"{p}: not a plan JSON (write one with 'scoopjax plan FILE --json {p.name}')") from None
    if not isinstance(d, dict):
        raise ValueError(f"{p}: not a plan JSON object (write one with 'scoopjax plan FILE --json {p.name}')")
    try:
        as_plan(d)
    except ValueError as e:
        raise ValueError(f"{p}: {e} (write the plan with 'scoopjax plan FILE --json {p.name}')") from None
    return d


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name the same file, or files with the same bytes."""
    import hashlib

    if a.resolve() == b.resolve():
        return True
    if not (a.is_file() and b.is_file()) or a.stat().st_size != b.stat().st_size:
        return False
    return hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()


def plan_source_mismatch(d: dict, *, mesh: str | None = None, object_name: str | None = None,
                         scale: float | None = None) -> str | None:
    """Why a plan JSON was made for another object than the one it is about to be simulated on.

    The plan records its source: ``source_file`` and ``scale`` (``scoopjax plan``) or
    ``source_object`` (a built-in object). A plan that records neither is not checked.

    Args:
      d: the plan JSON dict.
      mesh: the mesh file it will be simulated on; or
      object_name: the built-in object it will be simulated on.
      scale: the mesh's ``--scale`` (None: the plan's).

    Returns:
      One line saying what the plan was made for and what it would run on, or None when they agree.

    Example:
      >>> plan_source_mismatch({"source_file": "lemon.ply", "scale": 1.0}, mesh="bread.obj")
      'the plan was made for lemon.ply, not bread.obj'
      >>> plan_source_mismatch({"source_object": "apple"}, object_name="apple") is None
      True
    """
    src, obj = d.get("source_file"), d.get("source_object")
    if mesh is not None:
        m = Path(mesh)
        if obj:
            return f"the plan was made for the built-in object {obj!r}, not {m.name}"
        if src:
            s = Path(str(src))
            same = _same_file(s, m) if s.is_file() else s.name == m.name
            if not same:
                return f"the plan was made for {src}, not {m.name}"
            rec = d.get("scale")
            if scale is not None and rec is not None and not math.isclose(float(rec), float(scale), rel_tol=1e-9):
                return f"the plan was made with --scale {float(rec):g}, not --scale {float(scale):g}"
        return None
    if src:
        return f"the plan was made for {src}, not the built-in object {object_name!r}"
    if obj and obj != object_name:
        return f"the plan was made for the built-in object {obj!r}, not {object_name!r}"
    return None


CONTACT_TOL_M = 0.005
"""How far a plan's contact points may lie from an object's surface for it to count as the plan's
object although the plan names another source (m): a depth camera's noise (1.6–2.9 mm at 1 m,
measured on the real captures, docs/perception.md) plus the ~1 mm spacing of the surface samples
they are compared with (:func:`contact_gap_m`)."""


def contact_gap_m(d: dict, surface: Any) -> float | None:
    """The largest distance from the plan's contact points to a surface (m), or None without contacts.

    Args:
      d: the plan JSON dict (``contact_points_m``, (K, 3) m, in the surface's frame).
      surface: a ``trimesh.Trimesh`` (m), sampled at about one point per mm² (10⁴ to 2·10⁵ samples).

    Returns:
      max over the contacts of the distance to the nearest surface sample (m).

    Example:
      >>> import trimesh
      >>> box = trimesh.creation.box((0.06, 0.06, 0.04))
      >>> gap = contact_gap_m({"contact_points_m": [[0.03, 0, 0], [0, 0, 0.02]]}, box)
      >>> gap < 0.002, round(contact_gap_m({"contact_points_m": [[0.05, 0, 0]]}, box), 2)
      (True, 0.02)
    """
    import trimesh
    from scipy.spatial import cKDTree

    pts = np.asarray(d.get("contact_points_m") or [], np.float64).reshape(-1, 3)
    if len(pts) == 0 or not np.isfinite(pts).all():
        return None
    n = int(np.clip(float(surface.area) / 1e-6, 1e4, 2e5))
    samples, _ = trimesh.sample.sample_surface(surface, n, seed=0)
    return float(cKDTree(samples).query(pts)[0].max())


def _scene_surface(sc):
    """The surface of a ``SimScene``'s object in its world: the union of its parts' convex hulls."""
    import trimesh
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(np.asarray(sc.object_quat, float), scalar_first=True).as_matrix()  # MuJoCo's (w, x, y, z)
    return trimesh.util.concatenate([trimesh.convex.convex_hull(np.asarray(q, np.float64) @ R.T + sc.object_pos)
                                     for q in sc.parts])


def _settle_source(p: Path, why: str | None, gap: float | None, force: bool, target: str) -> None:
    """Refuse (or, with --force, warn about) a plan made for another object; a plan whose contact
    points lie on this object's surface (within :data:`CONTACT_TOL_M`) runs, with a note."""
    if not why:
        return
    if gap is not None and gap <= CONTACT_TOL_M:
        print(f"note: {why}, but its contact points lie within {gap * 1e3:.1f} mm of {target}'s surface; "
              "simulating it", file=sys.stderr)
        return
    where = f" (its contact points lie up to {gap * 1e3:.0f} mm from {target}'s surface)" if gap is not None else ""
    if not force:
        raise ValueError(f"{p}: {why}{where}; simulate it on that object, or give --force to run it here anyway")
    print(f"warning: {why}{where}; simulating it anyway (--force)", file=sys.stderr)


def mesh_wall_scene(scene, T_sim_file: Any, plan_sim: dict):
    """A mesh scene with the built-in objects' wall (``SimScene.on_table(..., wall=0.0)``).

    The built-in wall stands beyond the object's +x-most point, for a slide along world +x; so the
    mesh scene is turned about the table normal until the plan's slide direction (the hand's +x
    on the table) is +x, and centred on the table, before the wall is added.

    Args:
      scene: the mesh's ``SimScene`` on the table (``scene_from_mesh``).
      T_sim_file: (4, 4) its motion from the file's frame to the simulator's world.
      plan_sim: the plan dict already moved by ``T_sim_file``.

    Returns:
      ``(scene_with_wall, T)``: the new scene (object frame = world) and the (4, 4) motion from the
      file's frame to its world; move the plan made in the file's frame with it.

    Raises:
      ValueError: the plan's hand +x is along the table normal (no slide direction).

    Example:
      >>> import trimesh
      >>> from scoopjax.sim import SimScene, box_plan
      >>> from scoopjax.sim.mesh import scene_from_mesh, transform_plan
      >>> box = trimesh.creation.box((0.06, 0.06, 0.04))  # the built-in box, as a mesh centred at its file's origin
      >>> sc, T = scene_from_mesh(box, mass=0.1, cache=False)
      >>> plan = box_plan(SimScene.box())  # slides along world +x
      >>> sc_w, T_w = mesh_wall_scene(sc, T, transform_plan(plan, T))
      >>> [b.round(3).tolist() for b in sc_w.boxes[0]] == [b.round(3).tolist() for b in SimScene.box(wall=0.0).boxes[0]]
      True
    """
    from scipy.spatial.transform import Rotation

    from scoopjax.sim.scene import SimScene

    x = np.asarray(plan_sim["T_world_hand"], np.float64)[:3, 0].copy()
    x[2] = 0.0
    if np.linalg.norm(x) < 1e-6:
        raise ValueError("--scene wall: the plan's slide direction is along the table normal")
    yaw = -math.atan2(x[1], x[0])
    c, s_ = math.cos(yaw), math.sin(yaw)
    M = np.eye(4)
    M[:3, :3] = [[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]
    R_o = Rotation.from_quat(np.asarray(scene.object_quat, float), scalar_first=True).as_matrix()  # (w, x, y, z)
    world = [(np.asarray(p, np.float64) @ R_o.T + scene.object_pos) @ M[:3, :3].T for p in scene.parts]
    allv = np.concatenate(world)
    M[:2, 3] = -0.5 * (allv[:, :2].min(0) + allv[:, :2].max(0))
    world = [w + np.array([M[0, 3], M[1, 3], 0.0]) for w in world]
    sc = SimScene.on_table(world, scene.mass, wall=0.0, name=scene.name)
    return sc, M @ np.asarray(T_sim_file, np.float64)


def cmd_simulate(args) -> int:
    """``scoopjax simulate PLAN.json``: execute a plan in MuJoCo and print SUCCESS or FAILURE.

    The object is a built-in one (``--object NAME [--pose P]``) or the user's mesh (``--mesh
    FILE [--scale S] [--mass KG | --density KG_M3] [--collision hull|coacd] [--coacd-budget S]``,
    the frame the plan was made in). The plan file is size-checked and validated before anything
    runs; a mesh is checked like ``plan``'s inputs (size, faces, finite, its size against the hand:
    a file in mm read as metres is refused with the ``--scale`` that fits). A plan that records its
    source (``source_file``/``scale`` or ``source_object``) and is run on another object or mesh is
    refused (exit 1) unless its contact points lie on this object's surface (within
    :data:`CONTACT_TOL_M`: a note) or ``--force`` is given (then it runs, with the warning). ``--scene wall``
    adds the built-in objects' wall beyond the object along the plan's slide (for a mesh too).

    Args:
      args: the parsed ``simulate`` arguments (``plan`` file, ``object`` or ``mesh``, ``scene``
        (``table`` or ``wall``), ``pose``, ``backend`` (``mujoco`` or ``mjx``), ``video`` path,
        ``force``, ``collision``, ``coacd_budget``).

    Returns:
      0 when the object was lifted and held, 4 when the execution failed.

    Raises:
      ValueError: an unreadable, too large or invalid plan file, a bad mesh, a plan made for
        another object (without ``--force``), an unknown object or pose, a video format that
        cannot be written.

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
    from scoopjax.data import objects

    p = Path(args.plan)
    d = _read_plan_json(p)
    if args.mass is not None and args.density is not None:
        raise ValueError("give --mass or --density, not both")
    scale = args.scale if args.scale is not None else float(d.get("scale", 1.0) if args.mesh else 1.0)
    why = plan_source_mismatch(d, mesh=args.mesh, object_name=args.object, scale=args.scale)
    if args.video:
        v = Path(args.video)
        if v.suffix.lower() not in (".mp4", ".gif"):
            raise ValueError(f"--video {v}: give a .mp4 or .gif path")
        if v.suffix.lower() == ".mp4":
            try:
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise ValueError(f'--video {v}: MP4 needs imageio-ffmpeg (pip install "scoopjax[video]"), '
                                 "or give a .gif path") from None
    if d.get("grasp_found") is False:
        print(f"note: the model found no grasp in this plan ({d.get('no_grasp_reason') or 'no reason given'}); "
              "simulating it anyway", file=sys.stderr)
    if args.mesh:
        from scoopjax.sim import mesh as mesh_lib

        mesh_file = Path(args.mesh)
        kw = _collision_kw(args, mesh_file.name)  # options checked before the mesh is read
        m = mesh_lib.load_mesh(mesh_file, scale=scale)
        _settle_source(p, why, contact_gap_m(d, m), args.force, mesh_file.name)  # before CoACD
        if args.mass is None and args.density is None:
            print(f"note: no --mass or --density given; using {mesh_lib.DEFAULT_DENSITY:g} kg/m³", file=sys.stderr)
        sc, T = mesh_lib.scene_from_mesh(m, mass=args.mass, density=args.density, plane_normal=d["plane_normal"],
                                         name=mesh_file.stem, **kw)
        if args.scene == "wall":
            sc, T = mesh_wall_scene(sc, T, mesh_lib.transform_plan(d, T))
        d = mesh_lib.transform_plan(d, T)
    else:
        names = objects.names()
        if args.object not in names:
            raise ValueError(f"--object {args.object!r}: unknown; one of {', '.join(names)} (or --mesh FILE)")
        poses = list(objects.load(args.object).rest_poses)
        if args.pose not in poses:
            raise ValueError(f"--pose {args.pose!r}: {args.object} has the poses {', '.join(poses)}")
        wall = {"table": None, "wall": 0.0}[args.scene]
        sc = sim.SimScene.from_object(args.object, pose=args.pose, wall=wall)
        _settle_source(p, why, contact_gap_m(d, _scene_surface(sc)), args.force, repr(args.object))
    try:
        r = sim.simulate(d, sc, backend=args.backend)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None
    print(f"{'SUCCESS' if r.success else 'FAILURE'}" + (f": {r.reason}" if r.reason else ""))
    if args.video:
        from scoopjax.sim import render

        print(f"wrote {render.render_video(d, sc, args.video, result=r)}")
    return EXIT_OK if r.success else EXIT_SIM_FAILED


def cmd_grasp(args) -> int:
    """``scoopjax grasp [SCENE | --depth D.png --intrinsics K.json]``: segment, check, plan, keep the best.

    The scene is a real RGB-D frame (``--depth`` + ``--intrinsics``, optional ``--rgb`` and
    ``--camera-pose``), an organised (H, W, 3) ``.npy`` cloud, a ROS bag (``.bag`` or a ROS 2 bag
    folder: its first depth image + CameraInfo, or PointCloud2), a cloud file (segmented from
    ``--viewpoint``, the camera position in the file's frame), or a built-in scene ``KIND:OBJECT``
    rendered with a seeded camera. Every object cluster is listed with its id; ``--target U V``
    (a pixel of an image input) or ``--target-id N`` picks one (default: the object nearest the
    optical axis); a pixel on no object is "NO GRASP FOUND" (exit 3). ``--plane`` picks ``auto`` (all
    candidates), a plane kind or an index. The
    target is checked on each plane first (``scoopjax.perception.plausibility``: too few points,
    too small or flat, larger than the hand, not touching the plane): where it is not an object
    on the plane, there is no plan, and with no plausible plane the command says "NO GRASP FOUND"
    with the reason (exit 3). Planning on one candidate plane, the other candidates are obstacle
    planes for the hand. The best plan (a found grasp before any that is not, then the highest
    fitness) is printed and written to ``--json``; ``--png`` gets the segmentation overlay on the
    image (image inputs) or the plan report (clouds and built-in scenes).

    Args:
      args: the parsed ``grasp`` arguments.

    Returns:
      0, or 3 when no candidate plane gave a grasp.

    Raises:
      ValueError: a bad input or option (one line naming it and the fix), no candidate plane, or
        no candidate of the asked kind/index.

    Example:
      >>> args = build_parser().parse_args(["grasp", "table:apple", "--plane", "wall"])
      >>> cmd_grasp(args)  # an apple on a table: the only candidate plane is the table
      Traceback (most recent call last):
      ...
      ValueError: no candidate plane of kind 'wall'; candidates: table
    """
    import jax

    import scoopjax
    from scoopjax.data import synthetic as scene_lib
    from scoopjax.perception import segment, sensors
    from scoopjax.workflows import pipeline

    cfg = segment.SegmentConfig(noise=args.noise)
    up = None if args.up is None else np.asarray(args.up, float)
    pick = dict(target_pixel=None if args.target is None else tuple(args.target), target_id=args.target_id)
    src = args.scene
    hint = ""
    capture = None
    if args.depth is not None or args.intrinsics is not None:
        if src is not None:
            raise ValueError(f"give either a scene ({src}) or --depth with --intrinsics, not both")
        if args.depth is None or args.intrinsics is None:
            raise ValueError("--depth and --intrinsics go together: give the depth image and the file with fx fy cx cy")
        capture = sensors.load_capture(args.depth, args.intrinsics, depth_scale=args.depth_scale, rgb=args.rgb,
                                       camera_pose=args.camera_pose)
        src = args.depth
    elif src is None:
        raise ValueError("give a scene: a file, KIND:OBJECT, or --depth D.png --intrinsics K.json")
    elif Path(src).exists() and (Path(src).suffix.lower() == ".bag" or (Path(src) / "metadata.yaml").exists()):
        got = sensors.read_rosbag(src, depth_scale=1000.0 if args.depth_scale is None else args.depth_scale)
        capture = got if isinstance(got, sensors.Capture) else None
        cloud_in = None if capture is not None else got
    if args.rgb is not None and args.depth is None:
        raise ValueError("--rgb goes with --depth (the colour image registered to the depth image)")
    try:
        if capture is not None:
            if args.workspace is not None:
                capture = sensors.crop(capture, args.workspace)
            inst = None
            if args.instances is not None:
                inst = sensors.load_depth(args.instances, 1.0)  # an integer label image: 0 = no instance
                inst = np.nan_to_num(inst, nan=0.0).astype(int)
                if inst.shape != capture.shape:
                    raise ValueError(f"--instances {args.instances}: the label image is {inst.shape[1]} x {inst.shape[0]}, "
                                     f"the depth {capture.shape[1]} x {capture.shape[0]}: give labels per depth pixel")
            seg = pipeline.segment_capture(capture, up=up, config=cfg, instances=inst, **pick)
        elif Path(src).exists():
            from scoopjax import io

            viewpoint = np.asarray(args.viewpoint, float)
            hint = (f" (the camera was taken at --viewpoint {' '.join(f'{v:g}' for v in viewpoint)}: give the camera "
                    "position in the file's frame)")
            if Path(src).suffix.lower() == ".npy" or not Path(src).is_file():
                cloud = cloud_in if Path(src).suffix.lower() != ".npy" else sensors.load_organised(src)
            else:
                cloud = io.load_points(src)
            if args.workspace is not None:
                cloud = sensors.crop(cloud, args.workspace)
            seg = segment.segment(cloud, viewpoint, up=up, config=cfg, **pick)
        else:
            kind, _, obj = src.partition(":")
            makers = {"table": scene_lib.table_scene, "wall": scene_lib.wall_scene,
                      "object": scene_lib.object_scene, "box": scene_lib.box_scene}
            if kind not in makers or not obj:
                raise ValueError(f"scene {src!r}: give a file or KIND:OBJECT with KIND in {sorted(makers)}")
            sc = scene_lib.render(jax.random.key(args.seed), makers[kind](obj))
            seg = segment.segment(sc.points, sc.viewpoint, axis=np.asarray(sc.camera.T_world_camera)[:3, 2],
                                  up=(0.0, 0.0, 1.0) if up is None else up, key=None, config=cfg, **pick)
    except ValueError as e:
        from scoopjax.perception.plausibility import NoGrasp

        if isinstance(e, NoGrasp):  # the target picked is no object (a table or floor pixel): no grasp, said so
            print(f"NO GRASP FOUND ({e.reason})")
            if args.json:
                from scoopjax import io

                io.write_json(args.json, {"grasp_found": False, "no_grasp_reason": e.reason})
                print(f"wrote {args.json}")
            return EXIT_NO_GRASP
        msg = str(e)
        raise ValueError(msg if str(src) in msg else f"{src}: {msg}{hint}") from None
    for o in seg.objects:
        print(f"object {o.id}: {o.n_points} points, {o.extent * 1e3:.0f} mm" + ("  <- target" if o.id == seg.target_id else ""))
    planes = list(seg.candidates)
    if not planes:  # the target touches no plane: not an object resting or leaning on anything seen
        why = "no plane touches the target (no contact evidence with any plane)"
        print(f"NO GRASP FOUND ({why}): the target is not an object the hand can grasp on these planes{hint}")
        if args.json:
            from scoopjax import io

            io.write_json(args.json, {"grasp_found": False, "no_grasp_reason": why, "target_id": seg.target_id,
                                      "target_points": int(len(seg.object_cloud))})
            print(f"wrote {args.json}")
        return EXIT_NO_GRASP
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
    reasons = pipeline.check_planes(seg, planes)
    best = None
    for i, (pl, why) in enumerate(zip(planes, reasons)):
        head = f"plane {i} ({pl.kind}, {pl.evidence} contact): normal {np.round(pl.normal, 3).tolist()}"
        if why is not None:
            print(f"{head}, not planned: {why}")
            continue
        # The other surfaces the object touches bound the hand: its fingers, scoop and palm must
        # stay on their free (object) side while sliding on this one.
        others = [[*q.normal, q.offset] for q in seg.candidates if q is not pl]
        p = scoopjax.plan(cloud, pl.normal, key=jax.random.key(args.seed), obstacles=others or None)
        found = bool(p.grasp_found)
        print(f"{head}, fitness {float(p.fitness):.4f}, {'grasp' if found else 'no grasp (' + p.no_grasp_reason + ')'}")
        rank = (found, float(p.fitness))
        if best is None or rank > best[0]:
            best = (rank, pl, p, others)
    if best is None:
        why = "; ".join(f"{pl.kind}: {r}" for pl, r in zip(planes, reasons))
        print(f"NO GRASP FOUND ({why}): the target is not an object the hand can grasp on these planes")
        if args.json:
            from scoopjax import io

            io.write_json(args.json, {"grasp_found": False, "no_grasp_reason": why, "target_id": seg.target_id,
                                      "target_points": int(len(cloud))})
            print(f"wrote {args.json}")
        if args.png and capture is not None:
            _grasp_overlay(seg, capture, None, None, args.png)
        return EXIT_NO_GRASP
    _, pl, p, others = best
    print(_summary(p, f"scene object (plane: {pl.kind})"))
    extra = {"sliding_plane": pl.kind, "sliding_plane_normal": [float(c) for c in pl.normal],
             "sliding_plane_offset": float(pl.offset), "sliding_plane_evidence": pl.evidence,
             "target_id": seg.target_id, "noise_sigma_1m_mm": seg.sigma_1m * 1e3}
    _write_outputs(cloud, p, args.json, None if capture is not None else args.png, extra=extra,
                   obstacles=np.asarray(others) if others else None)
    if args.png and capture is not None:
        _grasp_overlay(seg, capture, p, pl, args.png)
    return EXIT_OK if bool(p.grasp_found) else EXIT_NO_GRASP


def _grasp_overlay(seg, capture, plan, plane, path) -> None:
    import matplotlib

    matplotlib.use("Agg")  # files only: no display needed
    import matplotlib.pyplot as plt

    from scoopjax import viz

    fig = viz.plot_segmentation(seg, capture, plan=plan, plane=plane)
    viz.save(fig, str(path))
    plt.close(fig)
    print(f"wrote {path}")


def cmd_objects(args) -> int:
    """``scoopjax objects``: list the built-in objects, their mass, size and rest poses.

    Args:
      args: the parsed ``objects`` arguments (none).

    Returns:
      0.

    Example:
      >>> import contextlib, io
      >>> with contextlib.redirect_stdout(io.StringIO()) as out:
      ...     code = cmd_objects(build_parser().parse_args(["objects"]))
      >>> code, out.getvalue().splitlines()[0].split()[:3], "chips_can" in out.getvalue()
      (0, ['name', 'mass(g)', 'size(mm)'], True)
    """
    from scoopjax.data import objects

    meta = objects.metadata()
    print(f"{'name':16s} {'mass(g)':>8s}  {'size(mm)':18s}  rest poses (simulate --pose)")
    for name in objects.names():
        m = meta[name]
        size = " x ".join(f"{v * 1e3:.0f}" for v in m["extents_m"])
        print(f"{name:16s} {m['mass_kg'] * 1e3:8.0f}  {size:18s}  {', '.join(m['rest_poses'])}")
    print("scenes for 'scoopjax grasp': table:NAME, wall:NAME, object:NAME, box:NAME")
    return EXIT_OK


def cmd_view(args) -> int:
    """``scoopjax view PLAN.json``: an interactive 3D viewer in the browser (needs ``scoopjax[viewer]``).

    Args:
      args: the parsed ``view`` arguments (``plan``, ``cloud``, ``port``, ``host``, ``scale``).

    Returns:
      0 when the server was stopped (Ctrl-C).

    Raises:
      ValueError: viser missing (with the install line), an unreadable plan or cloud.

    Example:
      >>> a = build_parser().parse_args(["view", "plan.json", "--cloud", "mug.ply", "--port", "8081"])
      >>> a.func is cmd_view, a.port, a.host  # this machine only, unless --host says otherwise
      (True, 8081, '127.0.0.1')
    """
    from scoopjax.cli import viewer

    return viewer.main(args)


def _version() -> str:
    import scoopjax

    return f"scoopjax {scoopjax.__version__}"


SUBCOMMANDS: list = []
"""``(name, builder)`` pairs; a builder adds one sub-command to the parser (one more: append)."""


def _build_demo(sub) -> None:
    d = sub.add_parser("demo", help="plan for a built-in object on a table, print it and draw it")
    d.add_argument("--object", default=DEMO_OBJECT, help=f"built-in object (default {DEMO_OBJECT}; see 'scoopjax objects')")
    d.add_argument("--points", type=int, default=2048, help="surface samples of the object")
    d.add_argument("--objective", choices=("fo1", "fo2"), default="fo2", help="planning objective (default fo2, the paper's)")
    d.add_argument("--seed", type=int, default=0, help="seed of the object's samples and of the search (default 0)")
    d.add_argument("--out", default="scoopjax_demo",
                   help="folder for demo_plan.json and demo_plan.png (default ./scoopjax_demo; the demo prints it)")
    d.add_argument("--simulate", action="store_true", help="also execute the plan in MuJoCo")
    d.set_defaults(func=cmd_demo)


def _add_mesh_options(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--mass", type=float, metavar="KG", help="object mass for the simulation (kg)")
    g.add_argument("--density", type=float, metavar="KG_M3", help="object density (kg/m³); mass = density × volume")


_COLLISIONS, _COACD_BUDGET_S = ("coacd", "hull"), 60.0
"""``scoopjax.sim.mesh.COLLISIONS`` and ``COACD_BUDGET_S``, written out so that building the parser
does not import the simulator (~1 s); tests/test_simulate_cli.py checks that they agree."""


def _add_collision_options(p) -> None:
    p.add_argument("--collision", choices=_COLLISIONS, default="coacd",
                   help="how a mesh becomes physics: coacd (convex parts, default; cached per mesh) or hull (its convex "
                        "hull: instant, but it fills concavities such as a mug's opening)")
    p.add_argument("--coacd-budget", type=float, default=_COACD_BUDGET_S, metavar="S",
                   help=f"most seconds for CoACD (default {_COACD_BUDGET_S:g}; inf: no limit); past it the convex "
                        "hull is used, with one line saying so")


def _build_plan(sub) -> None:
    p = sub.add_parser("plan", help="plan for object cloud or mesh files (or folders of them)")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="cloud (.ply .pcd .xyz .txt .csv .npy) or mesh (.obj .stl .ply .off .glb) in metres, or a folder")
    p.add_argument("--plane-normal", nargs=3, type=float, required=True, metavar=("NX", "NY", "NZ"),
                   help="sliding-plane normal in the file's frame, pointing out of the surface toward the object")
    p.add_argument("--scale", type=float, default=1.0, help="coordinate scale (1e-3 for a file in mm, 1e-2 in cm)")
    add_planning_options(p)
    p.add_argument("--json", help="write the plan as JSON (a folder with several files)")
    p.add_argument("--png", help="write a picture of the plan (a folder with several files)")
    p.add_argument("--trajectory", help="write the execution as timed world-frame waypoints (scoopjax.workflows.trajectory)")
    p.add_argument("--up", nargs=3, type=float, default=(0.0, 0.0, 1.0), metavar=("UX", "UY", "UZ"),
                   help="the world direction against gravity, for the trajectory's lift (default 0 0 1)")
    p.add_argument("--simulate", action="store_true", help="execute each plan in MuJoCo with the file's mesh")
    p.add_argument("--verify", type=int, metavar="K",
                   help="simulate the K best distinct candidates on a model of the cloud and keep the most successful")
    p.add_argument("--verify-perturbations", type=int, default=4, metavar="M",
                   help="object-pose perturbations per candidate with --verify (default 4)")
    p.add_argument("--verify-fresh", type=int, default=0, metavar="F",
                   help="re-simulate the chosen plan on F fresh perturbations (an unbiased success rate)")
    _add_mesh_options(p)
    _add_collision_options(p)
    p.set_defaults(func=cmd_plan)


def _build_simulate(sub) -> None:
    s = sub.add_parser("simulate", help="execute a plan JSON in MuJoCo")
    s.add_argument("plan", help="plan JSON written by 'scoopjax plan --json'")
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--object", help="built-in object name (see 'scoopjax objects')")
    g.add_argument("--mesh", help="the object's mesh file, in the frame the plan was made in")
    s.add_argument("--scale", type=float, default=None,
                   help="mesh coordinate scale (1e-3 for a file in mm; default: the plan's recorded scale, else 1)")
    _add_mesh_options(s)
    _add_collision_options(s)
    s.add_argument("--scene", choices=("table", "wall"), default="table",
                   help="the object alone on a table, or touching a wall beyond it along the plan's slide")
    s.add_argument("--pose", default="default", help="rest pose of a built-in object (see 'scoopjax objects')")
    s.add_argument("--force", action="store_true",
                   help="simulate a plan made for another object or mesh (its JSON's source) anyway, with a warning")
    s.add_argument("--backend", choices=("mujoco", "mjx"), default="mujoco",
                   help="physics: mujoco (C MuJoCo, default) or mjx (MuJoCo XLA, the batched JAX engine)")
    s.add_argument("--video", help="write a video of the execution (.mp4 needs scoopjax[video]; or .gif)")
    s.set_defaults(func=cmd_simulate)


def _build_grasp(sub) -> None:
    g = sub.add_parser("grasp", help="segment a scene, plan on each candidate plane, keep the best")
    g.add_argument("scene", nargs="?", help="scene cloud file (an organised (H, W, 3) .npy, a .pcd/.ply/..., a ROS bag), "
                   "or a built-in scene KIND:OBJECT (table:apple, wall:banana, object:candy_tube, box:box); or --depth")
    g.add_argument("--depth", help="depth image (16-bit PNG in --depth-scale units, or .npy; 0 = no return)")
    g.add_argument("--intrinsics", help="pinhole intrinsics: JSON/YAML with fx fy cx cy (pixels), or K / P (ROS CameraInfo)")
    g.add_argument("--depth-scale", type=float, default=None,
                   help="depth units per metre (default: the intrinsics file's depth_scale, else 1000 = millimetres)")
    g.add_argument("--rgb", help="colour image registered to the depth (same size; for --png)")
    g.add_argument("--camera-pose", help="4 x 4 camera-to-world JSON (optical frame: x right, y down, z forward; m)")
    g.add_argument("--up", nargs=3, type=float, default=None, metavar=("X", "Y", "Z"),
                   help="anti-gravity direction in the world frame (default: the normal of the plane the object rests on)")
    g.add_argument("--workspace", nargs=6, type=float, default=None, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                   help="keep only points inside this world box (m)")
    tg = g.add_mutually_exclusive_group()
    tg.add_argument("--target", nargs=2, type=int, default=None, metavar=("U", "V"),
                    help="pixel (column, row) on the object to grasp (image and organised inputs)")
    tg.add_argument("--target-id", type=int, default=None, help="id of the object to grasp (as listed)")
    g.add_argument("--instances", default=None, help="instance label image (8/16-bit PNG or integer .npy, one label per "
                   "depth pixel, 0 = none) from another segmenter: its instances are the objects")
    g.add_argument("--noise", default=None, help="depth-sensor noise preset (kinect_v1, kinect_v2, azure_kinect, "
                   "realsense_d435, realsense_d415; default: measured on the capture)")
    g.add_argument("--plane", default="auto", help="auto, a plane kind (table, wall, ...) or an index")
    g.add_argument("--viewpoint", nargs=3, type=float, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"),
                   help="camera position in the scene file's frame (m; default 0 0 0, the camera frame's origin)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--json", default="grasp_plan.json")
    g.add_argument("--png", default="grasp_plan.png")
    g.set_defaults(func=cmd_grasp)


def _build_objects(sub) -> None:
    o = sub.add_parser("objects", help="list the built-in objects and their rest poses")
    o.set_defaults(func=cmd_objects)


def _build_view(sub) -> None:
    v = sub.add_parser("view", help="interactive 3D viewer of a plan in the browser (scoopjax[viewer])")
    v.add_argument("plan", help="plan JSON written by 'scoopjax plan --json'")
    v.add_argument("--cloud", help="the object's cloud or mesh file (default: the plan's source_file)")
    v.add_argument("--scale", type=float, help="coordinate scale of --cloud (default: the plan's)")
    v.add_argument("--port", type=int, default=8080, help="HTTP port (default 8080; the next free one if taken)")
    v.add_argument("--host", default="127.0.0.1", metavar="ADDR",
                   help="address to listen on (default 127.0.0.1: this machine only; another address, e.g. 0.0.0.0, "
                        "exposes the page to the network, with a warning; prefer an SSH tunnel, docs/security.md)")
    v.set_defaults(func=cmd_view)


def _build_dataset(sub) -> None:
    # Listed here for ``scoopjax --help``; ``main`` hands everything after ``dataset`` to
    # ``scoopjax.workflows.dataset.main``, which owns its options (``scoopjax dataset --help``).
    d = sub.add_parser("dataset", add_help=False,
                       help="make or resume a scoop-grasp dataset (Parquet shards; local workers or Ray)")
    d.add_argument("args", nargs=argparse.REMAINDER)
    d.set_defaults(func=cmd_dataset)


def cmd_dataset(args) -> int:
    """``scoopjax dataset SOURCE --out DIR ...``: :func:`scoopjax.workflows.dataset.main` with the arguments.

    Args:
      args: the parsed ``dataset`` arguments (``args``: everything after ``dataset``).

    Returns:
      0 done, 1 bad input, 2 usage error, 3 shards left undone.

    Example:
      >>> import contextlib, sys
      >>> with contextlib.redirect_stderr(sys.stdout):
      ...     main(["dataset", "teapot", "--out", "/tmp/never_made", "--quiet"])
      scoopjax dataset: error: unknown object 'teapot'; known objects: ...
      1
    """
    from scoopjax.workflows import dataset

    try:
        return int(dataset.main(list(args.args)) or 0)
    except SystemExit as e:  # its argparse: --help (0) or a usage error (2)
        return int(e.code or 0) if not isinstance(e.code, str) else EXIT_USAGE


SUBCOMMANDS += [("demo", _build_demo), ("plan", _build_plan), ("simulate", _build_simulate), ("grasp", _build_grasp),
                ("objects", _build_objects), ("view", _build_view), ("dataset", _build_dataset)]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``scoopjax`` command line (one sub-command per :data:`SUBCOMMANDS`).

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
    ap = argparse.ArgumentParser(
        prog="scoopjax", description="Grasp planning for the Soft ScoopGripper.",
        epilog="exit codes: 0 grasp found (and simulated success), 1 bad input, 2 usage error, "
               "3 no grasp found, 4 simulation failed",
    )
    ap.add_argument("--version", action="version", version=_version())
    sub = ap.add_subparsers(dest="command", required=True)
    for _, build in SUBCOMMANDS:
        build(sub)
    return ap


def main(argv: list[str] | None = None, *, compile_cache: bool | None = None) -> int:
    """Entry point of the ``scoopjax`` console script.

    Parses ``argv``, turns JAX's persistent compilation cache on (``scoopjax.cache``; by default
    only for the console script itself, which passes no ``argv``, so that a program or test that
    calls ``main([...])`` keeps its own JAX settings), exposes one JAX CPU device per core (when
    JAX has not started yet) and runs the sub-command. A
    ``ValueError`` or ``OSError`` is printed to stderr as one line ``scoopjax CMD: error: ...``;
    readers' warnings are not shown.

    Args:
      argv: the arguments after the program name (default ``sys.argv[1:]``).
      compile_cache: turn the persistent compilation cache on (default: when ``argv`` is None).

    Returns:
      The exit status (see the module docstring): 0, 1 bad input, 2 usage, 3 no grasp, 4
      simulation failed.

    Example:
      >>> import contextlib, sys
      >>> with contextlib.redirect_stderr(sys.stdout):
      ...     main(["grasp", "shelf:apple"])
      scoopjax grasp: error: scene 'shelf:apple': give a file or KIND:OBJECT with KIND in ['box', 'object', 'table', 'wall']
      1
      >>> with contextlib.redirect_stderr(sys.stdout):
      ...     main(["plan"])  # argparse: usage error
      usage: scoopjax plan ...
      2
    """
    raw = sys.argv[1:] if argv is None else list(argv)
    if raw[:1] == ["dataset"]:  # the dataset command parses its own options, '--help' included
        args = argparse.Namespace(command="dataset", args=raw[1:], func=cmd_dataset)
        return cmd_dataset(args)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help, --version (0) and usage errors (2)
        return int(e.code or 0) if not isinstance(e.code, str) else EXIT_USAGE
    if "jax" not in sys.modules:  # XLA's C++ log lines ("Very slow compile?") are not for the user
        import os

        os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    from scoopjax import cache
    from scoopjax.planning import parallel

    if compile_cache if compile_cache is not None else argv is None:
        cache.enable()
    # One JAX CPU device per core, so batched work is split over all of them (scoopjax.planning.parallel);
    # a no-op when JAX is already running (tests, notebooks) or has an accelerator.
    parallel.use_all_cpu_cores()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return int(args.func(args) or 0)
        except ValueError as e:
            _err(args.command, " ".join(str(e).split()))
            return EXIT_BAD_INPUT
        except OSError as e:  # an output that cannot be written
            _err(args.command, f"{e.filename or ''}: {e.strerror or e}".lstrip(": "))
            return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
