# The generalisation curve (issue "Drive towns it has never seen", item 3): held-out driving score
# and route completion on the dev suite's 12 validation-split towns against the number of training
# towns, 1, 4, 16 and 64, at equal data (64 expert episodes of navigate_diverse per point), for the
# fusion model (RGB + depth + LiDAR, SCP + RTA) and RGB-only, both with CIL's command branches and
# the target point in the state. MetaDrive's question: where does held-out performance stop rising?
#   drivesim-experiment run curve_towns && drivesim-experiment report curve_towns
# The points are nested, so the prepare step collects their union once (208 episodes): the 64
# episodes of the first training town, 16 of the next 3, 4 of the next 12 and 1 of the next 48.
# A point takes the K lowest seeds of each town of the folders it reads (--per-town K): 1 town x
# 64, 4 x 16, 16 x 4, 64 x 1. The weather is drawn per episode (sun up, 7-17 h), the traffic
# density cycles over each town's episodes. A run is BC of the variant at 4,000 updates of 32
# frames (about 2 epochs, no DAgger: the curve asks what the towns give at equal expert data),
# then the dev suite (36 episodes). The dev suite picks the town count for Table 6; the test suite
# is not read here.
# Expected on two cores: the prepare about 1.7 h (208 episodes, about 200k frames at 34 frames/s
# with 2 workers); a run about 11 min of BC and 20 min of dev suite at one core, so the 24 runs
# take about 6.5 h at 2 runs at once, and the expert and random rows about 30 min.
name: curve_towns
seeds: [1, 2, 3]
workers: 2
results: experiments/results/curve_towns  # the ledger: each finished run's tables and logs, committed
cpus_per_run: 1
sweep_axis: training towns  # the report's curve: each variant's sweep is [model, towns]
evaluation:
  suite: dev
prepare:  # the four folders of the union; the 1-town one keeps both workers busy (a job per density)
  - [drivesim-render, dataset, navigate_diverse, random_towns=1,
     "seeds=[0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35,36,37,38,39,40,41,42,43,44,45,46,47,48,49,50,51,52,53,54,55,56,57,58,59,60,61,62,63]",
     --workers, "2", --no-progress, --out, "{grid_dir}/data/towns1"]
  - [drivesim-render, dataset, navigate_diverse, random_towns=3, random_towns_offset=1,
     "seeds=[0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15]", --workers, "2", --no-progress, --out, "{grid_dir}/data/towns4"]
  - [drivesim-render, dataset, navigate_diverse, random_towns=12, random_towns_offset=4, "seeds=[0,1,2,3]",
     --workers, "2", --no-progress, --out, "{grid_dir}/data/towns16"]
  - [drivesim-render, dataset, navigate_diverse, random_towns=48, random_towns_offset=16, "seeds=[0]",
     --workers, "2", --no-progress, --out, "{grid_dir}/data/towns64"]
variants:
  fusion_towns1:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1",
         --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [fusion, 1]
  fusion_towns4:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1", "{grid_dir}/data/towns4",
         --per-town, "16", --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [fusion, 4]
  fusion_towns16:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1", "{grid_dir}/data/towns4", "{grid_dir}/data/towns16",
         --per-town, "4", --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [fusion, 16]
  fusion_towns64:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1", "{grid_dir}/data/towns4", "{grid_dir}/data/towns16", "{grid_dir}/data/towns64",
         --per-town, "1", --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [fusion, 64]
  rgb_towns1:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1",
         --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [rgb, 1]
  rgb_towns4:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1", "{grid_dir}/data/towns4",
         --per-town, "16", --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [rgb, 4]
  rgb_towns16:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1", "{grid_dir}/data/towns4", "{grid_dir}/data/towns16",
         --per-town, "4", --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [rgb, 16]
  rgb_towns64:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/towns1", "{grid_dir}/data/towns4", "{grid_dir}/data/towns16", "{grid_dir}/data/towns64",
         --per-town, "1", --out, "{run_dir}/bc", --threads, "1", max_updates=4000, "seed={seed}",
         policy.actor_branches=command, policy.fusion_overrides.fusion=baseline, "policy.fusion_overrides.modalities=[rgb]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
    sweep: [rgb, 64]
  expert:  # reference rows: nothing is trained, one evaluation
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
