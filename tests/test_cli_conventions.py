"""Every program and sub-command keeps one command-line style (drivesim/cli/program.py): its help
starts with its own usage line, prints its description once and lists its sub-commands; a bad
option is one ``<program>: error:`` line and exit 2."""
import contextlib
import importlib
import io
import tomllib
from pathlib import Path

import pytest

from drivesim.cli.program import split_doc

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]


def _module(script: str):
    return importlib.import_module(SCRIPTS[script].split(":")[0])


def _commands() -> list[tuple[str, list[str]]]:
    """(program, sub-command argv) for every console script and each sub-command it dispatches."""
    found = []
    for script in SCRIPTS:
        found.append((script, []))
        found += [(script, [name]) for name in getattr(_module(script), "SUBCOMMANDS", {})]
    return found


def _call(script: str, argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = _module(script).main(argv)
        except SystemExit as e:
            code = e.code
    return code, out.getvalue(), err.getvalue()


COMMANDS = _commands()


def test_every_console_script_is_a_drivesim_cli_main():
    assert sorted(SCRIPTS) == ["drivesim-bench", "drivesim-eval", "drivesim-experiment", "drivesim-pretrain",
                               "drivesim-render", "drivesim-train"]
    assert all(target.startswith("drivesim.cli.") and target.endswith(":main") for target in SCRIPTS.values())
    assert len(COMMANDS) >= len(SCRIPTS) + 12  # render 3, bench 8, eval 1


@pytest.mark.parametrize("script,sub", COMMANDS, ids=[" ".join([s, *a]) for s, a in COMMANDS])
def test_help_names_the_program_prints_its_description_once_and_lists_sub_commands(script, sub):
    code, out, err = _call(script, [*sub, "--help"])
    prog = " ".join([script, *sub])
    assert code == 0, err[-500:]
    first = out.splitlines()[0]
    assert first.startswith(f"usage: {prog}"), first
    subcommands = getattr(_module(script), "SUBCOMMANDS", {})
    if not sub:
        for name in subcommands:
            assert f"{script} {name} " in out, f"{script} --help does not list {name}"
    description = next(line.strip() for line in out.splitlines()[1:] if line.strip())
    assert out.count(description) == 1, f"{prog}: the description is printed more than once"


@pytest.mark.parametrize("script,sub", COMMANDS, ids=[" ".join([s, *a]) for s, a in COMMANDS])
def test_a_bad_option_is_one_error_line_and_exit_2(script, sub):
    code, out, err = _call(script, [*sub, "--no-such-option"])
    prog = " ".join([script, *sub])
    assert code == 2
    assert err.strip().splitlines()[-1].startswith(f"{prog}: error:"), err[-300:]


def test_a_program_of_sub_commands_only_says_which_are_missing():
    code, _, err = _call("drivesim-bench", [])
    assert code == 2 and err.strip().splitlines()[-1].startswith("drivesim-bench: error: a sub-command is required")
    code, _, err = _call("drivesim-bench", ["nosuch"])
    assert code == 2 and "invalid choice: 'nosuch'" in err.strip().splitlines()[-1]


def test_split_doc_takes_the_first_paragraph_as_the_description():
    assert split_doc("prog: does a thing\nover two lines.\n\n    prog --x\n") == ("prog: does a thing over two lines.",
                                                                               "    prog --x")


#: one spelling per concept: these spellings are retired (what replaced them in brackets)
RETIRED_OPTIONS = {"--set": "positional KEY=VALUE", "--kwargs": "positional KEY=VALUE", "--town": "--towns",
                   "--start": "--starts", "--seed-list": "--seeds", "--max-steps": "--max-episode-steps"}


@pytest.mark.parametrize("script,sub", COMMANDS, ids=[" ".join([s, *a]) for s, a in COMMANDS])
def test_options_keep_one_spelling_and_files_are_named_file(script, sub):
    import re

    _, out, _ = _call(script, [*sub, "--help"])
    for retired, instead in RETIRED_OPTIONS.items():
        assert not re.search(rf"(?<![\w-]){re.escape(retired)}(?![\w-])", out), f"{retired}: use {instead}"
    usage = out.split("\n\n")[0]
    for flag in ("--json", "--csv"):
        assert not re.search(rf"{flag}(?! FILE)(?![\w-])", usage), f"{flag} takes a FILE"


@pytest.mark.parametrize("script,sub", COMMANDS, ids=[" ".join([s, *a]) for s, a in COMMANDS])
def test_a_seed_option_says_what_it_seeds(script, sub):
    import re

    _, out, _ = _call(script, [*sub, "--help"])
    options = out.split("options:", 1)[-1]
    for match in re.finditer(r"^\s+(--seeds?) [^\n]*\n?((?:\s{10,}[^\n]*\n)*)", options, re.M):
        text = " ".join(match.group(0).split())
        assert re.search(r"traffic|training", text), f"{match.group(1)}: say whether it is a traffic or a training seed"
