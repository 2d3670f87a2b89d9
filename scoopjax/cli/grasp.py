"""``scoopjax grasp [SCENE | --depth D.png --intrinsics K.json]``: segment a scene, plan on each candidate plane, keep the best."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scoopjax.cli.format import EXIT_NO_GRASP, EXIT_OK, summary, write_outputs


def add_parser(sub) -> argparse.ArgumentParser:
    """``scoopjax grasp``'s parser, added to ``sub`` (``add_subparsers()``'s result); its handler,
    :func:`run`, is in ``func``.

    Example:
      >>> ap = argparse.ArgumentParser(); g = add_parser(ap.add_subparsers())
      >>> a = ap.parse_args(["grasp", "table:apple", "--target-id", "1"])
      >>> a.scene, a.target_id, a.plane, a.json, a.func is run
      ('table:apple', 1, 'auto', 'grasp_plan.json', True)
    """
    g = sub.add_parser("grasp", help="segment a scene, plan on each candidate plane, keep the best")
    g.add_argument("scene", nargs="?", help="scene cloud file (an organised (H, W, 3) .npy, a .pcd/.ply/..., a ROS bag), "
                   "or a built-in scene KIND:OBJECT (table:apple, wall:banana, object:apple, box:box); or --depth")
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
    g.add_argument("--thorough", action="store_true",
                   help="plan with the 4x larger search from the start (population 200, 10 generations; "
                        "SearchConfig.thorough). Without it, that search is tried only when the default one finds "
                        "no grasp on any plane")
    g.add_argument("--seed", type=int, default=0,
                   help="PRNG seed of a built-in scene's rendering and of the search (default 0)")
    g.add_argument("--json", default="grasp_plan.json",
                   help="write the best plan (or why there is none) as JSON (default grasp_plan.json; '': none)")
    g.add_argument("--png", default="grasp_plan.png",
                   help="write the segmentation overlay (image inputs) or the plan report (clouds, built-in scenes) "
                        "(default grasp_plan.png; '': none)")
    g.set_defaults(func=run)
    return g


def run(args) -> int:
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
      >>> from scoopjax.cli import build_parser
      >>> args = build_parser().parse_args(["grasp", "table:apple", "--plane", "wall"])
      >>> run(args)  # an apple on a table: the only candidate plane is the table
      Traceback (most recent call last):
      ...
      ValueError: no candidate plane of kind 'wall'; candidates: table
    """
    import jax

    import scoopjax
    from scoopjax.data import synthetic as scene_lib
    from scoopjax.perception import rosbag, segment, sensors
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
        got = rosbag.read_rosbag(src, depth_scale=1000.0 if args.depth_scale is None else args.depth_scale)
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
    from scoopjax.planning.search import SearchConfig

    cloud = seg.object_cloud
    reasons = pipeline.check_planes(seg, planes)
    best = None
    # The default search first; where it finds no grasp on any plane, the 4x larger one (a narrow
    # feasible region, e.g. an object lying against a wall, is often missed by 50 x 10 samples).
    searches = [SearchConfig.thorough()] if args.thorough else [None, SearchConfig.thorough()]
    for attempt, search in enumerate(searches):
        if attempt:
            if best is None or best[0][0]:
                break
            print("no grasp with the default search: trying the 4x larger one (--thorough)")
        for i, (pl, why) in enumerate(zip(planes, reasons, strict=True)):
            head = f"plane {i} ({pl.kind}, {pl.evidence} contact): normal {np.round(pl.normal, 3).tolist()}"
            if why is not None:
                if not attempt:
                    print(f"{head}, not planned: {why}")
                continue
            # The other surfaces the object touches bound the hand: its fingers, scoop and palm must
            # stay on their free (object) side while sliding on this one.
            others = [[*q.normal, q.offset] for q in seg.candidates if q is not pl]
            p = scoopjax.plan(cloud, pl.normal, key=jax.random.key(args.seed), obstacles=others or None,
                              search=search)
            found = bool(p.grasp_found)
            print(f"{head}, fitness {float(p.fitness):.4f}, "
                  f"{'grasp' if found else 'no grasp (' + p.no_grasp_reason + ')'}")
            rank = (found, float(p.fitness))
            if best is None or rank > best[0]:
                best = (rank, pl, p, others)
    if best is None:
        why = "; ".join(f"{pl.kind}: {r}" for pl, r in zip(planes, reasons, strict=True))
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
    print(summary(p, f"scene object (plane: {pl.kind})"))
    extra = {"sliding_plane": pl.kind, "sliding_plane_normal": [float(c) for c in pl.normal],
             "sliding_plane_offset": float(pl.offset), "sliding_plane_evidence": pl.evidence,
             "target_id": seg.target_id, "noise_sigma_1m_mm": seg.sigma_1m * 1e3}
    write_outputs(cloud, p, args.json, None if capture is not None else args.png, extra=extra,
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
