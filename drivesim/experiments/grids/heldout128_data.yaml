# Does twice the expert data lift the held-out driver, at equal updates? (issue "Drive towns it has
# never seen": the lever before recipe changes, since one-seed pilots of the 128-px recipe lie within
# the spread of its training seeds):
#   drivesim-experiment run heldout128_data && drivesim-experiment report heldout128_data
# Two rows on the dev suite, 5 training seeds each, paired by seed:
#   data1_8k   heldout128's 96 training towns, 8,000 updates
#   data2_8k   twice the data (a second chunk of 96 other training towns, random:96-191), 8,000 updates
# Both stream their frames from the shards with the same window (both chunks exceed memory beside a
# grid, and an in-memory row beside a streamed one would change the sampling with the data), so
# data2_8k against data1_8k is the data's effect alone. The recipe is heldout128's otherwise (full
# fusion, command branches, the heads below); heldout128's fusion_full (4,000 updates in memory) is
# another grid's row, read beside this one, not paired with it.
# Its diverse96 holds the same episodes as heldout128's (same config), so hard-linking them in skips
# re-collecting them (the prepare's digest check still runs):
#   mkdir -p runs/experiments/heldout128_data/data && cp -al runs/experiments/heldout128/data/diverse96 \
#     runs/experiments/heldout128_data/data/
# Expected on two cores: the prepare 0.6-1.1 h for the new chunk (97k frames on 2 workers; as much
# again without the link); a run about 45 min of streamed BC (docs/performance.md) and 15-20 min of
# dev suite at one core; the 10 runs two at a time about 5.2 h: about 6.5 h in all, in chunks (a
# killed grid goes on where it stopped).
name: heldout128_data
seeds: [1, 2, 3, 4, 5]
workers: 2
results: experiments/results/heldout128_data
cpus_per_run: 1
evaluation:
  suite: dev
prepare:
  - [drivesim-render, dataset, navigate_diverse, random_towns=96, "seeds=[0]", sensors.rgb.width=128,
     sensors.rgb.height=128, sensors.depth.width=128, sensors.depth.height=128, --workers, "2", --no-progress,
     --out, "{grid_dir}/data/diverse96"]
  - [drivesim-render, dataset, navigate_diverse, random_towns=96, random_towns_offset=96, "seeds=[0]",
     sensors.rgb.width=128, sensors.rgb.height=128, sensors.depth.width=128, sensors.depth.height=128,
     --workers, "2", --no-progress, --out, "{grid_dir}/data/diverse96b"]
variants:
  data1_8k:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", --out, "{run_dir}/bc",
         --threads, "1", --resume-or-start, max_updates=8000, "seed={seed}", stream_window=8,
         policy.actor_branches=command,
         policy.fusion_overrides.vit.image_size=128, policy.fusion_overrides.fusion=full,
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
  data2_8k:
    steps:
      - [drivesim-pretrain, --dataset, drivesim, --data, "{grid_dir}/data/diverse96", "{grid_dir}/data/diverse96b",
         --out, "{run_dir}/bc", --threads, "1", --resume-or-start, max_updates=8000, "seed={seed}", stream_window=8,
         policy.actor_branches=command, policy.fusion_overrides.vit.image_size=128,
         policy.fusion_overrides.fusion=full,
         "aux_labels=[lateral_error,heading_error,junction_distance,lead_distance,lead_relative_speed,curvature_ahead,light_red,target_speed,speed]"]
    policy: "{run_dir}/bc/bc.pt"
    metrics: "{run_dir}/bc/metrics.csv"
