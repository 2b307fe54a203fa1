"""Output folders checked before any work: a CLI that cannot write its results says so at once."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def unwritable_reason(folder: str | os.PathLike) -> str | None:
    """Why ``folder`` cannot be created and written to (None if it can). Nothing is created:
    the nearest existing ancestor must be a writable folder."""
    path = Path(folder).absolute()
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        return f"{path}: cannot be a folder ({probe} is a file)"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{path}: not writable ({probe} does not allow creating files)"
    if probe.is_relative_to("/proc") or probe.is_relative_to("/sys"):
        return f"{path}: not writable ({probe} is a kernel file system)"
    return None


def require_writable(prog: str, flag: str, folder: str | os.PathLike) -> None:
    """Exit 2 with one line naming ``flag`` when ``folder`` cannot be written (before any work)."""
    reason = unwritable_reason(folder)
    if reason is not None:
        print(f"{prog}: error: {flag}: {reason}", file=sys.stderr)
        raise SystemExit(2)
