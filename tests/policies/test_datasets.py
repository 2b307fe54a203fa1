"""Dataset loaders read files written here in the real formats; synthetic data is sound."""
from __future__ import annotations

import pickle

import h5py
import numpy as np
import pytest

from policies.pretrain import load_dataset
from policies.pretrain.cifar import load_cifar100
from policies.pretrain.modelnet import load_modelnet40
from policies.pretrain.synthetic import synthetic_depth, synthetic_points, synthetic_rgb


def write_cifar100(root, n_train=7, n_test=3, seed=0):
    """Files as in cifar-100-python.tar.gz: pickled dicts with bytes keys, planar RGB rows."""
    rng = np.random.default_rng(seed)
    base = root / "cifar-100-python"
    base.mkdir()
    images = {}
    for split, n in (("train", n_train), ("test", n_test)):
        hwc = rng.integers(0, 256, (n, 32, 32, 3), dtype=np.uint8)
        fine = rng.integers(0, 100, n).tolist()
        blob = {b"filenames": [f"img{i}.png".encode() for i in range(n)], b"batch_label": split.encode(),
                b"fine_labels": fine, b"coarse_labels": [f // 5 for f in fine],
                b"data": hwc.transpose(0, 3, 1, 2).reshape(n, 3072)}
        with open(base / split, "wb") as fh:
            pickle.dump(blob, fh, protocol=2)
        images[split] = (hwc, np.array(fine))
    meta = {b"fine_label_names": [f"fine{i}".encode() for i in range(100)],
            b"coarse_label_names": [f"coarse{i}".encode() for i in range(20)]}
    with open(base / "meta", "wb") as fh:
        pickle.dump(meta, fh, protocol=2)
    return images


def test_cifar100_loader(tmp_path) -> None:
    want = write_cifar100(tmp_path)
    for split in ("train", "test"):
        x, y, names = load_cifar100(tmp_path, split)  # the parent folder is found too
        hwc, fine = want[split]
        assert x.shape == (len(fine), 32, 32, 3) and x.dtype == np.uint8
        assert np.array_equal(x, hwc) and np.array_equal(y, fine) and y.dtype == np.int64
        assert len(names) == 100 and names[7] == "fine7"
    _, yc, cnames = load_cifar100(tmp_path / "cifar-100-python", "train", label="coarse")
    assert np.array_equal(yc, want["train"][1] // 5) and len(cnames) == 20
    train, test = load_dataset("cifar100", "rgb", str(tmp_path))
    assert len(train) == 7 and len(test) == 3 and train.num_classes == 100


def test_cifar100_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="CIFAR-100"):
        load_cifar100(tmp_path)
    (tmp_path / "train").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="not a CIFAR-100 pickle"):
        load_cifar100(tmp_path)


def write_modelnet40(root, sizes=(("train", (5, 4)), ("test", (3,))), seed=0):
    """Files as in modelnet40_ply_hdf5_2048.zip: h5 shards plus the file lists and names."""
    rng = np.random.default_rng(seed)
    base = root / "modelnet40_ply_hdf5_2048"
    base.mkdir()
    want = {}
    for split, shard_sizes in sizes:
        names, datas, labels = [], [], []
        for i, n in enumerate(shard_sizes):
            name = f"ply_data_{split}{i}.h5"
            data = rng.normal(size=(n, 2048, 3)).astype(np.float32)
            label = rng.integers(0, 40, (n, 1)).astype(np.uint8)
            with h5py.File(base / name, "w") as h:
                h["data"] = data
                h["label"] = label
                h["normal"] = rng.normal(size=(n, 2048, 3)).astype(np.float32)
                h["faceId"] = rng.integers(0, 100, (n, 2048)).astype(np.int32)
            names.append(f"data/modelnet40_ply_hdf5_2048/{name}")
            datas.append(data)
            labels.append(label[:, 0])
        (base / f"{split}_files.txt").write_text("\n".join(names) + "\n")
        want[split] = (np.concatenate(datas), np.concatenate(labels))
    (base / "shape_names.txt").write_text("\n".join(f"shape{i}" for i in range(40)) + "\n")
    return want


def test_modelnet40_loader(tmp_path) -> None:
    want = write_modelnet40(tmp_path)
    x, y, names = load_modelnet40(tmp_path, "train")
    assert x.shape == (9, 2048, 3) and x.dtype == np.float32 and y.dtype == np.int64
    assert np.array_equal(x, want["train"][0]) and np.array_equal(y, want["train"][1])
    assert len(names) == 40 and names[3] == "shape3"
    x, y, _ = load_modelnet40(tmp_path / "modelnet40_ply_hdf5_2048", "test", num_points=512)
    assert x.shape == (3, 512, 3) and np.array_equal(x, want["test"][0][:, :512])
    train, test = load_dataset("modelnet40", "lidar", str(tmp_path), num_points=1024)
    assert train.inputs.shape == (9, 1024, 3) and len(test) == 3 and train.num_classes == 40


def test_modelnet40_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="ply_data"):
        load_modelnet40(tmp_path)
    write_modelnet40(tmp_path)
    (tmp_path / "modelnet40_ply_hdf5_2048" / "ply_data_test0.h5").unlink()
    with pytest.raises(FileNotFoundError, match="missing"):
        load_modelnet40(tmp_path, "test")


def test_dataset_modality_checks() -> None:
    with pytest.raises(ValueError, match="no 'depth' data"):
        load_dataset("cifar100", "depth", "/nowhere")
    with pytest.raises(ValueError, match="local path"):
        load_dataset("modelnet40", "lidar", None)


def test_synthetic_data_is_deterministic_balanced_and_shaped() -> None:
    x, y, names = synthetic_rgb(20, 24, seed=1)
    assert x.shape == (20, 24, 24, 3) and x.dtype == np.uint8 and len(names) == 5
    assert np.array_equal(x, synthetic_rgb(20, 24, seed=1)[0])
    assert np.bincount(y).tolist() == [4] * 5
    d, yd, _ = synthetic_depth(10, 16, seed=1)
    assert d.shape == (10, 16, 16) and d.dtype == np.float32 and (d > 0).all()
    p, yp, pn = synthetic_points(12, 128, seed=1)
    assert p.shape == (12, 128, 3) and p.dtype == np.float32 and len(pn) == 6
    assert np.bincount(yp).tolist() == [2] * 6
    # the splits of load_dataset are different samples
    train, test = load_dataset("synthetic", "lidar", num_points=64, num_train=12, num_test=12)
    assert not np.array_equal(train.inputs.numpy(), test.inputs.numpy())
