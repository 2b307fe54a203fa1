"""The output-folder lock: a second process is refused with one line naming the holder (pid and
host), a dead holder's lock is taken over and said so, and a clean exit leaves no owner."""
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drivesim.cli.run_lock import LOCK_NAME, FolderLocked, lock_folder, lock_or_exit

REPO = Path(__file__).resolve().parents[2]
HOLD = "import sys, time; from drivesim.cli.run_lock import lock_folder; lock_folder(sys.argv[1]); print('held', flush=True); " \
       "time.sleep(60)"


def _holder(folder: Path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], cwd=REPO, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_process_is_refused_naming_the_holder_and_a_dead_ones_lock_is_taken_over(tmp_path, capsys):
    folder = tmp_path / "run"
    proc = _holder(folder)
    try:
        with pytest.raises(FolderLocked, match=f"in use by pid {proc.pid} on {socket.gethostname()}"):
            lock_folder(folder)
        with pytest.raises(SystemExit) as stop:
            lock_or_exit("drivesim-train", folder)
        err = capsys.readouterr().err
        assert stop.value.code == 2 and err.count("\n") == 1 and f"pid {proc.pid}" in err
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    lock = lock_or_exit("drivesim-train", folder)  # the holder died without letting go
    err = capsys.readouterr().err
    assert f"took over the lock of {folder} from pid {proc.pid}" in err and "no longer running" in err
    assert json.loads((folder / LOCK_NAME).read_text())["pid"] == os.getpid()
    lock.release()
    assert (folder / LOCK_NAME).read_text() == ""  # a clean exit names no owner
    again = lock_folder(folder)
    assert again.took_over is None
    again.release()


@pytest.mark.parametrize("program", ["train", "dataset", "experiment"])
def test_a_second_training_collection_or_grid_into_one_folder_is_refused_at_once(program, tmp_path):
    folder = tmp_path / "out"
    grid = tmp_path / "grid.yaml"
    grid.write_text(f"name: g\nout: {folder}\nvariants: {{random: {{policy: random}}}}\n")
    argv = {"train": ["drivesim.cli.train", "lanekeep_cpu", "--run-dir", str(folder)],
            "dataset": ["drivesim.cli.render", "dataset", "--out", str(folder)],
            "experiment": ["drivesim.cli.experiment", "run", str(grid), "--allow-dirty"]}[program]
    proc = _holder(folder)
    try:
        out = subprocess.run([sys.executable, "-m", *argv], cwd=REPO, capture_output=True, text=True, timeout=120)
        assert out.returncode == 2  # refused before any work (the folder check below), not timed
        errors = [line for line in out.stderr.splitlines() if ": error: " in line]  # warnings may come first
        assert len(errors) == 1 and f"in use by pid {proc.pid}" in errors[0] and "Traceback" not in out.stderr
        assert sorted(p.name for p in folder.iterdir()) == [LOCK_NAME]  # nothing written beside the holder
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
