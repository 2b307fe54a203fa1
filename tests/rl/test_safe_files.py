"""Files people share are read without running code: a crafted pickle is refused, its payload never runs
(BC files: tests/policies/test_bc_pretrain.py)."""
from __future__ import annotations

import io
import os
import pickle

import numpy as np
import pytest
import torch

from policies.pretrain.cifar import load_cifar100
from policies.rl import checkpoint as ckpt
from policies.rl.builders import load_inference_policy
from policies.encoders.weights import read_encoder_file
from policies.safe_files import UnsafeFileError, load_numpy_pickle, load_torch_data, plain_data
from tests.rl.conftest import pendulum_runner as _runner


class _Payload:
    """Unpickling this calls ``os.mkdir(marker)``: the marker folder shows whether code ran."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return os.mkdir, (self.marker,)


def _crafted(path, marker, **fields):
    torch.save({**fields, "extra": _Payload(marker)}, path)
    return path


def test_crafted_checkpoint_is_refused_naming_the_call_and_runs_nothing(tmp_path):
    marker = tmp_path / "ran"
    r = _runner(tmp_path)
    r.learn(40)
    good = ckpt.list_checkpoints(tmp_path / "checkpoints")[-1]
    fields = ckpt.load(good)
    bad = _crafted(tmp_path / "checkpoints" / "model_00000080.pt", marker, **fields)
    with pytest.raises(ckpt.CheckpointError, match=rf"{bad.name}: refused: .*mkdir"):
        ckpt.load(bad)
    with pytest.warns(RuntimeWarning, match="refused"):
        path, _ = ckpt.load_latest_good(tmp_path / "checkpoints")
    assert path == good  # the run dir falls back to the good one
    with pytest.raises(ckpt.CheckpointError, match="refused"):
        load_inference_policy(bad)
    assert not marker.exists()


def test_crafted_replay_encoder_and_cifar_files_are_refused(tmp_path):
    marker = tmp_path / "ran"
    r = _runner(tmp_path, save_replay=True)
    r.learn(40)
    replay = tmp_path / "checkpoints" / "replay.pt"
    saved = load_torch_data(replay)
    _crafted(replay, marker, **saved)
    fresh = _runner(tmp_path, save_replay=True)
    with pytest.warns(RuntimeWarning, match="replay not restored.*refused"):
        fresh.resume()
    assert len(fresh.replay) == 0
    enc = _crafted(tmp_path / "enc.pt", marker, format="drivesim-encoder/1")
    with pytest.raises(ValueError, match=rf"{enc.name}.*refused"):
        read_encoder_file(enc)
    cifar = tmp_path / "cifar-100-python"
    cifar.mkdir()
    with open(cifar / "train", "wb") as fh:
        pickle.dump({b"data": _Payload(marker)}, fh)
    with pytest.raises(ValueError, match="refused.*mkdir"):
        load_cifar100(tmp_path, "train")
    assert not marker.exists()


def test_checkpoints_are_plain_data_and_old_numpy_rng_ones_still_load(tmp_path):
    r = _runner(tmp_path)
    r.learn(40)
    path = ckpt.list_checkpoints(tmp_path / "checkpoints")[-1]
    assert torch.serialization.get_unsafe_globals_in_checkpoint(path) == []
    payload = ckpt.load(path)
    np.random.seed(3)
    want = np.random.rand()
    np.random.seed(3)
    payload["rng"]["numpy"] = np.random.get_state()  # the tuple with an ndarray earlier versions saved
    old = tmp_path / "old" / "model_00000040.pt"
    old.parent.mkdir()
    torch.save(payload, old)
    restored = ckpt.load(old)
    np.random.seed(0)
    ckpt.set_rng_state(restored["rng"])
    assert np.random.rand() == want
    ckpt.set_rng_state(payload["rng"])
    np.random.seed(0)
    ckpt.set_rng_state(ckpt.load(path)["rng"])  # and the plain form restores exactly too
    np.random.seed(5)
    state = ckpt.rng_state()
    after = np.random.rand()
    ckpt.set_rng_state(load_torch_data(ckpt.save_atomic({"rng": state}, tmp_path / "rng.pt"))["rng"])
    assert np.random.rand() == after


def test_foreign_policy_class_in_a_checkpoint_is_not_imported(tmp_path):
    r = _runner(tmp_path)
    r.learn(40)
    path = ckpt.list_checkpoints(tmp_path / "checkpoints")[-1]
    payload = ckpt.load(path)
    payload["config"]["policy"]["class_name"] = "subprocess:Popen"
    torch.save(payload, path)
    with pytest.raises(ckpt.CheckpointError, match=r"refused: its policy.class_name 'subprocess:Popen'"):
        load_inference_policy(path)


def test_plain_data_converts_numpy_and_names_what_it_cannot_write():
    out = plain_data({"a": np.float32(1.5), "b": [np.arange(3)], "c": (1, "x")})
    assert out["a"] == 1.5 and type(out["a"]) is float and torch.equal(out["b"][0], torch.arange(3))
    with pytest.raises(TypeError, match=r"payload.b\[1\]: _Payload"):
        plain_data({"b": [1, _Payload("x")]})
    with pytest.raises(UnsafeFileError, match=r"call \S*\.eval"):
        load_numpy_pickle(io.BytesIO(pickle.dumps({"x": eval}, protocol=2)))
