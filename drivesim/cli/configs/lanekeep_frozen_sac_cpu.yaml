# SAC as the learner (issue "SAC that adds what imitation cannot", item 2), the paper's design: a
# pretrained fusion encoder frozen as a feature map, the actor and both critics learnt by SAC from
# scratch: no BC actor, no BC term, no prior data. LaneKeep over a pool of training towns (one drawn
# per episode), evaluated on validation-split towns no training set holds:
#   drivesim-train lanekeep_frozen_sac_cpu train.policy.pretrained=BC.pt
# BC.pt: a BC model of these sensors with the target point in the state (drivesim-pretrain on
# navigate_diverse data); only its encoder is read. With the encoder frozen the replay keeps its
# features, so an update trains the MLP heads only and several per env step are affordable; for
# the same reason no image augmentation reaches anything that learns (DrQ's shift acts on images).
# The encoder trained end to end instead (same budget):
#   train.policy.freeze_encoder=false train.algorithm.random_shift_pad=4 train.updates_per_step=1
experiment:
  name: lanekeep_frozen_sac_cpu
  run_dir: runs
  iterations: 100000         # one env step per iteration
  max_minutes: 0             # the budget is the steps above
  device: auto
  torch_threads: 1
env:
  id: DriveSim-LaneKeep-v0
  num_envs: 1
  kwargs:
    town: ["random:0", "random:1", "random:2", "random:3", "random:4", "random:5", "random:6", "random:7",
           "random:8", "random:9", "random:10", "random:11", "random:12", "random:13", "random:14", "random:15"]
    start: random
    max_episode_steps: 1000
    sensors:
      rgb: {width: 64, height: 64}
      depth: {width: 64, height: 64}
      lidar: {num_points: 512, channels: 16, horizontal_resolution_deg: 2.0, ring_width: 64, ring_height: 20}
      state: {route: target}
train:
  seed: 0
  num_steps_per_env: 1
  updates_per_step: 4.0
  random_steps: 5000         # uniform actions first: there is no BC actor to explore with
  learning_starts: 5000
  save_interval: 5000
  keep_checkpoints: 0         # all: each is a point of the held-out learning curve
  save_replay: true          # a resume continues the same run
  log_interval: 500
  algorithm:
    gamma: 0.99
    actor_lr: 3.0e-4
    critic_lr: 3.0e-4
    alpha_lr: 3.0e-4
    init_temperature: 0.1
    batch_size: 256
    bc_weight: 0.0
  policy:
    fusion: cpu
    fusion_overrides:
      vit: {image_size: 64}
      densenet: {image_size: 64}
      pointnet2: {num_points: 512}
    latent_dim: 64
    actor_hidden_dims: [256, 256]
    critic_hidden_dims: [256, 256]
    actor_branches: command
    critic_layer_norm: true
    pretrained: runs/navigate_bc/bc.pt
    pretrained_actor: false    # the actor starts from scratch
    freeze_encoder: true
    residual_scale: 0.0
  replay:
    capacity: auto
    memory_budget_gb: 1.5
eval:
  towns: ["random:2000000", "random:2000001", "random:2000002", "random:2000003"]  # validation split
  starts: [1, 2, 3, 4]
  episodes: 1
  # LaneKeep's own truncation: training episodes stop at 1000 steps (more resets per env step), but
  # the held-out routes are longer than the expert drives in 1000, so a shorter cap would bound
  # route completion below the target for every policy (the curve's expert row shows the ceiling)
  max_episode_steps: 3000
  baselines: [random, expert]
