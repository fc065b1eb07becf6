"""``python -m sysid.tune``: the command of :mod:`sysid.compare.tune`."""

import sys

from .compare.tune import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
