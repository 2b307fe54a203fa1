"""What code made a result, and what data and models it read.

A grid is pinned to the code it started on: its ledger's ``grid.json`` records the commit, and
whether the tree was dirty (with the SHA-256 of the diff), when its first run started. A dirty
tree is refused unless asked for (``--allow-dirty``), and a grid is refused on any other code than
its pin unless asked for (``--allow-other-code``); every step records the code it ran on, before
and after, and the digests of the files its arguments name, so a report can flag a run made by
other code than the pin instead of mixing it in silently.

The grid's own outputs (its run directories and its ledger) are not code: files under them do
not make the tree dirty.
"""
from __future__ import annotations

import hashlib
import json
import subprocess
import time
from pathlib import Path
from typing import Sequence

from drivesim.dataset.shards import SUFFIX, ShardError, episode_digest

PIN_FILE = "grid.json"
#: the files of a directory argument that are data or models (a dataset's shards and config, a
#: run's checkpoints, a BC file); logs, cards and timings change from run to run and are left out
DIGEST_SUFFIXES = (".h5", ".pt")
DIGEST_NAMES = ("dataset.yaml",)


class ProvenanceError(RuntimeError):
    """The code is not what the grid may run on (dirty, or other than its pin)."""


def _git(*args: str, root: Path | None = None) -> str:
    where = ["-C", str(root)] if root is not None else []
    return subprocess.run(["git", *where, *args], capture_output=True, text=True, check=True).stdout


def code_state(exclude: Sequence[str | Path] = (), root: Path | None = None) -> dict:
    """``{"commit", "dirty", "diff_sha256", "changed"}`` of the checkout at ``root`` (default: the
    working directory's):
    ``changed`` lists the modified or untracked files (outside ``exclude``), ``diff_sha256``
    hashes their changes, so two dirty states are told apart. ``commit`` is ``unknown`` outside git."""
    try:
        commit = _git("rev-parse", "HEAD", root=root).strip()
        top = Path(_git("rev-parse", "--show-toplevel", root=root).strip())
        status = _git("status", "--porcelain=v1", "-z", "--untracked-files=all", root=root)
    except (OSError, subprocess.CalledProcessError):
        return {"commit": "unknown", "dirty": False, "diff_sha256": None, "changed": []}
    skip = []
    for e in exclude:
        try:
            skip.append(Path(e).resolve().relative_to(top).as_posix().rstrip("/") + "/")
        except ValueError:
            pass  # outside the checkout: cannot make it dirty
    entries = [e for e in status.split("\0") if e]
    changed, untracked = [], []
    i = 0
    while i < len(entries):
        code, path = entries[i][:2], entries[i][3:]
        i += 2 if code[0] in "RC" else 1  # a rename's second entry is its old path
        if any(path.startswith(s) for s in skip):
            continue
        changed.append(path)
        if code == "??":
            untracked.append(path)
    if not changed:
        return {"commit": commit, "dirty": False, "diff_sha256": None, "changed": []}
    h = hashlib.sha256()
    tracked = [p for p in changed if p not in untracked]
    if tracked:
        h.update(subprocess.run(["git", "-C", str(top), "diff", "HEAD", "--binary", "--", *tracked],
                                capture_output=True, check=True).stdout)
    for p in sorted(untracked):
        h.update(p.encode() + b"\0" + file_digest(top / p).encode())
    return {"commit": commit, "dirty": True, "diff_sha256": h.hexdigest(), "changed": sorted(changed)}


def same_code(a: dict, b: dict) -> bool:
    return a.get("commit") == b.get("commit") and a.get("diff_sha256") == b.get("diff_sha256")


def code_text(state: dict) -> str:
    """``abc1234`` or ``abc1234 + diff 9f8e7d6c`` (a dirty tree)."""
    text = str(state.get("commit", "unknown"))[:10]
    return text + (f" + diff {str(state['diff_sha256'])[:8]}" if state.get("dirty") else "")


