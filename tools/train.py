#!/usr/bin/env python
"""drivesim-train, runnable from a checkout as `python tools/train.py` (the code: drivesim/cli/train.py)."""
import sys

from drivesim.cli.train import main

if __name__ == "__main__":
    sys.exit(main())
