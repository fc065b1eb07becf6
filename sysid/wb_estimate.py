"""``python -m sysid.wb_estimate``: the command of :mod:`sysid.weight_balance.estimate`."""

import sys

from .weight_balance.estimate import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
