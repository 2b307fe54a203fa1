"""mkdocs hook: the CLI reference page, written from the programs' own ``--help`` at build time.

``docs/cli.md`` holds the marker ``<!-- cli-reference -->``; the hook replaces it with the help
of every console script in ``pyproject.toml`` and of each of its sub-commands, so the page
cannot drift from the parsers. The help is collected in one child process (importing drivesim
takes seconds), with the repository first on its path, so the checkout's code answers.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MARKER = "<!-- cli-reference -->"
PAGE = "cli.md"
#: modes a program chooses by a flag rather than a sub-command (the sub-commands come from each
#: program's own ``SUBCOMMANDS``)
FLAG_MODES = {"drivesim-pretrain": [["--dataset", "drivesim"]]}
#: modes without a parser of their own: the module whose docstring says how they are used
DOC_ONLY = {"drivesim-eval": [("--suite", "drivesim.cli.eval_suite")]}
_cache: str | None = None


def scripts() -> dict[str, str]:
    """The console scripts of ``pyproject.toml``: name -> ``module:function``."""
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def _capture(entry: str, argv: list[str]) -> str:
    """What ``entry(argv)`` prints, stdout and stderr together; a ``SystemExit`` ends it."""
    import contextlib
    import importlib
    import io

    module, func = entry.split(":")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        try:
            getattr(importlib.import_module(module), func)(argv)
        except SystemExit:
            pass
    return buf.getvalue().rstrip()


def collect() -> list[dict]:
    """Every program's and sub-command's help, in the order of ``pyproject.toml``."""
    import importlib

    out = []
    for name, entry in scripts().items():
        out.append({"command": name, "text": _capture(entry, ["--help"])})
        program = importlib.import_module(entry.split(":")[0])
        subs = [[key] for key in getattr(program, "SUBCOMMANDS", {})] + FLAG_MODES.get(name, [])
        for sub in subs:
            out.append({"command": f"{name} {' '.join(sub)}", "text": _capture(entry, [*sub, "--help"])})
        for flag, module in DOC_ONLY.get(name, []):
            doc = importlib.import_module(module).__doc__ or ""
            out.append({"command": f"{name} {flag}", "text": doc.strip().replace("``", "")})
    return out


def render(entries: list[dict]) -> str:
    """The entries as Markdown: a heading and a code block each."""
    parts = []
    for e in entries:
        level = "##" if " " not in e["command"] else "###"
        parts.append(f"{level} `{e['command']}`\n\n```text\n{e['text']}\n```\n")
    return "\n".join(parts)


def reference() -> str:
    """The generated Markdown, from a child process (cached for the build)."""
    global _cache
    if _cache is None:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
                   COLUMNS="80", NO_COLOR="1", PYTHONWARNINGS="ignore")
        with tempfile.TemporaryDirectory() as tmp:
            target = Path(tmp) / "help.json"
            proc = subprocess.run([sys.executable, __file__, str(target)], cwd=ROOT, env=env, capture_output=True,
                                  text=True)
            if proc.returncode != 0 or not target.is_file():
                raise RuntimeError(f"cli_reference: collecting the programs' --help failed:\n{proc.stderr[-4000:]}")
            _cache = render(json.loads(target.read_text()))
    return _cache


def on_pre_build(config) -> None:  # noqa: ANN001 (mkdocs' hook signature)
    global _cache
    _cache = None  # `mkdocs serve` rebuilds: the help is read anew each time


def on_page_markdown(markdown: str, page, config, files) -> str:  # noqa: ANN001 (mkdocs' hook signature)
    if page.file.src_uri != PAGE:
        return markdown
    if MARKER not in markdown:
        raise RuntimeError(f"cli_reference: {PAGE} lacks the marker {MARKER}")
    return markdown.replace(MARKER, reference())


if __name__ == "__main__":  # the child: its JSON goes to a file, whatever the programs print
    Path(sys.argv[1]).write_text(json.dumps(collect()))
