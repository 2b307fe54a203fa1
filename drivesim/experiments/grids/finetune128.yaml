# SAC fine-tuning of the held-out driver against its own BC start (issue "SAC that adds what
# imitation cannot", item 1):
#   drivesim-experiment run finetune128 && drivesim-experiment report finetune128
# Each seed's BC start is heldout128's `fusion_full` model of that seed (run that grid first; the
# report's provenance names each model's digest). `bc` drives it as it is; `sac` is
# navigate_finetune_cpu from it: BC-SAC over 16 of its training towns, RLPD's symmetric mix with
# heldout128's expert data, LayerNorm critics, 4 updates per env step on the frozen encoder's
# features, a residual of at most 0.1 on the BC actor and a BC pull that decays to nothing; Navigate's
# reward (progress less each infraction's penalty). Both on the dev suite, paired by seed and route.
# The last checkpoint is driven (the budget is fixed): nothing is chosen on the suite.
# Budget per sac run: 30,000 env steps, about 120,000 updates.
# Expected on two cores: a bc row about 17 min of dev suite at one core; a sac run about 1.5 h of
# training at one core beside another job (about 5.5 env steps/s with its 4 updates each, timed
# beside a two-worker collection) and 17 min of dev suite; 10 runs two at a time: about 5 h.
name: finetune128
seeds: [1, 2, 3, 4, 5]
workers: 2
results: experiments/results/finetune128
cpus_per_run: 1
evaluation:
  suite: dev
variants:
  bc:
    policy: runs/experiments/heldout128/fusion_full/seed{seed}/bc/bc.pt
  sac:
    steps:
      - [drivesim-train, navigate_finetune_cpu, --run-dir, "{run_dir}/sac", --resume-or-start, --no-eval, --no-progress,
         "train.seed={seed}", "train.policy.pretrained=runs/experiments/heldout128/fusion_full/seed{seed}/bc/bc.pt",
         "train.prior_data.paths=[runs/experiments/heldout128/data/diverse96]",
         env.kwargs.sensors.rgb.width=128, env.kwargs.sensors.rgb.height=128, env.kwargs.sensors.depth.width=128,
         env.kwargs.sensors.depth.height=128, train.policy.fusion_overrides.vit.image_size=128,
         train.policy.fusion_overrides.fusion=full]
    policy: "{run_dir}/sac"
    curve: "{run_dir}/sac/metrics.csv"
  expert:
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
