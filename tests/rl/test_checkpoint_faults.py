"""A checkpoint directory that fills up or turns read-only mid-run: the run reports each lost
save and goes on, the newest good checkpoint stays the one resume uses, nothing half-written
carries a final name."""
from __future__ import annotations

import errno

import pytest
import torch

from policies.rl import checkpoint as ckpt
from tests.rl.conftest import pendulum_runner


def _fault_after(monkeypatch, good_saves: int, make_error):
    """torch.save inside save_atomic fails (after writing half) once ``good_saves`` went through."""
    real_save, calls = torch.save, {"n": 0}

    def save(obj, f, *a, **k):
        calls["n"] += 1
        if calls["n"] <= good_saves:
            return real_save(obj, f, *a, **k)
        f.write(b"half a checkpoint")
        raise make_error()

    monkeypatch.setattr(ckpt.torch, "save", save)


@pytest.mark.parametrize("error", [errno.ENOSPC, errno.EROFS])
def test_lost_saves_are_reported_and_the_last_good_checkpoint_kept(tmp_path, monkeypatch, error):
    r = pendulum_runner(tmp_path, keep_checkpoints=5)
    _fault_after(monkeypatch, 2, lambda: OSError(error, "simulated"))
    with pytest.warns(RuntimeWarning, match=r"checkpoint not written: .*model_00000120\.pt: simulated; "
                                            r"the newest good one is .*model_00000080\.pt"):
        r.learn(200)
    monkeypatch.undo()
    assert r.iteration == 200 and r.failed_saves == 3  # 120, 160, 200 were lost; training went on
    d = tmp_path / "checkpoints"
    assert [p.name for p in ckpt.list_checkpoints(d)] == ["model_00000040.pt", "model_00000080.pt"]
    assert not list(d.glob(".*tmp*"))  # the half-written temp files are gone
    fresh = pendulum_runner(tmp_path, keep_checkpoints=5)
    assert fresh.resume().name == "model_00000080.pt" and fresh.iteration == 80
