"""``python -m sysid.fly``: the command of :mod:`sysid.flighttest.fly`."""

import sys

from .flighttest.fly import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
