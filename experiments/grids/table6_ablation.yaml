# Table 6 of the paper, the SCP / RTA ablation, as closed-loop behaviour cloning: the fusion
# model (RGB + depth + LiDAR, command mode) pretrained on the expert + DAgger data of `make run`
# with each fusion mode, three training seeds each. Offline: action and label errors on a
# held-out town (Town02 expert episodes the prepare step records; no model trains on Town02).
# Closed loop: driven on Towns 1-4 x Start 1-4 (Town01 is the only training town), one traffic
# seed per cell (the 16 cells are 16 traffic situations). Needs the datasets `make run` records
# (outputs/data/lanekeep_town01 and outputs/data/lanekeep_town01_dagger).
#   drivesim-experiment run table6_ablation && drivesim-experiment report table6_ablation
# Budget per run: 4 BC epochs (about 2,200 updates) and 16 evaluation episodes of at most
# 3,000 steps.
name: table6_ablation
seeds: [1, 2, 3]
workers: 2
results: experiments/results/table6_ablation  # the ledger: each finished run's tables and logs, committed
cpus_per_run: 1
evaluation:
  env_id: DriveSim-LaneKeep-v0
  towns: [Town01, Town02, Town03, Town04]
  starts: [1, 2, 3, 4]
  traffic_seed: 100
  episodes: 1
  max_episode_steps: 3000
  train_cells: [[Town01, 1], [Town01, 2], [Town01, 3], [Town01, 4]]
prepare:
  - [drivesim-render, dataset, "towns=[Town02]", "seeds=[0]", max_episode_steps=600, --workers, "2",
     --out, "{grid_dir}/data/town02_heldout"]
variants:
  baseline:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, outputs/data/lanekeep_town01, outputs/data/lanekeep_town01_dagger,
         --val-data, "{grid_dir}/data/town02_heldout", --out, "{run_dir}/bc", epochs=4, "seed={seed}", --threads, "1", policy.fusion_overrides.fusion=baseline]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  scp:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, outputs/data/lanekeep_town01, outputs/data/lanekeep_town01_dagger,
         --val-data, "{grid_dir}/data/town02_heldout", --out, "{run_dir}/bc", epochs=4, "seed={seed}", --threads, "1", policy.fusion_overrides.fusion=scp]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  rta:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, outputs/data/lanekeep_town01, outputs/data/lanekeep_town01_dagger,
         --val-data, "{grid_dir}/data/town02_heldout", --out, "{run_dir}/bc", epochs=4, "seed={seed}", --threads, "1", policy.fusion_overrides.fusion=rta]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  full:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, outputs/data/lanekeep_town01, outputs/data/lanekeep_town01_dagger,
         --val-data, "{grid_dir}/data/town02_heldout", --out, "{run_dir}/bc", epochs=4, "seed={seed}", --threads, "1", policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  expert:  # reference rows: nothing is trained, one evaluation
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
