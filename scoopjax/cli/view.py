"""``scoopjax view PLAN.json``: the interactive 3D viewer in the browser (``scoopjax.cli.viewer``)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> argparse.ArgumentParser:
    """``scoopjax view``'s parser, added to ``sub`` (``add_subparsers()``'s result); its handler,
    :func:`run`, is in ``func``.

    Example:
      >>> ap = argparse.ArgumentParser(); v = add_parser(ap.add_subparsers())
      >>> a = ap.parse_args(["view", "plan.json"]); a.cloud, a.port, a.func is run
      (None, 8080, True)
    """
    v = sub.add_parser("view", help="interactive 3D viewer of a plan in the browser (scoopjax[viewer])")
    v.add_argument("plan", help="plan JSON written by 'scoopjax plan --json'")
    v.add_argument("--cloud", help="the object's cloud or mesh file (default: the plan's source_file)")
    v.add_argument("--scale", type=float, help="coordinate scale of --cloud (default: the plan's)")
    v.add_argument("--port", type=int, default=8080, help="HTTP port (default 8080; the next free one if taken)")
    v.add_argument("--host", default="127.0.0.1", metavar="ADDR",
                   help="address to listen on (default 127.0.0.1: this machine only; another address, e.g. 0.0.0.0, "
                        "exposes the page to the network, with a warning; prefer an SSH tunnel, docs/security.md)")
    v.set_defaults(func=run)
    return v


def run(args) -> int:
    """``scoopjax view PLAN.json``: an interactive 3D viewer in the browser (needs ``scoopjax[viewer]``).

    Args:
      args: the parsed ``view`` arguments (``plan``, ``cloud``, ``port``, ``host``, ``scale``).

    Returns:
      0 when the server was stopped (Ctrl-C).

    Raises:
      ValueError: viser missing (with the install line), an unreadable plan or cloud.

    Example:
      >>> from scoopjax.cli import build_parser
      >>> a = build_parser().parse_args(["view", "plan.json", "--cloud", "mug.ply", "--port", "8081"])
      >>> a.func is run, a.port, a.host  # this machine only, unless --host says otherwise
      (True, 8081, '127.0.0.1')
    """
    from scoopjax.cli import viewer

    return viewer.main(args)
