"""Output folders checked before any work: a CLI that cannot write its results says so at once."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any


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


def print_and_write(text: str, figures: Any, out: Path | None, stem: str) -> None:
    """Print a Markdown page; with ``out``, also write it as ``<out>/<stem>.md`` beside its
    figures as ``<out>/<stem>.json``."""
    print(text, end="")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{stem}.md").write_text(text)
        (out / f"{stem}.json").write_text(json.dumps(figures, indent=1))
