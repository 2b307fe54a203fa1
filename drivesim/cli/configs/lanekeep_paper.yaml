# LaneKeep with the paper's sizes (sections 3.1, 4.2, Table 4): 320x320 RGB and depth, 4096 LiDAR
# points, the `paper` fusion config, SAC with lr 1e-4, gamma 0.99, batch 32. Meant for a GPU
# (experiment.device auto picks CUDA; the replay buffer then lives in GPU memory).
experiment:
  name: lanekeep_paper
  run_dir: runs
  iterations: 500000
  device: auto
  torch_threads: 4
env:
  id: DriveSim-LaneKeep-v0
  num_envs: 1
  kwargs:
    town: Town01
    start: random
    sensors:
      rgb: {width: 320, height: 320}
      depth: {width: 320, height: 320}
      lidar: {num_points: 4096}
      state: {num_waypoints: 10}
train:
  seed: 0
  num_steps_per_env: 1
  updates_per_step: 1.0
  random_steps: 5000
  learning_starts: 5000
  save_interval: 5000
  keep_checkpoints: 3
  log_interval: 100
  algorithm:
    gamma: 0.99
    actor_lr: 1.0e-4
    critic_lr: 1.0e-4
    alpha_lr: 1.0e-4
    batch_size: 32
    random_shift_pad: 16
  policy:
    fusion: paper
    latent_dim: 256
    actor_hidden_dims: [1024, 1024]
    critic_hidden_dims: [1024, 1024]
  replay:
    capacity: auto             # ~1.07 MB per transition (obs + next obs): ~37k in 40 GiB
    memory_budget_gb: 40.0
eval:
  towns: [Town01, Town02, Town03, Town04]
  starts: [1, 2, 3, 4]
  episodes: 3
  max_episode_steps: 3000
  baselines: [random, expert]
