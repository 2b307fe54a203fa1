#!/usr/bin/env python
"""drivesim-pretrain, runnable from a checkout as `python tools/pretrain.py` (the code: drivesim/cli/pretrain.py)."""
import sys

from drivesim.cli.pretrain import main

if __name__ == "__main__":
    sys.exit(main())
