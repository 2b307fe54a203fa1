# The two commands of the README:
#   make run    set up (system packages, .venv) and run the main job
#   make test   set up and run the test suite
VENV ?= .venv
PY := $(VENV)/bin/python
# Spinning OpenMP workers waste the two shared cores (measured: 2-thread matmuls 3-5x slower).
export OMP_WAIT_POLICY ?= PASSIVE

.PHONY: setup run test test-fast bench render wheel-check
setup:
	bash tools/setup.sh

# The main job: render Town01 (map, camera, sensors), then a short training run of the fusion
# agent on LaneKeep (10 minutes; the shipped lanekeep_cpu config trains 60), ending with its
# evaluation table on Town01 Start 1-4 beside the random policy and the scripted expert.
run: setup
	$(VENV)/bin/drivesim-render --town Town01 --start 1 --sensors --out outputs/render
	$(VENV)/bin/drivesim-train lanekeep_cpu experiment.max_minutes=10 experiment.name=lanekeep_cpu_short \
		"eval.towns=[Town01]" eval.max_episode_steps=1500

test: setup
	$(PY) -m pytest tests -q -p no:dash -p no:cacheprovider

# The edit loop: everything but the tests marked slow (pytest.ini).
test-fast: setup
	$(PY) -m pytest tests -q -p no:dash -p no:cacheprovider -m "not slow"

# A wheel with its dependencies in a fresh venv, then an env made there (minutes).
wheel-check:
	bash tools/check_wheel.sh

bench: setup
	$(VENV)/bin/drivesim-bench render
