"""The ``scoopjax`` command line: one module per command, the shared options and output format.

The console script ``scoopjax`` is :func:`main`. Exit codes (the same for every command):
``EXIT_OK`` 0, ``EXIT_BAD_INPUT`` 1 (an input is wrong; the one line on stderr names it and the
fix), ``EXIT_USAGE`` 2 (argparse), ``EXIT_NO_GRASP`` 3 (the planner found no grasp, or the target
is not an object the hand could hold), ``EXIT_SIM_FAILED`` 4 (``simulate``: the plan did not hold
the object in physics).
"""

from scoopjax.cli.main import (
    EXIT_BAD_INPUT,
    EXIT_NO_GRASP,
    EXIT_OK,
    EXIT_SIM_FAILED,
    EXIT_USAGE,
    build_parser,
    main,
)

__all__ = ["EXIT_BAD_INPUT", "EXIT_NO_GRASP", "EXIT_OK", "EXIT_SIM_FAILED", "EXIT_USAGE", "build_parser", "main"]
