"""Pre-training: metrics, CSV + weights output, and each encoder learning the synthetic data."""
from __future__ import annotations

import csv
import time

import pytest
import torch

from policies.encoders import build_encoder
from policies.encoders.weights import read_encoder_file
from policies.pretrain import TrainConfig, classification_metrics, confusion_matrix, load_dataset, train_encoder

from .helpers import tiny_densenet, tiny_pointnet2, tiny_vit


def test_metrics_by_hand() -> None:
    pred = torch.tensor([0, 0, 0, 1, 2, 2])
    true = torch.tensor([0, 0, 1, 1, 2, 0])
    conf = confusion_matrix(pred, true, 3)
    assert conf.tolist() == [[2, 0, 1], [1, 1, 0], [0, 0, 1]]
    m = classification_metrics(conf)
    assert m["top1"] == pytest.approx(4 / 6) and m["overall_acc"] == m["top1"]
    assert m["mean_class_acc"] == pytest.approx((2 / 3 + 1 / 2 + 1) / 3)


def test_train_config_errors() -> None:
    with pytest.raises(ValueError, match="optimizer"):
        TrainConfig(optimizer="lbfgs")
    with pytest.raises(ValueError, match="epochs"):
        TrainConfig(epochs=0)


# (modality, encoder config, synthetic samples, epochs, lr): sized so that learning is quick on two
# cores (the time is printed, never asserted: machines differ)
CASES = {
    "vit": ("rgb", tiny_vit(), 5000, 8, 2e-3),
    "densenet": ("depth", tiny_densenet(), 2000, 8, 3e-3),
    "pointnet2": ("lidar", tiny_pointnet2(), 1500, 8, 3e-3),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_encoder_learns_synthetic_data(name, tmp_path) -> None:
    torch.set_num_threads(2)  # measured as CI runs it: two threads
    modality, cfg, n_train, epochs, lr = CASES[name]
    train, test = load_dataset("synthetic", modality, image_size=getattr(cfg, "image_size", 32),
                               num_points=getattr(cfg, "num_points", 1024), num_train=n_train, num_test=300)
    t0 = time.perf_counter()
    result = train_encoder(build_encoder(modality, cfg), train, test,
                           TrainConfig(epochs=epochs, batch_size=32, lr=lr, target_acc=0.95, progress=False),
                           tmp_path)
    seconds = time.perf_counter() - t0
    final = result["final"]
    print(f"{name}: test top-1 {final['test_top1']:.3f} after {final['epoch']} epochs, {seconds:.1f} s")
    assert final["test_top1"] >= 0.90
    assert final["test_mean_class_acc"] >= 0.85
    # per-epoch CSV and loadable weights
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert len(rows) == final["epoch"] and float(rows[-1]["test_top1"]) == final["test_top1"]
    blob = read_encoder_file(result["weights"])
    assert blob["modality"] == modality and blob["encoder"] == name
