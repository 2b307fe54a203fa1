# SAC fine-tuning of a generalising BC driver on Navigate (issue "SAC that adds what imitation
# cannot", item 1): BC-SAC over a pool of the BC model's own training towns (one drawn per
# episode), RLPD's recipe on a frozen encoder, evaluated afterwards on the dev suite:
#   drivesim-train navigate_finetune_cpu train.policy.pretrained=BC.pt "train.prior_data.paths=[DATA, ...]"
#   drivesim-eval --suite dev --policy sac=runs/navigate_finetune_cpu bc=BC.pt
# BC.pt: a command-branched BC model of the sensors with the target point in the state, trained
# on navigate_diverse data of random towns 0-15 (drivesim-pretrain ... policy.actor_branches=command);
# DATA: the dataset folders it learnt from (their transitions are the prior data).
# How exploration is kept safe: the actor is the BC actor plus a learnt correction of at most 0.1
# (pre-tanh; policy.residual_scale), its sigma is capped (log_std_max -1), the critic learns the BC
# actor's values before the actor moves (actor_warmup_updates), and a pull towards the BC actor's
# actions falls to zero over the run (bc_weight, bc_decay_updates).
# The reward is Navigate's default (progress, lane, the collision, off-road and red-light
# penalties), the one the prior data recorded, so online and prior transitions agree.
experiment:
  name: navigate_finetune_cpu
  run_dir: runs
  iterations: 30000          # one env step per iteration
  max_minutes: 0             # the budget is the steps above
  device: auto
  torch_threads: 1
env:
  id: DriveSim-Navigate-v0
  num_envs: 1
  kwargs:
    town: ["random:0", "random:1", "random:2", "random:3", "random:4", "random:5", "random:6", "random:7",
           "random:8", "random:9", "random:10", "random:11", "random:12", "random:13", "random:14", "random:15"]
    start: random
    route_length: [150.0, 400.0]  # navigate_diverse's
    max_episode_steps: 2000
    sensors:
      rgb: {width: 64, height: 64}
      depth: {width: 64, height: 64}
      lidar: {num_points: 512, channels: 16, horizontal_resolution_deg: 2.0, ring_width: 64, ring_height: 20}
      state: {route: target}
train:
  seed: 0
  num_steps_per_env: 1
  updates_per_step: 4.0      # RLPD's many updates per step: cheap on the frozen encoder's stored features
  random_steps: 0            # the BC actor explores from the first step
  learning_starts: 1000
  save_interval: 2000
  keep_checkpoints: 0         # all: each is a point of the dev-suite learning curve
  save_replay: true          # a resume continues the same run
  log_interval: 200
  algorithm:
    gamma: 0.99
    actor_lr: 1.0e-4
    critic_lr: 3.0e-4
    alpha_lr: 1.0e-4
    init_temperature: 0.01
    batch_size: 256
    actor_warmup_updates: 4000
    bc_weight: 1.0
    bc_decay_updates: 100000   # the pull falls linearly to 0 over most of the run's 120,000 updates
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
    pretrained_actor: true
    freeze_encoder: true       # feature replay
    residual_scale: 0.1
    log_std_max: -1.0
  prior_data:
    paths: [data/navigate_diverse]
    mix: 0.5                   # RLPD's symmetric sampling: half of every batch from the prior data
    critic_updates: 5000
  replay:
    capacity: auto
    memory_budget_gb: 1.5
eval:
  enabled: false             # the dev suite is the evaluation (drivesim-eval --suite dev)
