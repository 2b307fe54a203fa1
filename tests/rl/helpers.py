"""Tiny sensor and fusion configs shared by the drivesim training tests."""

TINY_SENSORS = {"rgb": {"width": 32, "height": 32}, "depth": {"width": 32, "height": 32},
                "lidar": {"num_points": 128, "channels": 8, "horizontal_resolution_deg": 4.0,
                          "ring_width": 32, "ring_height": 8},
                "state": {"num_waypoints": 4}}
TINY_FUSION = {
    "vit": {"image_size": 32, "patch_size": 16, "embed_dim": 32, "depth": 1, "num_heads": 2, "mlp_ratio": 2.0,
            "dropout": 0.0, "out_dim": 32},
    "densenet": {"image_size": 32, "stem_channels": 8, "stem_kernel": 3, "stem_stride": 2, "stem_pool": False,
                 "growth_rate": 4, "block_layers": [1, 1], "bn_size": 2, "out_dim": 32},
    "pointnet2": {"num_points": 128, "levels": [{"npoint": 16, "radius": 0.4, "nsample": 8, "mlp": [16]}],
                  "global_mlp": [32], "head": [], "dropout": 0.0, "out_dim": 32},
    "radarnet": {"point_mlp": [16, 32], "out_dim": 32},
    "scp": {"k": 16}, "rta": {"dim": 32}}
