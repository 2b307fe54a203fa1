# The held-out driver at 128 px over training seeds (issue "Drive towns it has never seen": the
# headline's fusion policy beside RGB-only, and the paper's Table 6 on the held-out dev suite):
#   drivesim-experiment run heldout128 && drivesim-experiment report heldout128
# Data: 96 navigate_diverse training towns, one expert episode each (about 97k frames; weather drawn
# per episode, traffic density cycling 1-4), camera and depth at 128 x 128 px, LiDAR 512 points, the
# state's full ego entries and the target point + command (the leaderboard's route signal; no lane
# geometry). A run: BC of its variant (command-branched actor, the auxiliary heads below, 4,000
# updates of 32 frames, about 1.5 passes), then the dev suite (12 validation-split routes x 3
# traffic seeds). Table 6's four fusion modes (baseline, + SCP, + RTA, full = SCP + RTA) on all
# three sensors; `fusion_full` is also the headline's fusion row and `rgb` its camera-only row
# (paired by seed and route). The recipe was chosen on dev pilots of one seed each; the test suite
# is not read here.
# Expected on two cores: the prepare about 0.6 h (97k frames at about 44 frames/s on 2 workers);
# a run about 15 min of BC at one core and 15-20 min of dev suite at one core, two runs at once
# (about 9 GB of memory each), so the 25 runs take about 7 h and the expert and random rows about
# 0.5 h: about 8 h in all, in chunks (a killed grid goes on where it stopped).
name: heldout128
seeds: [1, 2, 3, 4, 5]
workers: 2
results: experiments/results/heldout128  # the ledger: each finished run's tables and logs, committed
cpus_per_run: 1
evaluation:
  suite: dev
prepare:
  - [drivesim-render, dataset, navigate_diverse, random_towns=96, "seeds=[0]", sensors.rgb.width=128,
     sensors.rgb.height=128, sensors.depth.width=128, sensors.depth.height=128, --workers, "2", --no-progress,
     --out, "{grid_dir}/data/diverse96"]
variants:
  fusion_full:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", --out, "{run_dir}/bc",
         --threads, "1", --resume-or-start, max_updates=4000, "seed={seed}", policy.actor_branches=command,
         policy.fusion_overrides.vit.image_size=128, policy.fusion_overrides.fusion=full,
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  fusion_baseline:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", --out, "{run_dir}/bc",
         --threads, "1", --resume-or-start, max_updates=4000, "seed={seed}", policy.actor_branches=command,
         policy.fusion_overrides.vit.image_size=128, policy.fusion_overrides.fusion=baseline,
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  fusion_scp:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", --out, "{run_dir}/bc",
         --threads, "1", --resume-or-start, max_updates=4000, "seed={seed}", policy.actor_branches=command,
         policy.fusion_overrides.vit.image_size=128, policy.fusion_overrides.fusion=scp,
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  fusion_rta:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", --out, "{run_dir}/bc",
         --threads, "1", --resume-or-start, max_updates=4000, "seed={seed}", policy.actor_branches=command,
         policy.fusion_overrides.vit.image_size=128, policy.fusion_overrides.fusion=rta,
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  rgb:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", --out, "{run_dir}/bc",
         --threads, "1", --resume-or-start, max_updates=4000, "seed={seed}", policy.actor_branches=command,
         policy.fusion_overrides.vit.image_size=128, policy.fusion_overrides.fusion=baseline,
         "policy.fusion_overrides.modalities=[rgb]",
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  expert:  # reference rows: nothing is trained, one evaluation
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
