# Table 7 of the paper, lane keeping per town x start point: LaneKeep in command mode (the state
# holds speed, steering, acceleration and the junction command, no route geometry), each variant
# trained on the boxed cell only, Town01 Start 1, and driven on Towns 1-4 x Start 1-4.
#   drivesim-experiment run table7_lanekeep && drivesim-experiment report table7_lanekeep
# The question: does fusing RGB, depth and LiDAR (SCP + RTA) drive better than RGB alone?
# Protocol (the evidence rules of drivesim/experiments/stats.py): 5 training seeds per variant, each cell
# driven on 3 traffic seeds (100-102), the grid pinned to one commit.
# Self-contained: the prepare step records 8 Town01 Start 1 expert episodes. A run, all its own:
# a first BC model of the variant (600 updates) drives one DAgger round of 8 episodes (mixed half
# and half with the expert, the expert labelling every frame), so each variant learns from the
# states its own policy reaches; BC on both datasets (4 epochs); SAC from it (lanekeep_cmd_cpu's
# recipe: the BC encoder frozen, a residual actor, the datasets in the replay) for 10,000 env
# steps and updates on Town01 Start 1; then 48 evaluation episodes of at most 3,000 steps.
# Cut to keep 5 seeds affordable: the concatenation baseline (SCP / RTA is Table 6's question,
# asked on held-out towns) and the privileged waypoints row (a reference, no sensor question).
# Expected (timed on seed 1, beside a second run): 26 min of steps per RGB run and 44 per fusion
# run, so the 10 runs take about 3 h of wall time on two cores at 2 runs at once.
name: table7_lanekeep
seeds: [1, 2, 3, 4, 5]
workers: 2
results: experiments/results/table7_lanekeep  # the ledger: each finished run's tables and logs, committed
cpus_per_run: 1
evaluation:
  env_id: DriveSim-LaneKeep-v0
  towns: [Town01, Town02, Town03, Town04]
  starts: [1, 2, 3, 4]
  traffic_seed: 100
  episodes: 3
  max_episode_steps: 3000
  train_cells: [[Town01, 1]]
prepare:
  - [drivesim-render, dataset, "starts=[1]", "seeds=[0,1,2,3,4,5,6,7]", --workers, "2", --out, "{grid_dir}/data/expert"]
variants:
  rgb:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", --out, "{run_dir}/bc0", --threads, "1",
         max_updates=600, "seed={seed}", policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
      - [drivesim-render, dataset, "driver.policy={run_dir}/bc0/bc.pt", driver.expert_probability=0.5, "starts=[1]",
         "seeds=[8,9,10,11,12,13,14,15]", --workers, "1", --out, "{run_dir}/data/dagger"]
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{run_dir}/data/dagger",
         --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
      - [drivesim-train, lanekeep_cmd_cpu, --run-dir, "{run_dir}/sac", --resume, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, train.keep_checkpoints=2, "train.seed={seed}",
         env.kwargs.start=1, "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{run_dir}/data/dagger]", train.policy.fusion_overrides.fusion=baseline, "train.policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  fusion_full:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", --out, "{run_dir}/bc0", --threads, "1",
         max_updates=600, "seed={seed}", policy.fusion_overrides.fusion=full]
      - [drivesim-render, dataset, "driver.policy={run_dir}/bc0/bc.pt", driver.expert_probability=0.5, "starts=[1]",
         "seeds=[8,9,10,11,12,13,14,15]", --workers, "1", --out, "{run_dir}/data/dagger"]
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/expert", "{run_dir}/data/dagger",
         --out, "{run_dir}/bc", --threads, "1", epochs=4, "seed={seed}", policy.fusion_overrides.fusion=full]
      - [drivesim-train, lanekeep_cmd_cpu, --run-dir, "{run_dir}/sac", --resume, --no-eval, --no-progress,
         experiment.iterations=10000, train.save_interval=2000, train.keep_checkpoints=2, "train.seed={seed}",
         env.kwargs.start=1, "train.policy.pretrained={run_dir}/bc/bc.pt", train.prior_data.critic_updates=2000,
         "train.prior_data.paths=[{grid_dir}/data/expert,{run_dir}/data/dagger]", train.policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  expert:  # reference rows: nothing is trained, one evaluation
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
