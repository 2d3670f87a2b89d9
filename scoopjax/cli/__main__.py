"""``python -m scoopjax.cli ...``: the same as the ``scoopjax`` console script."""

import sys

from scoopjax.cli import main

sys.exit(main())
