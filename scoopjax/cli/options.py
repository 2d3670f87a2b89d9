"""Options shared by several commands: the planning options, the simulated object's mass, the mesh's collision model.

Degrees and millimetres are accepted only where an option says so (``--gamma-range`` deg,
``--d-range`` mm); :func:`planning_kwargs` turns them into SI and checks every value before
anything compiles.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np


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


def add_mesh_options(p: argparse.ArgumentParser) -> None:
    """Add ``--mass KG`` / ``--density KG_M3`` (one or the other) for a simulated mesh.

    Args:
      p: the sub-command's parser.

    Example:
      >>> ap = argparse.ArgumentParser(); add_mesh_options(ap)
      >>> a = ap.parse_args(["--mass", "0.12"]); a.mass, a.density
      (0.12, None)
    """
    g = p.add_mutually_exclusive_group()
    g.add_argument("--mass", type=float, metavar="KG", help="object mass for the simulation (kg)")
    g.add_argument("--density", type=float, metavar="KG_M3", help="object density (kg/m³); mass = density × volume")


COLLISIONS, COACD_BUDGET_S = ("coacd", "hull"), 60.0
"""``scoopjax.sim.mesh.COLLISIONS`` and ``COACD_BUDGET_S``, written out so that building the parser
does not import the simulator (~1 s); tests/test_simulate_cli.py checks that they agree."""


def add_collision_options(p: argparse.ArgumentParser) -> None:
    """Add ``--collision coacd|hull`` and ``--coacd-budget S``: how a mesh becomes physics.

    Args:
      p: the sub-command's parser (see :func:`collision_kw` for how they are read).

    Example:
      >>> ap = argparse.ArgumentParser(); add_collision_options(ap)
      >>> a = ap.parse_args(["--collision", "hull"]); a.collision, a.coacd_budget
      ('hull', 60.0)
    """
    p.add_argument("--collision", choices=COLLISIONS, default="coacd",
                   help="how a mesh becomes physics: coacd (convex parts, default; cached per mesh) or hull (its convex "
                        "hull: instant, but it fills concavities such as a mug's opening)")
    p.add_argument("--coacd-budget", type=float, default=COACD_BUDGET_S, metavar="S",
                   help=f"most seconds for CoACD (default {COACD_BUDGET_S:g}; inf: no limit); past it the convex "
                        "hull is used, with one line saying so")


def collision_kw(args, label: str, indent: str = "") -> dict[str, Any]:
    """``convex_parts`` settings from ``--collision`` and ``--coacd-budget``, progress on stderr.

    Args:
      args: the parsed options of :func:`add_collision_options` (absent ones: coacd, no budget).
      label: the mesh's name in the progress lines.
      indent: put before each progress line.

    Returns:
      dict with ``collision``, ``budget_s`` (s), ``progress`` (a line printer) and ``label``.

    Raises:
      ValueError: a budget that is not a positive number of seconds.

    Example:
      >>> ap = argparse.ArgumentParser(); add_collision_options(ap)
      >>> kw = collision_kw(ap.parse_args([]), "mug.stl"); kw["collision"], kw["budget_s"], kw["label"]
      ('coacd', 60.0, 'mug.stl')
      >>> collision_kw(ap.parse_args(["--coacd-budget", "0"]), "mug.stl")
      Traceback (most recent call last):
      ...
      ValueError: --coacd-budget 0: give a positive number of seconds (inf: no budget)
    """
    budget = getattr(args, "coacd_budget", None)
    if budget is not None and not budget > 0:
        raise ValueError(f"--coacd-budget {budget:g}: give a positive number of seconds (inf: no budget)")

    def progress(line: str) -> None:
        print(indent + line.lstrip(), file=sys.stderr, flush=True)

    return {"collision": getattr(args, "collision", "coacd"), "budget_s": budget, "progress": progress, "label": label}
