# The two commands of the README:
#   make run    set up (system packages, .venv) and run the main job
#   make test   set up and run the test suite
VENV ?= .venv
PY := $(VENV)/bin/python
# Spinning OpenMP workers waste the two shared cores (measured: 2-thread matmuls 3-5x slower).
export OMP_WAIT_POLICY ?= PASSIVE

.PHONY: setup run test test-fast bench render wheel-check docs
setup:
	bash tools/setup.sh

# The main job, the fast path to a driver that sees, in command mode (no route waypoints: the
# junction command only): render Town01 (map, camera, sensors); record expert demonstrations
# with the sensors (Town01, Start 1-4, traffic seeds 0, 1); a first BC model (600 updates) that
# only has to drive well enough for one DAgger round: it drives (mixed half and half with the
# expert) over new traffic seeds while the expert labels every frame; the BC model trained on
# both (2,000 updates) and a short SAC fine-tune from it (lanekeep_cmd_cpu, 4,000 env steps)
# then drive Town01 beside the random policy and the scripted expert: the table
# (runs/make_run/eval/eval.md) and MP4s (runs/make_run/eval/videos). Budgeted in episodes, env steps and
# updates (README, "The two commands", for its wall time).
run: setup
	$(VENV)/bin/drivesim-render --towns Town01 --starts 1 --sensors --out outputs/render
	$(VENV)/bin/drivesim-render dataset "seeds=[0,1]" --out outputs/data/lanekeep_town01 --workers 2
	$(VENV)/bin/drivesim-pretrain --dataset drivesim --data outputs/data/lanekeep_town01 --out runs/make_run/bc0 \
		max_updates=600
	$(VENV)/bin/drivesim-render dataset driver.policy=runs/make_run/bc0/bc.pt driver.expert_probability=0.5 \
		"seeds=[2,3]" --out outputs/data/lanekeep_town01_dagger --workers 2
	$(VENV)/bin/drivesim-pretrain --dataset drivesim --data outputs/data/lanekeep_town01 \
		outputs/data/lanekeep_town01_dagger --out runs/make_run/bc max_updates=2000
	$(VENV)/bin/drivesim-train lanekeep_cmd_cpu experiment.iterations=4000 train.prior_data.critic_updates=2000 \
		--run-dir runs/make_run/sac --no-eval
	$(VENV)/bin/drivesim-eval --policy sac=runs/make_run/sac bc=runs/make_run/bc/bc.pt random expert --towns Town01 \
		--starts 1 2 3 4 --seed 100 --max-episode-steps 3000 --video --video-policy sac --workers 2 \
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

# The documentation site (mkdocs.yml) into site/: a broken link, a missing page or a docstring
# mkdocstrings cannot read fails the build; the CLI reference is written from the programs' --help.
docs: setup
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict
