# The two commands of the README:
#   make run    set up (system packages, .venv) and run the main job
#   make test   set up and run the test suite
VENV ?= .venv
PY := $(VENV)/bin/python
export OMP_NUM_THREADS ?= 1

.PHONY: setup run test bench render
setup:
	bash tools/setup.sh

run: setup
	$(VENV)/bin/drivesim-render --town Town01 --out outputs/render

test: setup
	$(PY) -m pytest tests -q -p no:dash -p no:cacheprovider

bench: setup
	$(VENV)/bin/drivesim-bench render
