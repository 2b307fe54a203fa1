#!/usr/bin/env python
"""drivesim-bench, runnable from a checkout as `python tools/bench.py` (the code: drivesim/cli/bench.py)."""
import sys

from drivesim.cli.bench import main

if __name__ == "__main__":
    sys.exit(main())
