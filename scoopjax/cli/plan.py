"""``scoopjax plan FILE [FILE ...]``: plan for object cloud or mesh files (or folders of them)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from scoopjax.cli.format import (
    EXIT_BAD_INPUT,
    EXIT_NO_GRASP,
    EXIT_OK,
    EXIT_SIM_FAILED,
    candidates_table,
    error,
    one_line,
    payload_note,
    sim_line,
    summary,
    worst,
    write_outputs,
)
from scoopjax.cli.options import (
    add_collision_options,
    add_mesh_options,
    add_planning_options,
    collision_kw,
    planning_kwargs,
)


def add_parser(sub) -> argparse.ArgumentParser:
    """``scoopjax plan``'s parser, added to ``sub`` (``add_subparsers()``'s result); its handler,
    :func:`run`, is in ``func``.

    Example:
      >>> ap = argparse.ArgumentParser(); p = add_parser(ap.add_subparsers())
      >>> a = ap.parse_args(["plan", "mug.ply", "--plane-normal", "0", "0", "1", "--scale", "1e-3"])
      >>> a.files, a.scale, a.points, a.collision, a.func is run
      (['mug.ply'], 0.001, 1024, 'coacd', True)
    """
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
    add_mesh_options(p)
    add_collision_options(p)
    p.set_defaults(func=run)
    return p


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


def run(args) -> int:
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
      >>> from scoopjax.cli import build_parser
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     path = os.path.join(tmp, "ball.npy")
      ...     np.save(path, 0.03 * np.random.default_rng(0).normal(size=(100, 3)))
      ...     args = build_parser().parse_args(["plan", path, "--plane-normal", "0", "0", "0"])
      ...     with contextlib.redirect_stderr(io.StringIO()) as err:
      ...         code = run(args)
      >>> code, err.getvalue().split(": error: ")[1].strip()
      (1, "ball.npy: plane_normal is zero: give the sliding plane's normal (unit vector)")
    """
    from scoopjax import io
    from scoopjax.model import cloud as cloud_lib
    from scoopjax.perception.plausibility import NoGrasp

    kw = planning_kwargs(args)
    n, up = np.asarray(args.plane_normal, float), np.asarray(args.up, float)
    cloud_lib.check_up(n, up, names=("--plane-normal", "--up"))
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
            # only a unit mix-up is bad input; a real object larger than the hand is "no grasp" (exit 3)
            io.check_extent(cloud, f, cloud_lib.MAX_EXTENT_M, "any real object to grasp")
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
            hint = ""
            ext = float(np.ptp(np.asarray(cloud, float), axis=0).max())
            if ext > io.MAX_EXTENT_M:  # a real large object, or a file in other units: say how to tell
                hint = f"; the file reads {ext:.3g} m across: if it is not in metres give --scale ({io.scale_hint(ext)})"
            print(f"{f.name}: NO GRASP FOUND ({e.reason}){hint}", flush=True)
            codes.append(EXIT_NO_GRASP)
            continue
        except ValueError as e:
            error("plan", str(e))
            codes.append(EXIT_BAD_INPUT)
            continue
        if many:
            print(one_line(p, label) + f"  ({time.perf_counter() - t_start:.1f} s so far)", flush=True)
        else:
            print(summary(p, f.name))
            if note:
                print(note)
        if cands is not None and not many:
            print(candidates_table(cands))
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
                error("plan", f"{f.name}: --simulate: {e}")
                codes.append(EXIT_BAD_INPUT)
                continue
            print(sim_line(r))
            extra["simulation"] = {"success": bool(r.success), "reason": r.reason, "lift_m": float(r.lift)}
            if not r.success:
                code = EXIT_SIM_FAILED
        write_outputs(cloud, p, _out_path(args.json, f, ".json", many), _out_path(args.png, f, ".png", many), extra,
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
                                     name=mesh_file.stem, **collision_kw(args, mesh_file.name, indent="  "))
    print(f"  {len(sc.parts)} convex parts, mass {sc.mass * 1e3:.0f} g")
    note = payload_note(sc.mass)
    if note:
        print(f"  {note}", file=sys.stderr)
    return sim.simulate(mesh_lib.transform_plan(plan_dict, T), sc, backend=getattr(args, "backend", "mujoco"))

