# The held-out driver's test-suite reading (issue "Drive towns it has never seen"): the models
# `heldout128` trained, driven once on the test suite (28 routes x 3 traffic seeds, towns and
# weathers no training set holds). Nothing is trained here: each variant names the `heldout128`
# run of its seed, so run that grid first, choose on its dev report, then read this one to report:
#   drivesim-experiment run heldout128_test && drivesim-experiment report heldout128_test
# `fusion_full` (camera, depth, LiDAR; SCP + RTA) is the headline's fusion row, `rgb` its
# camera-only row, paired by seed and route; the expert and random rows bound the scale. The
# report's provenance names each model's digest, so a model retrained since is seen.
# Expected on two cores: about 25 min of test suite per model at one core, 10 models two at a
# time, plus the reference rows: about 2.5 h.
name: heldout128_test
seeds: [1, 2, 3, 4, 5]
workers: 2
results: experiments/results/heldout128_test
cpus_per_run: 1
evaluation:
  suite: test
variants:
  fusion_full:
    policy: runs/experiments/heldout128/fusion_full/seed{seed}/bc/bc.pt
  rgb:
    policy: runs/experiments/heldout128/rgb/seed{seed}/bc/bc.pt
  expert:
    policy: expert
    seeds: [0]
  random:
    policy: random
    seeds: [0]
