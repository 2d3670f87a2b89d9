"""The ``scoopjax`` command line: one module per command, the shared options and output format.

The console script ``scoopjax`` is :func:`main`; each sub-command is a module with
``add_parser(sub)`` and ``run(args) -> int``: :mod:`~scoopjax.cli.demo`, :mod:`~scoopjax.cli.plan`,
:mod:`~scoopjax.cli.simulate`, :mod:`~scoopjax.cli.grasp`, :mod:`~scoopjax.cli.objects`,
:mod:`~scoopjax.cli.view` (the viewer itself: :mod:`~scoopjax.cli.viewer`), and
:mod:`~scoopjax.cli.dataset`, which parses its own options. Options shared by several commands
are in :mod:`~scoopjax.cli.options`, the exit codes, the one-line error and the printed and
written plan in :mod:`~scoopjax.cli.format`.

Exit codes (the same for every command; the table is in :mod:`scoopjax.cli.format`):
``EXIT_OK`` 0, ``EXIT_BAD_INPUT`` 1 (an input is wrong; the one line on stderr names it and the
fix), ``EXIT_USAGE`` 2 (argparse), ``EXIT_NO_GRASP`` 3 (the planner found no grasp, or the target
is not an object the hand could hold), ``EXIT_SIM_FAILED`` 4 (``simulate``: the plan did not hold
the object in physics). JAX's persistent compilation cache is on for every command
(``scoopjax.cache``: ``SCOOPJAX_CACHE_DIR`` moves it, ``SCOOPJAX_CACHE_DIR=off`` disables it).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from scoopjax.cli import demo, grasp, objects, plan, simulate, view
from scoopjax.cli.format import EXIT_BAD_INPUT, EXIT_NO_GRASP, EXIT_OK, EXIT_SIM_FAILED, EXIT_USAGE, error

__all__ = ["EXIT_BAD_INPUT", "EXIT_NO_GRASP", "EXIT_OK", "EXIT_SIM_FAILED", "EXIT_USAGE", "build_parser", "main"]


def _version() -> str:
    import scoopjax

    return f"scoopjax {scoopjax.__version__}"


def _add_dataset_parser(sub) -> None:
    # Listed here for ``scoopjax --help``; ``main`` hands everything after ``dataset`` to
    # ``scoopjax.cli.dataset.main``, which owns its options (``scoopjax dataset --help``).
    d = sub.add_parser("dataset", add_help=False,
                       help="make or resume a scoop-grasp dataset (Parquet shards; local workers or Ray)")
    d.add_argument("args", nargs=argparse.REMAINDER, help="the dataset command's arguments (scoopjax dataset --help)")
    d.set_defaults(func=run_dataset)


def run_dataset(args) -> int:
    """``scoopjax dataset SOURCE --out DIR ...``: :func:`scoopjax.cli.dataset.main` with the arguments.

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
    from scoopjax.cli import dataset

    try:
        return int(dataset.main(list(args.args)) or 0)
    except SystemExit as e:  # its argparse: --help (0) or a usage error (2)
        return int(e.code or 0) if not isinstance(e.code, str) else EXIT_USAGE


SUBCOMMANDS: list = [("demo", demo.add_parser), ("plan", plan.add_parser), ("simulate", simulate.add_parser),
                     ("grasp", grasp.add_parser), ("objects", objects.add_parser), ("view", view.add_parser),
                     ("dataset", _add_dataset_parser)]
"""``(name, builder)`` pairs; a builder adds one sub-command to the parser (one more: append)."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``scoopjax`` command line (one sub-command per :data:`SUBCOMMANDS`).

    Each sub-command stores its handler in ``func``. Degrees and millimetres are accepted only
    where the option says so (``--gamma-range`` deg, ``--d-range`` mm); the rest is SI.

    Returns:
      An ``argparse.ArgumentParser``.

    Example:
      >>> args = build_parser().parse_args(["plan", "mug.ply", "--plane-normal", "0", "0", "1",
      ...                                   "--d-range", "0", "40"])
      >>> args.func is plan.run, args.plane_normal, args.d_range, args.objective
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


INPUT_FILES: dict[str, tuple[tuple[str, str], ...]] = {
    "plan": (("files", "cloud"),),
    "simulate": (("plan", "plan"),),
    "view": (("plan", "plan"), ("cloud", "cloud")),
    "grasp": (("scene", "cloud"), ("depth", "image"), ("rgb", "image")),
}
"""Command → its file arguments (argparse ``dest``) and their kind in ``scoopjax.io.MAX_INPUT_MB``."""


def oversized_input(args: argparse.Namespace) -> str | None:
    """The error line for the first file argument over its input size limit, or None.

    Run on the parsed arguments before anything heavy (JAX) is imported, so that an oversized
    input is refused at once; only existing files are checked (a missing file, or a built-in
    name such as ``table:apple``, is the command's to report). The commands check again when
    they read the file.

    Example:
      >>> import tempfile
      >>> with tempfile.NamedTemporaryFile(suffix=".json") as f:
      ...     _ = f.write(b"x" * 2048); f.flush()
      ...     ok = oversized_input(argparse.Namespace(command="simulate", plan=f.name))
      ...     os.environ["SCOOPJAX_MAX_INPUT_MB"] = "0.001"
      ...     try:
      ...         line = oversized_input(argparse.Namespace(command="simulate", plan=f.name))
      ...     finally:
      ...         del os.environ["SCOOPJAX_MAX_INPUT_MB"]
      >>> ok is None, "more than the limit" in line or "limit" in line
      (True, True)
    """
    from pathlib import Path

    from scoopjax import io

    for dest, kind in INPUT_FILES.get(getattr(args, "command", ""), ()):
        value = getattr(args, dest, None)
        for path in value if isinstance(value, list) else [value]:
            if isinstance(path, str) and Path(path).is_file():
                try:
                    io.check_input_size(path, kind)
                except ValueError as e:
                    return " ".join(str(e).split())
    return None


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
      The exit status (see :mod:`scoopjax.cli.format`): 0, 1 bad input, 2 usage, 3 no grasp, 4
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
        args = argparse.Namespace(command="dataset", args=raw[1:], func=run_dataset)
        return run_dataset(args)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help, --version (0) and usage errors (2)
        return int(e.code or 0) if not isinstance(e.code, str) else EXIT_USAGE
    too_big = oversized_input(args)  # before JAX is imported: an oversized input is refused in a fraction of a second
    if too_big:
        error(args.command, too_big)
        return EXIT_BAD_INPUT
    if "jax" not in sys.modules:  # XLA's C++ log lines ("Very slow compile?") are not for the user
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
            error(args.command, " ".join(str(e).split()))
            return EXIT_BAD_INPUT
        except OSError as e:  # an output that cannot be written
            error(args.command, f"{e.filename or ''}: {e.strerror or e}".lstrip(": "))
            return EXIT_BAD_INPUT

