"""Encoder pre-training (paper 4.2): datasets, classification metrics, the training loop."""
from policies.pretrain.datasets import Split, load_dataset
from policies.pretrain.metrics import classification_metrics, confusion_matrix
from policies.pretrain.train import EncoderClassifier, TrainConfig, evaluate, train_encoder

__all__ = ["EncoderClassifier", "Split", "TrainConfig", "classification_metrics", "confusion_matrix",
           "evaluate", "load_dataset", "train_encoder"]
