"""A lock on an output folder, so two trainings, collections, BC runs or grids never write into
the same one at once.

The lock is ``<folder>/.drivesim.lock``, held with an exclusive ``flock`` for the life of the
process (the kernel lets go of it when the process dies, however it dies) and holding the owner's
pid, host, start time and command. A second process is refused with one line naming the holder.
A lock left by a process that died without letting go (its file still names it, but nobody holds
the ``flock``) is taken over, and the taker says so. A clean exit empties the file. A process
that asks again for a folder it holds gets its lock back.
"""
from __future__ import annotations

import atexit
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

LOCK_NAME = ".drivesim.lock"
_HELD: dict[Path, "FolderLock"] = {}  # the locks this process holds, by their file


class FolderLocked(RuntimeError):
    """Another live process holds the folder's lock."""


class FolderLock:
    """The held lock of one folder (:func:`lock_folder`); :meth:`release` lets go of it."""

    def __init__(self, path: Path, fd: int, took_over: dict | None):
        self.path, self._fd, self.took_over = path, fd, took_over

    def release(self) -> None:
        if self._fd < 0:
            return
        try:
            os.ftruncate(self._fd, 0)  # a clean exit leaves no owner behind
        finally:
            os.close(self._fd)  # closing lets go of the flock
            self._fd = -1


def _owner_text(owner: dict) -> str:
    started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(owner.get("started", 0)))
    return f"pid {owner.get('pid', '?')} on {owner.get('host', '?')} since {started} ({owner.get('command', '?')})"


def _read(fd: int) -> dict | None:
    os.lseek(fd, 0, os.SEEK_SET)
    raw = os.read(fd, 1 << 16)
    try:
        data = json.loads(raw) if raw.strip() else None
    except ValueError:
        return None
    return data if isinstance(data, dict) else None


def lock_folder(folder: str | os.PathLike, command: str | None = None) -> FolderLock:
    """Take the lock of ``folder`` (made if missing) for this process, released at exit; raises
    :class:`FolderLocked` naming the holder when a live process has it."""
    path = Path(folder) / LOCK_NAME
    held = _HELD.get(path.resolve())
    if held is not None and held._fd >= 0:  # this process has it already (a program's main run twice)
        return held
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        owner = _read(fd)
        os.close(fd)
        raise FolderLocked(f"{folder} is in use by " + (_owner_text(owner) if owner else "another process")) from None
    took_over = _read(fd)  # a previous owner's record that no process holds: it died
    record = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.time(),
              "command": command or " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])}
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, json.dumps(record).encode())
    os.fsync(fd)
    lock = FolderLock(path, fd, took_over)
    _HELD[path.resolve()] = lock
    atexit.register(lock.release)
    return lock


def lock_or_exit(prog: str, folder: str | os.PathLike) -> FolderLock:
    """:func:`lock_folder`, or exit 2 with one line naming the holder; says when it took over a
    dead process's lock."""
    try:
        lock = lock_folder(folder)
    except FolderLocked as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    except OSError as e:
        print(f"{prog}: error: cannot lock {folder}: {e.strerror or e}", file=sys.stderr)
        raise SystemExit(2) from None
    if lock.took_over:
        print(f"{prog}: took over the lock of {folder} from {_owner_text(lock.took_over)}, which is no longer "
              "running", file=sys.stderr)
    return lock
