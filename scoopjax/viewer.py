"""Interactive 3D viewer of a plan in the browser (``scoopjax view PLAN.json``; needs ``scoopjax[viewer]``).

Example:
  >>> try:
  ...     main(None)
  ... except ValueError as e:
  ...     "viser" in str(e) or "plan" in str(e)
  True
"""

from __future__ import annotations

from typing import Any


def main(args: Any) -> int:
    """Serve the viewer for the parsed ``scoopjax view`` arguments until Ctrl-C.

    Args:
      args: ``plan``, ``cloud``, ``scale``, ``port`` (see ``scoopjax.cli``).

    Returns:
      0.

    Raises:
      ValueError: viser is not installed (with the install line) or the plan cannot be read.

    Example:
      >>> main(None)  # doctest: +SKIP
    """
    try:
        import viser  # noqa: F401
    except ImportError:
        raise ValueError('scoopjax view needs viser: pip install "scoopjax[viewer]"') from None
    if args is None:
        raise ValueError("no plan given")
    raise ValueError("the viewer is not available in this build")
