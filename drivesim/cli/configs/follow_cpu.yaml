# Follow (keep a safe gap to a lead car) on Town01 with the full fusion agent, sized for two CPU cores.
# Small sensors (64 px RGB/depth rendered by one camera, 512 LiDAR points from a reduced ring),
# the fusion model's `cpu` config resized to them, paper SAC settings (Table 4) except where noted.
experiment:
  name: follow_cpu
  run_dir: runs
  iterations: 30000          # one env step per iteration; stop earlier with Ctrl-C / a smaller value
  device: auto
  torch_threads: 1           # one torch thread leaves a core to the renderer (docs/architecture.md)
env:
  id: DriveSim-Follow-v0
  num_envs: 1
  kwargs:
    town: Town01
    start: random
    max_episode_steps: 1200  # truncation bootstraps, so shorter training episodes lose nothing
    sensors:
      rgb: {width: 64, height: 64}
      depth: {width: 64, height: 64}
      lidar: {num_points: 512, channels: 16, horizontal_resolution_deg: 2.0, ring_width: 64, ring_height: 20}
      state: {num_waypoints: 10}
train:
  seed: 0
  num_steps_per_env: 1
  updates_per_step: 0.5      # the fusion update dominates the step time on CPU
  update_threads: 2          # the updates use both cores; set 1 beside other work
  random_steps: 1000
  learning_starts: 1000
  save_interval: 1000
  keep_checkpoints: 3
  log_interval: 50
  algorithm:
    gamma: 0.99
    actor_lr: 1.0e-4
    critic_lr: 1.0e-4
    alpha_lr: 1.0e-4
    batch_size: 32
    random_shift_pad: 4
  policy:
    fusion: cpu
    fusion_overrides:
      vit: {image_size: 64}
      densenet: {image_size: 64}
      pointnet2: {num_points: 512}
    latent_dim: 64
    actor_hidden_dims: [256, 256]
    critic_hidden_dims: [256, 256]
  replay:
    capacity: auto
    memory_budget_gb: 1.5
eval:
  towns: [Town01, Town02]
  starts: [1, 2, 3, 4]
  episodes: 1
  max_episode_steps: 1200
  baselines: [random, expert]
