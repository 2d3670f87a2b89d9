"""``scoopjax objects``: list the built-in objects, their mass, size and rest poses."""

from __future__ import annotations

import argparse

from scoopjax.cli.format import EXIT_OK


def add_parser(sub) -> argparse.ArgumentParser:
    """``scoopjax objects``'s parser, added to ``sub`` (``add_subparsers()``'s result); its handler,
    :func:`run`, is in ``func``.

    Example:
      >>> ap = argparse.ArgumentParser(); o = add_parser(ap.add_subparsers())
      >>> ap.parse_args(["objects"]).func is run
      True
    """
    o = sub.add_parser("objects", help="list the built-in objects and their rest poses")
    o.set_defaults(func=run)
    return o


def run(args) -> int:
    """``scoopjax objects``: list the built-in objects, their mass, size and rest poses.

    Args:
      args: the parsed ``objects`` arguments (none).

    Returns:
      0.

    Example:
      >>> import contextlib, io
      >>> from scoopjax.cli import build_parser
      >>> with contextlib.redirect_stdout(io.StringIO()) as out:
      ...     code = run(build_parser().parse_args(["objects"]))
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
