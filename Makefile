# The two commands of the README:
#   make run    set up (system packages, .venv) and run the main job
#   make test   set up and run the test suite
VENV ?= .venv
PY := $(VENV)/bin/python
# Spinning OpenMP workers waste the two shared cores (measured: 2-thread matmuls 3-5x slower).
export OMP_WAIT_POLICY ?= PASSIVE

.PHONY: setup run test bench render
setup:
	bash tools/setup.sh

run: setup
	$(VENV)/bin/drivesim-render --town Town01 --sensors --out outputs/render

test: setup
	$(PY) -m pytest tests -q -p no:dash -p no:cacheprovider

bench: setup
	$(VENV)/bin/drivesim-bench render
