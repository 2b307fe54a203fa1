"""drivesim policies: multi-sensor fusion encoders (ViT, DenseNet, PointNet++, SCP, RTA).

``FusionModel.from_config("cpu")`` builds the fused feature extractor; ``policies.configs``
holds the validated ``paper`` and ``cpu`` configs; ``policies.pretrain`` trains encoders.
"""
from policies.configs import FusionConfig, cpu_config, get_config, paper_config
from policies.fusion.model import FusionModel

__all__ = ["FusionConfig", "FusionModel", "cpu_config", "get_config", "paper_config"]
