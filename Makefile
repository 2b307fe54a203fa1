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

# The main job, a driver for towns it has never seen: render Town01 (map, camera, sensors);
# record expert demonstrations with the sensors on Navigate's random routes over 8 procedural
# towns of the train split (one episode each, weather and traffic drawn per episode); a first
# command-branched BC model (600 updates) that only has to drive well enough for one DAgger
# round: it drives (mixed half and half with the expert) 8 more episodes while the expert labels
# every frame; the BC model trained on both (2,000 updates) then drives three routes of the dev
# suite, in towns no training set holds, beside the random policy and the scripted expert: the
# report (runs/make_run/eval/report.md). Budgeted in episodes and updates (README, "The two
# commands", for its wall time).
run: setup
	$(VENV)/bin/drivesim-render --towns Town01 --starts 1 --sensors --out outputs/render
	$(VENV)/bin/drivesim-render dataset navigate_diverse random_towns=8 "seeds=[0]" --workers 2 \
		--out outputs/data/navigate_towns8
	$(VENV)/bin/drivesim-pretrain --dataset drivesim --data outputs/data/navigate_towns8 --out runs/make_run/bc0 \
		max_updates=600 policy.actor_branches=command
	$(VENV)/bin/drivesim-render dataset navigate_diverse random_towns=8 "seeds=[1]" --workers 2 \
		driver.policy=runs/make_run/bc0/bc.pt driver.expert_probability=0.5 --out outputs/data/navigate_towns8_dagger
	$(VENV)/bin/drivesim-pretrain --dataset drivesim --data outputs/data/navigate_towns8 \
		outputs/data/navigate_towns8_dagger --out runs/make_run/bc max_updates=2000 policy.actor_branches=command
	$(VENV)/bin/drivesim-eval --suite dev --routes dev-000 dev-001 dev-011 --policy bc=runs/make_run/bc/bc.pt \
		expert random --workers 2 --out runs/make_run/eval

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
