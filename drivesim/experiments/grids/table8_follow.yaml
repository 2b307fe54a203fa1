# Table 8 of the paper, vehicle following per town x start point: Follow in command mode (no route
# geometry, nothing about the lead car in the state: it must be sensed), RGB-only against the
# fusion model (full: SCP + RTA) of RGB, depth, LiDAR and the forward radar, each trained on the
# boxed cell only, Town01 Start 1, and driven on Towns 1-4 x Start 1-4.
#   drivesim-experiment run table8_follow && drivesim-experiment report table8_follow
# Protocol (drivesim/experiments/stats.py): 5 training seeds per variant, 3 traffic seeds (100-102) per
# cell, one pinned commit; success is "followed safely" (the lead kept to the end, no collision).
# Self-contained: the prepare step records Town01 Start 1 expert episodes with the radar. A run,
# all its own: a first BC model of the variant drives a DAgger round (beta 0.5), a second BC model
# on both drives a round alone (beta 0: what puts a lagging learner's states in the data), BC on
# the three datasets (4 epochs), SAC from it (follow_cmd_cpu's recipe) for 10,000 env steps and
# updates on Town01 Start 1, then 48 evaluation episodes of at most 1,200 steps.
# Expected: about 45 min of steps per RGB run and 70 per fusion run beside a second run, so
# 10 runs take about 6 h of wall time on two cores at 2 runs at once.
name: table8_follow
seeds: [1, 2, 3, 4, 5]
workers: 2
results: experiments/results/table8_follow  # the ledger: each finished run's tables and logs, committed
cpus_per_run: 1
evaluation:
  env_id: DriveSim-Follow-v0
  towns: [Town01, Town02, Town03, Town04]
  starts: [1, 2, 3, 4]
  traffic_seed: 100
  episodes: 3
  max_episode_steps: 1200
  train_cells: [[Town01, 1]]
prepare:
  - [drivesim-render, dataset, "tasks=[DriveSim-Follow-v0]", max_episode_steps=1200, sensors.radar.enabled=true, sensors.radar.num_detections=128,
     "starts=[1]", "seeds=[0,1,2,3]", --workers, "2", --out, "{grid_dir}/data/expert"]
variants:
  rgb:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", --out, "{run_dir}/bc0", --threads, "1",
         max_updates=600, "seed={seed}", policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
      - [drivesim-render, dataset, "tasks=[DriveSim-Follow-v0]", max_episode_steps=1200, sensors.radar.enabled=true, sensors.radar.num_detections=128,
         "driver.policy={run_dir}/bc0/bc.pt", driver.expert_probability=0.5, "starts=[1]", "seeds=[4,5,6,7]",
         --workers, "1", --out, "{run_dir}/data/dagger1"]
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{run_dir}/data/dagger1",
         --out, "{run_dir}/bc1", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
      - [drivesim-render, dataset, "tasks=[DriveSim-Follow-v0]", max_episode_steps=1200, sensors.radar.enabled=true, sensors.radar.num_detections=128,
         "driver.policy={run_dir}/bc1/bc.pt", driver.expert_probability=0, "starts=[1]", "seeds=[8,9,10,11]",
         --workers, "1", --out, "{run_dir}/data/dagger2"]
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{run_dir}/data/dagger1",
         "{run_dir}/data/dagger2", --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
      - [drivesim-train, follow_cmd_cpu, --run-dir, "{run_dir}/sac", --resume-or-start, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, train.keep_checkpoints=2, "train.seed={seed}",
         env.kwargs.start=1, "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{run_dir}/data/dagger1,{run_dir}/data/dagger2]",
         train.policy.fusion_overrides.fusion=baseline, "train.policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  fusion_full:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", --out, "{run_dir}/bc0", --threads, "1",
         max_updates=600, "seed={seed}", policy.fusion_overrides.fusion=full, "policy.fusion_overrides.modalities=[rgb,depth,lidar,radar]"]
      - [drivesim-render, dataset, "tasks=[DriveSim-Follow-v0]", max_episode_steps=1200, sensors.radar.enabled=true, sensors.radar.num_detections=128,
         "driver.policy={run_dir}/bc0/bc.pt", driver.expert_probability=0.5, "starts=[1]", "seeds=[4,5,6,7]",
         --workers, "1", --out, "{run_dir}/data/dagger1"]
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{run_dir}/data/dagger1",
         --out, "{run_dir}/bc1", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=full, "policy.fusion_overrides.modalities=[rgb,depth,lidar,radar]"]
      - [drivesim-render, dataset, "tasks=[DriveSim-Follow-v0]", max_episode_steps=1200, sensors.radar.enabled=true, sensors.radar.num_detections=128,
         "driver.policy={run_dir}/bc1/bc.pt", driver.expert_probability=0, "starts=[1]", "seeds=[8,9,10,11]",
         --workers, "1", --out, "{run_dir}/data/dagger2"]
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{run_dir}/data/dagger1",
         "{run_dir}/data/dagger2", --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=full, "policy.fusion_overrides.modalities=[rgb,depth,lidar,radar]"]
      - [drivesim-train, follow_cmd_cpu, --run-dir, "{run_dir}/sac", --resume-or-start, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, train.keep_checkpoints=2, "train.seed={seed}",
         env.kwargs.start=1, "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{run_dir}/data/dagger1,{run_dir}/data/dagger2]",
         train.policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  expert:  # reference rows: nothing is trained, one evaluation
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
