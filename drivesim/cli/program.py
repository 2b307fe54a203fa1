"""One command-line style for every drivesim program: the parser, its help and its sub-commands.

Every program's ``--help`` starts ``usage: drivesim-<program> [<sub-command>]``, prints its one-line
description once, then the module's examples, and a program that dispatches sub-commands lists
them (each has its own ``--help``). Exit codes, the same in every program:

- 0: done; 1: the work failed; 2: a bad argument, key, value, id or file, rejected before any
  work starts with one line ``<program>: error: ...``; 128 + N: stopped by signal N (SIGTERM is
  143), resumable where the program says so.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Callable, Mapping, Sequence


def split_doc(doc: str) -> tuple[str, str]:
    """A module docstring's first paragraph (the description) and the rest (examples, details)."""
    head, _, rest = (doc or "").strip().partition("\n\n")
    return " ".join(head.split()), rest.strip("\n")


def subcommand_block(prog: str, subcommands: Mapping[str, str]) -> str:
    width = max(len(name) for name in subcommands)
    lines = [f"  {prog} {name:<{width}}  {text}" for name, text in subcommands.items()]
    return "sub-commands (each has its own --help):\n" + "\n".join(lines)


def program_parser(prog: str, doc: str, subcommands: Mapping[str, str] | None = None,
                   usage: str | None = None) -> argparse.ArgumentParser:
    """The parser of ``prog``: its description from ``doc``'s first paragraph (printed once), the
    rest of ``doc`` and any ``subcommands`` (name -> one line) after the options."""
    description, rest = split_doc(doc)
    if description.startswith(prog + ":"):
        description = description[len(prog) + 1:].strip()
    epilog = "\n\n".join(part for part in (subcommand_block(prog, subcommands) if subcommands else "", rest) if part)
    return argparse.ArgumentParser(prog=prog, description=description, epilog=epilog or None, usage=usage,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)


def start_point(text: str) -> int:
    """An argparse type: a town's start point, 1-4."""
    if text not in ("1", "2", "3", "4"):
        raise argparse.ArgumentTypeError(f"must be 1-4, got {text!r}")
    return int(text)


def start_or_random(text: str) -> int | str:
    """An argparse type: a start point 1-4, or ``random`` (Navigate draws a route)."""
    if text == "random":
        return text
    if text not in ("1", "2", "3", "4"):
        raise argparse.ArgumentTypeError(f"must be 1-4 or random, got {text!r}")
    return int(text)


def lazy_main(module: str) -> Callable[[list[str]], int]:
    """``module``'s ``main``, imported only when the sub-command runs (so one program's help
    does not import every sub-command's dependencies)."""
    def run(argv: list[str]) -> int:
        return importlib.import_module(module).main(argv)
    return run


def dispatch(prog: str, doc: str, argv: Sequence[str], subcommands: Mapping[str, tuple[str, Callable]],
             default: Callable[[list[str]], int] | None = None) -> int:
    """Run the sub-command ``argv[0]`` names (``subcommands``: name -> (one line, main)), else
    ``default`` with all of ``argv``; with no default, a missing or unknown sub-command is a usage
    error (exit 2) and ``--help`` lists them."""
    argv = list(argv)
    if argv and argv[0] in subcommands:
        return int(subcommands[argv[0]][1](argv[1:]) or 0)
    if default is not None:
        return int(default(argv) or 0)
    lines = {name: text for name, (text, _) in subcommands.items()}
    p = program_parser(prog, doc, lines, usage=f"{prog} {{{','.join(subcommands)}}} ...")
    p.add_argument("subcommand", choices=list(subcommands), help="what to run (see below)")
    if not argv or argv[0] in ("-h", "--help"):
        if argv:
            p.print_help()
            return 0
        p.print_usage(sys.stderr)
        print(f"{prog}: error: a sub-command is required ({', '.join(subcommands)})", file=sys.stderr)
        return 2
    p.parse_args(argv[:1])  # an unknown name: argparse's one-line error, exit 2
    return 2
