# Follow on Town01 from the sensors alone: the state holds speed, steering, acceleration and the
# junction *command* (no route waypoints, nothing about the lead car: it must be sensed). The fusion
# model (`cpu`, at 64 px / 512 points) fuses RGB, depth, LiDAR and the forward radar, whose radial
# velocities are what tells a lead pulling away from one that stays (docs/results/archive/follow_from_sensors.md).
# SAC fine-tunes a BC model trained on expert data and DAgger rounds with the same sensors:
#   S="sensors.radar.enabled=true sensors.radar.num_detections=128"
#   drivesim-render dataset "tasks=[DriveSim-Follow-v0]" max_episode_steps=1200 $S --out data/follow_town01
#   drivesim-pretrain --dataset drivesim --data data/follow_town01 --out runs/bc_follow \
#       "policy.fusion_overrides.modalities=[rgb,depth,lidar,radar]"
#   (then DAgger rounds: drivesim-render dataset ... driver.policy=runs/bc_follow/bc.pt, and BC on all of them;
#   three rounds with driver.expert_probability=0.5, then one with 0: the model drives alone, which is
#   what put a lagging learner's states in the data and met the target)
#   drivesim-train follow_cmd_cpu
# The recipe is LaneKeep's: the BC encoder frozen, a residual actor of at most 0.1 on the BC actor,
# sigma capped, the dataset's transitions in the replay with the critic fitted first, a pull towards
# the BC actor. For SAC from scratch at the same budget: train.policy.pretrained=null
# train.policy.pretrained_actor=false train.policy.freeze_encoder=false train.policy.residual_scale=0
# train.policy.log_std_max=2 train.algorithm.bc_weight=0 "train.prior_data.paths=[]"
# train.prior_data.critic_updates=0 train.random_steps=1000 train.algorithm.actor_warmup_updates=0.
# The budget is in env steps (iterations) and updates (updates_per_step).
experiment:
  name: follow_cmd_cpu
  run_dir: runs
  iterations: 10000          # one env step per iteration
  max_minutes: 0             # no wall-clock cap: the budget is the steps above
  device: auto
  torch_threads: 1
env:
  id: DriveSim-Follow-v0
  num_envs: 1
  kwargs:
    town: Town01
    start: random
    max_episode_steps: 1200
    sensors:
      rgb: {width: 64, height: 64}
      depth: {width: 64, height: 64}
      lidar: {num_points: 512, channels: 16, horizontal_resolution_deg: 2.0, ring_width: 64, ring_height: 20}
      radar: {enabled: true, num_detections: 128}
      state: {route: command}
train:
  seed: 0
  num_steps_per_env: 1
  updates_per_step: 1.0      # cheap: with the encoder frozen an update trains the MLP heads on stored features
  random_steps: 0            # the pretrained actor explores from the first step
  learning_starts: 1000
  save_interval: 500
  keep_checkpoints: 3
  log_interval: 50
  algorithm:
    gamma: 0.99
    actor_lr: 1.0e-4
    critic_lr: 1.0e-4
    alpha_lr: 1.0e-4
    batch_size: 32
    random_shift_pad: 4        # images only: no effect on stored features
    actor_warmup_updates: 1000 # the critic learns the BC actor's values before the actor moves
    init_temperature: 0.01
    bc_weight: 1.0
  policy:
    fusion: cpu
    fusion_overrides:
      vit: {image_size: 64}
      densenet: {image_size: 64}
      pointnet2: {num_points: 512}
      modalities: [rgb, depth, lidar, radar]
    latent_dim: 64
    actor_hidden_dims: [256, 256]
    critic_hidden_dims: [256, 256]
    pretrained: runs/bc_follow/bc.pt
    pretrained_actor: true
    freeze_encoder: true       # the BC-pretrained encoder as a fixed feature map (feature replay)
    residual_scale: 0.1
    log_std_max: -1.0
  prior_data:
    paths: [data/follow_town01]
    critic_updates: 5000
  replay:
    capacity: auto
    memory_budget_gb: 1.5
eval:
  towns: [Town01, Town02]
  starts: [1, 2, 3, 4]
  episodes: 2
  max_episode_steps: 1200
  baselines: [random, expert]
