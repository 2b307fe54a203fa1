# Behaviour cloning of the expert (drivesim-pretrain --dataset drivesim) with the policy network
# of lanekeep_cmd_cpu / follow_cmd_cpu: the `cpu` fusion model at the dataset's sensor sizes
# (64 px RGB / depth, 512 LiDAR points), so its weights load into those SAC configs by name.
epochs: 6
batch_size: 32
lr: 3.0e-4
aux_weight: 0.5
random_shift_pad: 4
val_fraction: 0.15
policy:
  fusion: cpu
  fusion_overrides:
    vit: {image_size: 64}
    densenet: {image_size: 64}
    pointnet2: {num_points: 512}
  latent_dim: 64
  actor_hidden_dims: [256, 256]
  critic_hidden_dims: [256, 256]
