# Follow on Town01 from the sensors alone: the state holds speed, steering, acceleration and the
# junction *command* (no route waypoints, nothing about the lead car: it must be sensed), the
# fusion model (`cpu`, at 64 px / 512 points) sees the road. SAC starts from a BC model:
#   drivesim-render dataset "tasks=[DriveSim-Follow-v0]" --out data/follow_town01
#   drivesim-pretrain --dataset drivesim --data data/follow_town01 --out runs/bc_follow
#   drivesim-train follow_cmd_cpu
# For SAC from scratch at the same budget: train.policy.pretrained=null train.policy.pretrained_actor=false
# train.policy.freeze_encoder=false train.random_steps=1000 train.algorithm.actor_warmup_updates=0.
# The budget is in env steps (iterations) and updates (updates_per_step).
experiment:
  name: follow_cmd_cpu
  run_dir: runs
  iterations: 6000           # one env step per iteration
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
  policy:
    fusion: cpu
    fusion_overrides:
      vit: {image_size: 64}
      densenet: {image_size: 64}
      pointnet2: {num_points: 512}
    latent_dim: 64
    actor_hidden_dims: [256, 256]
    critic_hidden_dims: [256, 256]
    pretrained: runs/bc_follow/bc.pt
    pretrained_actor: true
    freeze_encoder: true       # the BC-pretrained encoder as a fixed feature map (feature replay)
  replay:
    capacity: auto
    memory_budget_gb: 1.5
eval:
  towns: [Town01, Town02]
  starts: [1, 2, 3, 4]
  episodes: 2
  max_episode_steps: 1200
  baselines: [random, expert]
