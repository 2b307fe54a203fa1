# LaneKeep on Town01 from the sensors alone: the state holds speed, steering, acceleration and the
# junction *command* (no route waypoints), the fusion model (`cpu`, at 64 px / 512 points) sees
# the road. SAC fine-tunes a command-mode BC model of Town01 (expert data + one DAgger round):
#   drivesim-render dataset "seeds=[0,1]" --workers 2 --out outputs/data/lanekeep_town01
#   drivesim-pretrain --dataset drivesim --data outputs/data/lanekeep_town01 --out runs/bc_town01_0 max_updates=600
#   drivesim-render dataset "seeds=[2,3]" driver.policy=runs/bc_town01_0/bc.pt driver.expert_probability=0.5 \
#       --workers 2 --out outputs/data/lanekeep_town01_dagger
#   drivesim-pretrain --dataset drivesim --data outputs/data/lanekeep_town01 outputs/data/lanekeep_town01_dagger \
#       --out runs/bc_town01 max_updates=2000
#   drivesim-train lanekeep_cmd_cpu            # this config: 30,000 env steps, 30,000 updates
# The recipe (its results: docs/results/archive/lanekeep_finetune_variants.md): the BC encoder
# frozen, the actor a residual of at most 0.1 on the BC actor,
# exploration sigma capped, the datasets' transitions in the replay with the critic fitted to their
# returns first, and a pull towards the BC actor's actions (bc_weight x mean |Q|, as TD3+BC).
# For SAC from scratch at the same budget: train.policy.pretrained=null train.policy.pretrained_actor=false
# train.policy.freeze_encoder=false train.policy.residual_scale=0 train.policy.log_std_max=2
# train.algorithm.bc_weight=0 "train.prior_data.paths=[]" train.prior_data.critic_updates=0
# train.random_steps=1000 train.algorithm.actor_warmup_updates=0.
experiment:
  name: lanekeep_cmd_cpu
  run_dir: runs
  iterations: 30000          # one env step per iteration
  max_minutes: 0             # no wall-clock cap: the budget is the steps above
  device: auto
  torch_threads: 1
env:
  id: DriveSim-LaneKeep-v0
  num_envs: 1
  kwargs:
    town: Town01
    start: random
    max_episode_steps: 1000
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
  save_interval: 5000
  keep_checkpoints: 0
  log_interval: 50
  algorithm:
    gamma: 0.99
    actor_lr: 1.0e-4
    critic_lr: 1.0e-4
    alpha_lr: 1.0e-4
    init_temperature: 0.01
    batch_size: 32
    random_shift_pad: 4        # images only: no effect on stored features
    actor_warmup_updates: 1000 # the critic learns the BC actor's values before the actor moves
    bc_weight: 1.0             # without the pull towards BC the fine-tune drifts below its BC start
  policy:
    fusion: cpu
    fusion_overrides:
      vit: {image_size: 64}
      densenet: {image_size: 64}
      pointnet2: {num_points: 512}
    latent_dim: 64
    actor_hidden_dims: [256, 256]
    critic_hidden_dims: [256, 256]
    pretrained: runs/bc_town01/bc.pt
    pretrained_actor: true
    freeze_encoder: true       # the BC-pretrained encoder as a fixed feature map (feature replay)
    residual_scale: 0.1
    log_std_max: -1.0
  prior_data:
    paths: [outputs/data/lanekeep_town01, outputs/data/lanekeep_town01_dagger]
    critic_updates: 5000
  replay:
    capacity: auto
    memory_budget_gb: 1.5
eval:
  towns: [Town01, Town02]
  starts: [1, 2, 3, 4]
  episodes: 2
  max_episode_steps: 3000
  baselines: [random, expert]
