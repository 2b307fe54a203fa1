#!/usr/bin/env python
"""drivesim-experiment, runnable from a checkout as `python tools/experiment.py` (the code: drivesim/cli/experiment.py)."""
import sys

from drivesim.cli.experiment import main

if __name__ == "__main__":
    sys.exit(main())