def pin(results_dir: Path, state: dict, allow_dirty: bool = False, allow_other_code: bool = False) -> dict:
    """The grid's pin (``<results_dir>/grid.json``), written from ``state`` when there is none yet.
    Raises :class:`ProvenanceError` for a dirty ``state`` (unless ``allow_dirty``) and for a
    ``state`` other than the pin (unless ``allow_other_code``)."""
    if state.get("dirty") and not allow_dirty:
        raise ProvenanceError(f"the tree has uncommitted changes ({', '.join(state['changed'][:3])}"
                              + (", ..." if len(state["changed"]) > 3 else "") + "): commit them, or pass "
                              "--allow-dirty to record the diff's hash and have the report say so")
    path = Path(results_dir) / PIN_FILE
    try:
        pinned = json.loads(path.read_text())
    except (OSError, ValueError):
        pinned = None
    if pinned is None:
        pinned = {**{k: state.get(k) for k in ("commit", "dirty", "diff_sha256", "changed")},
                  "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(pinned, indent=1) + "\n")
        return pinned
    if not same_code(pinned, state) and not allow_other_code:
        raise ProvenanceError(f"the grid is pinned to {code_text(pinned)} ({path}), this checkout is "
                              f"{code_text(state)}: run it from that commit (git worktree add DIR "
                              f"{str(pinned['commit'])[:10]}), or pass --allow-other-code and have the "
                              "report flag the runs made here")
    return pinned


def read_pin(results_dir: Path) -> dict | None:
    try:
        data = json.loads((Path(results_dir) / PIN_FILE).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def data_file_digest(path: Path) -> str:
    """SHA-256 of one data or model file: an episode shard's content (:func:`episode_digest`,
    which leaves out the wall time each shard records, so data made again digests the same),
    any other file's bytes."""
    if path.suffix == SUFFIX:
        try:
            return episode_digest(path)
        except ShardError:
            pass
    return file_digest(path)


def path_digest(path: Path) -> str | None:
    """SHA-256 of a file, or of a directory's data and model files (names and digests; see
    :data:`DIGEST_SUFFIXES` and :func:`data_file_digest`); None when it holds none."""
    if path.is_file():
        return data_file_digest(path)
    files = sorted(p for p in path.rglob("*") if p.is_file()
                   and (p.suffix in DIGEST_SUFFIXES or p.name in DIGEST_NAMES))
    if not files:
        return None
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(path).as_posix().encode() + b"\0" + data_file_digest(p).encode())
    return h.hexdigest()


def _candidates(arg: str) -> list[str]:
    """The path-like values in one argument: itself, a ``key=value``'s value, a ``[a,b]`` list's
    items, a ``label=path`` policy."""
    value = arg.split("=", 1)[1] if "=" in arg and not arg.startswith("-") else arg
    if value.startswith("[") and value.endswith("]"):
        return [v.strip() for v in value[1:-1].split(",") if v.strip()]
    return [value]


def _is_path(p: Path) -> bool:
    """Whether ``p`` names a file or directory; a value no file can be named (an inline JSON
    override longer than a file name may be) is not one."""
    try:
        return p.exists()
    except OSError:
        return False


def input_digests(command: Sequence[str], skip: Sequence[str] = ()) -> dict[str, str]:
    """``{path: digest}`` of every existing file or directory an argument of ``command`` names
    (its data and models: the files it reads; ``skip``: arguments to leave out, e.g. outputs)."""
    out = {}
    for i, arg in enumerate(command[1:], 1):
        if arg in skip or command[i - 1] in ("--out",):
            continue
        for value in _candidates(arg):
            p = Path(value)
            if value and not value.startswith("-") and _is_path(p):
                digest = path_digest(p)
                if digest is not None:
                    out[value] = digest
    return out


def pinned_checkout(results_dir: Path, where: Path) -> Path:
    """A worktree of the grid's pinned commit under ``where`` (made once, ``git worktree add``), so
    a grid goes on with the code it started on from any later checkout. Raises
    :class:`ProvenanceError` when there is no pin or the pin was a dirty tree (not recreatable)."""
    pinned = read_pin(results_dir)
    if pinned is None:
        raise ProvenanceError(f"--at-pin: the grid has no pin yet ({Path(results_dir) / PIN_FILE}); run it once first")
    if pinned.get("dirty"):
        raise ProvenanceError(f"--at-pin: the pin {code_text(pinned)} was a dirty tree, which git cannot recreate")
    commit = str(pinned["commit"])
    target = Path(where) / commit[:12]
    if not (target / ".git").exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            subprocess.run(["git", "worktree", "add", "--detach", str(target), commit], capture_output=True, text=True,
                           check=True)
        except (OSError, subprocess.CalledProcessError) as e:
            detail = getattr(e, "stderr", "") or str(e)
            raise ProvenanceError(f"--at-pin: cannot check out {commit[:10]} into {target}: "
                                  f"{detail.strip().splitlines()[-1] if detail.strip() else e}") from None
    return target
