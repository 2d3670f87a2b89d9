"""``scoopjax simulate PLAN.json``: execute a plan in MuJoCo on a built-in object or the user's mesh."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from scoopjax.cli.format import EXIT_OK, EXIT_SIM_FAILED, payload_note
from scoopjax.cli.options import add_collision_options, add_mesh_options, collision_kw
from scoopjax.spatial import quat_to_matrix


def add_parser(sub) -> argparse.ArgumentParser:
    """``scoopjax simulate``'s parser, added to ``sub`` (``add_subparsers()``'s result); its handler,
    :func:`run`, is in ``func``.

    Example:
      >>> ap = argparse.ArgumentParser(); s = add_parser(ap.add_subparsers())
      >>> a = ap.parse_args(["simulate", "plan.json", "--object", "box", "--scene", "wall"])
      >>> a.object, a.mesh, a.scene, a.backend, a.func is run
      ('box', None, 'wall', 'mujoco', True)
    """
    s = sub.add_parser("simulate", help="execute a plan JSON in MuJoCo")
    s.add_argument("plan", help="plan JSON written by 'scoopjax plan --json'")
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--object", help="built-in object name (see 'scoopjax objects')")
    g.add_argument("--mesh", help="the object's mesh file, in the frame the plan was made in")
    s.add_argument("--scale", type=float, default=None,
                   help="mesh coordinate scale (1e-3 for a file in mm; default: the plan's recorded scale, else 1)")
    add_mesh_options(s)
    add_collision_options(s)
    s.add_argument("--scene", choices=("table", "wall"), default="table",
                   help="the object alone on a table, or touching a wall beyond it along the plan's slide")
    s.add_argument("--pose", default="default", help="rest pose of a built-in object (see 'scoopjax objects')")
    s.add_argument("--force", action="store_true",
                   help="simulate a plan made for another object or mesh (its JSON's source) anyway, with a warning")
    s.add_argument("--backend", choices=("mujoco", "mjx"), default="mujoco",
                   help="physics: mujoco (C MuJoCo, default) or mjx (MuJoCo XLA, the batched JAX engine)")
    s.add_argument("--video", help="write a video of the execution (.mp4 needs scoopjax[video]; or .gif)")
    s.set_defaults(func=run)
    return s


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

    R = quat_to_matrix(sc.object_quat)  # MuJoCo's (w, x, y, z)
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
    from scoopjax.sim.scene import SimScene

    x = np.asarray(plan_sim["T_world_hand"], np.float64)[:3, 0].copy()
    x[2] = 0.0
    if np.linalg.norm(x) < 1e-6:
        raise ValueError("--scene wall: the plan's slide direction is along the table normal")
    yaw = -math.atan2(x[1], x[0])
    c, s_ = math.cos(yaw), math.sin(yaw)
    M = np.eye(4)
    M[:3, :3] = [[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]
    R_o = quat_to_matrix(scene.object_quat)  # (w, x, y, z)
    world = [(np.asarray(p, np.float64) @ R_o.T + scene.object_pos) @ M[:3, :3].T for p in scene.parts]
    allv = np.concatenate(world)
    M[:2, 3] = -0.5 * (allv[:, :2].min(0) + allv[:, :2].max(0))
    world = [w + np.array([M[0, 3], M[1, 3], 0.0]) for w in world]
    sc = SimScene.on_table(world, scene.mass, wall=0.0, name=scene.name)
    return sc, M @ np.asarray(T_sim_file, np.float64)


def run(args) -> int:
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
      >>> from scoopjax.cli import build_parser
      >>> with tempfile.TemporaryDirectory() as tmp:
      ...     path = os.path.join(tmp, "plan.json")
      ...     with open(path, "w") as f:
      ...         json.dump(sim.box_plan(sim.SimScene.from_object("box")), f)
      ...     run(build_parser().parse_args(["simulate", path, "--object", "box"]))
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
        kw = collision_kw(args, mesh_file.name)  # options checked before the mesh is read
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
    note = payload_note(sc.mass)
    if note:
        print(note, file=sys.stderr)
    try:
        r = sim.simulate(d, sc, backend=args.backend)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None
    print(f"{'SUCCESS' if r.success else 'FAILURE'}" + (f": {r.reason}" if r.reason else ""))
    if args.video:
        from scoopjax.sim import render

        print(f"wrote {render.render_video(d, sc, args.video, result=r)}")
    return EXIT_OK if r.success else EXIT_SIM_FAILED
