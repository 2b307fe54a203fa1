"""Fusion of the modality features: Sparse Channel Pooling, Residual Triplet-Attention, model."""
from policies.fusion.model import FusionModel
from policies.fusion.rta import ResidualTripletAttention
from policies.fusion.scp import SparseChannelPooling

__all__ = ["FusionModel", "ResidualTripletAttention", "SparseChannelPooling"]
