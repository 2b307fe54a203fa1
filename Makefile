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
# expert demonstrations with the sensors (Town01, Start 1-4), pretrain the fusion model on them by
# behaviour cloning, fine-tune it with SAC in command mode (no route waypoints: the junction
# command only), then the evaluation table on Town01 beside the random policy and the scripted
# expert, and MP4s of the trained policy (runs/lanekeep_cmd_short/videos). Budgeted in episodes,
# epochs and env steps; about 20 minutes on two cores.
run: setup
	$(VENV)/bin/drivesim-render --town Town01 --start 1 --sensors --out outputs/render
	$(VENV)/bin/drivesim-render dataset "seeds=[0]" --out outputs/data/lanekeep_town01_short --workers 2
	$(VENV)/bin/drivesim-pretrain --dataset drivesim --data outputs/data/lanekeep_town01_short epochs=3 \
		--out runs/bc_lanekeep_short
	$(VENV)/bin/drivesim-train lanekeep_cmd_cpu experiment.name=lanekeep_cmd_short experiment.iterations=2000 \
		train.policy.pretrained=runs/bc_lanekeep_short/bc.pt "eval.towns=[Town01]" eval.episodes=1 \
		eval.video=true eval.workers=2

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
