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

# The main job, the fast path to a driver that sees: render Town01 (map, camera, sensors), record
# expert demonstrations with the sensors (Town01, Start 1-4, two traffic seeds), pretrain the whole fusion model on
# them by behaviour cloning, then drive Town01 with it in command mode (no route waypoints: the
# junction command only) beside the random policy and the scripted expert: the table
# (runs/make_run/eval.md) and MP4s (runs/make_run/videos). Budgeted in episodes and epochs
# (8 episodes, 6 epochs: with 4 episodes and 5 epochs BC drove 5-19 % of the routes), about 25
# minutes on two cores. SAC fine-tuning is not in it: from the BC start it lowered the
# driving so far (README, "Learning from the sensors").
run: setup
	$(VENV)/bin/drivesim-render --town Town01 --start 1 --sensors --out outputs/render
	$(VENV)/bin/drivesim-render dataset "seeds=[0,1]" --out outputs/data/lanekeep_town01 --workers 2
	$(VENV)/bin/drivesim-pretrain --dataset drivesim --data outputs/data/lanekeep_town01 --out runs/make_run/bc
	$(VENV)/bin/drivesim-eval --policy bc=runs/make_run/bc/bc.pt random expert --towns Town01 \
		--starts 1 2 3 4 --seed 100 --max-episode-steps 3000 --video --video-policy bc --workers 2 \
		--out runs/make_run/eval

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
