#!/usr/bin/env python
"""drivesim-eval, runnable from a checkout as `python tools/eval.py` (the code: drivesim/cli/eval.py)."""
import sys

from drivesim.cli.eval import main

if __name__ == "__main__":
    sys.exit(main())
