#!/usr/bin/env python
"""drivesim-render, runnable from a checkout as `python tools/render.py` (the code: drivesim/cli/render.py)."""
import sys

from drivesim.cli.render import main

if __name__ == "__main__":
    sys.exit(main())
