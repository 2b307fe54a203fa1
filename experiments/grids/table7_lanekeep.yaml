# Table 7 of the paper, lane keeping per town x start point: LaneKeep in command mode (the state
# holds speed, steering, acceleration and the junction command, no route geometry), each variant
# trained on the boxed cell only, Town01 Start 1, and driven on Towns 1-4 x Start 1-4.
#   drivesim-experiment run table7_lanekeep && drivesim-experiment report table7_lanekeep
# Self-contained: the prepare steps record 8 Town01 Start 1 expert episodes, a first BC model
# (fusion full) and one DAgger round of 8 episodes with it (mixed half and half with the expert,
# the expert labelling every frame), once in command mode and once with the route waypoints.
# (With 4 + 4 episodes, the first try of 2026-12-20, BC drove 11 % of its own training route
# with RGB alone and with fusion alike, the same in every cell: too little data to tell sensors
# apart; docs/results/table7_lanekeep_first_try.md.)
# A run: BC on both datasets (4 epochs), then SAC from it (lanekeep_cmd_cpu's recipe: the BC
# encoder frozen, a residual actor, the datasets in the replay) for 10,000 env steps and updates
# on Town01 Start 1, then 16 evaluation episodes (one traffic seed per cell) of at most 3,000 steps.
# Variants: RGB-only, fusion baseline (concatenation), fusion full (SCP + RTA), and the
# privileged `waypoints` row (the same recipe with the next 10 route waypoints in the state: the
# upper reference, not a sensor result); expert and random as reference rows. Depth-only and
# LiDAR-only are left out to keep the grid within 8 hours on the two-core machine with three seeds.
name: table7_lanekeep
seeds: [1, 2, 3]
workers: 2
results: experiments/results/table7_lanekeep  # the ledger: each finished run's tables and logs, committed
cpus_per_run: 1
evaluation:
  env_id: DriveSim-LaneKeep-v0
  towns: [Town01, Town02, Town03, Town04]
  starts: [1, 2, 3, 4]
  traffic_seed: 100
  episodes: 1
  max_episode_steps: 3000
  train_cells: [[Town01, 1]]
prepare:
  - [drivesim-render, dataset, "starts=[1]", "seeds=[0,1,2,3,4,5,6,7]", --workers, "2", --out, "{grid_dir}/data/expert"]
  - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", --out, "{grid_dir}/prepare/bc0",
     max_updates=600]
  - [drivesim-render, dataset, "driver.policy={grid_dir}/prepare/bc0/bc.pt", driver.expert_probability=0.5,
     "starts=[1]", "seeds=[8,9,10,11,12,13,14,15]", --workers, "2", --out, "{grid_dir}/data/dagger"]
  - [drivesim-render, dataset, sensors.state.route=waypoints, privileged=true, "starts=[1]", "seeds=[0,1,2,3,4,5,6,7]", --workers, "2",
     --out, "{grid_dir}/data/expert_waypoints"]
  - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert_waypoints",
     --out, "{grid_dir}/prepare/bc0_waypoints", max_updates=600]
  - [drivesim-render, dataset, sensors.state.route=waypoints, privileged=true, "driver.policy={grid_dir}/prepare/bc0_waypoints/bc.pt",
     driver.expert_probability=0.5, "starts=[1]", "seeds=[8,9,10,11,12,13,14,15]", --workers, "2",
     --out, "{grid_dir}/data/dagger_waypoints"]
variants:
  rgb:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{grid_dir}/data/dagger",
         --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}",
         policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
      - [drivesim-train, lanekeep_cmd_cpu, --run-dir, "{run_dir}/sac", --resume, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, "train.seed={seed}", env.kwargs.start=1,
         "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{grid_dir}/data/dagger]",
         train.policy.fusion_overrides.fusion=baseline, "train.policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  fusion_baseline:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{grid_dir}/data/dagger",
         --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=baseline]
      - [drivesim-train, lanekeep_cmd_cpu, --run-dir, "{run_dir}/sac", --resume, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, "train.seed={seed}", env.kwargs.start=1,
         "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{grid_dir}/data/dagger]",
         train.policy.fusion_overrides.fusion=baseline]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  fusion_full:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{grid_dir}/data/dagger",
         --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=full]
      - [drivesim-train, lanekeep_cmd_cpu, --run-dir, "{run_dir}/sac", --resume, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, "train.seed={seed}", env.kwargs.start=1,
         "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{grid_dir}/data/dagger]",
         train.policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  waypoints:  # privileged: the route geometry in the state
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert_waypoints",
         "{grid_dir}/data/dagger_waypoints", --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}",
         policy.fusion_overrides.fusion=full]
      - [drivesim-train, lanekeep_cmd_cpu, --run-dir, "{run_dir}/sac", --resume, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, "train.seed={seed}", env.kwargs.start=1,
         env.kwargs.sensors.state.route=waypoints,
         "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert_waypoints,{grid_dir}/data/dagger_waypoints]",
         train.policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  expert:  # reference rows: nothing is trained, one evaluation
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
