"""Classification metrics of the paper's section 4.3."""
from __future__ import annotations

import torch


def confusion_matrix(pred: torch.Tensor, target: torch.Tensor, num_classes: int) -> torch.Tensor:
    """``(num_classes, num_classes)`` counts, rows = true class, columns = predicted class."""
    idx = target.long() * num_classes + pred.long()
    return torch.bincount(idx, minlength=num_classes ** 2).view(num_classes, num_classes)


def classification_metrics(confusion: torch.Tensor) -> dict[str, float]:
    """Top-1, overall and mean per-class accuracy from a confusion matrix.

    For single-label classification Top-1 accuracy and overall accuracy (OA, the point-cloud
    literature's name) are the same number: correct / total. Mean accuracy averages the
    per-class recall over the classes present in the data, so rare classes count as much as
    common ones.
    """
    conf = confusion.double()
    total = conf.sum()
    correct = conf.diag().sum()
    per_class = conf.sum(1)
    present = per_class > 0
    acc = (correct / total).item() if total > 0 else 0.0
    mean = (conf.diag()[present] / per_class[present]).mean().item() if present.any() else 0.0
    return {"top1": acc, "overall_acc": acc, "mean_class_acc": mean}
