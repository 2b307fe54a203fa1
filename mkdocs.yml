# The documentation site: `make docs` builds it into site/ with --strict (a broken link, a missing
# page or a docstring mkdocstrings cannot read fails the build); tests/test_docs.py builds it too.
site_name: drivesim
site_description: Multi-sensor driving RL on SAPIEN / ManiSkill3 with procedural towns
docs_dir: docs
site_dir: site
use_directory_urls: false

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/hooks/cli_reference.py
  - docs/hooks/archive_banner.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details

exclude_docs: |
  hooks/

not_in_nav: |
  results/archive/*
  results/archive/**/*
  results/*_expert_random.md
  results/suite_*_make_run.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Install: install.md
  - Quickstart: quickstart.md
  - The main job (make run): make_run.md
  - Environments:
      - environments/index.md
      - Observations: environments/observations.md
      - Tasks: environments/tasks.md
      - World: environments/world.md
      - Towns: environments/towns.md
  - Sensors: sensors.md
  - Policies: policies.md
  - Training: training.md
  - Imitation: imitation.md
  - Experiments: experiments.md
  - CLI reference: cli.md
  - API reference:
      - api/index.md
      - Environments: api/envs.md
      - Wrappers: api/wrappers.md
      - Evaluation: api/evaluation.md
      - Fusion model and configs: api/policies.md
      - SAC and the runner: api/rl.md
      - Towns (scenes): api/scenes.md
      - Statistics: api/stats.md
  - Benchmarks:
      - Held-out driving suites: benchmark.md
      - Performance: performance.md
  - Architecture: architecture.md
  - Results:
      - results/index.md
      - Table 7 (LaneKeep): results/table7_lanekeep.md
      - Table 8 (Follow): results/table8_follow.md
      - Held-out benchmark: results/benchmark_suite.md
      - Driving unseen towns, pilots: results/heldout_driver_pilots.md
      - SAC over a frozen encoder, references: results/sac_frozen_references.md
      - Navigate, expert and random: results/navigate_expert_random.md
      - Expert and random, LaneKeep and Follow: results/expert_random_tasks.md
      - Archive (superseded): results/archive/index.md
