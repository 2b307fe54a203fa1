"""The shape of the code: small modules, no import cycles, layering, tests that share via helpers."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("scenes", "drivesim", "policies")
#: drivesim's application layer: the programs and the grids, which may use policies
APPLICATION = ("drivesim.cli", "drivesim.experiments")
MAX_LINES = 400


def _modules() -> list[str]:
    names = []
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            parts = path.relative_to(REPO).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def test_no_module_is_over_400_lines():
    long = {str(p.relative_to(REPO)): n for pkg in (*PACKAGES, "tests") for p in (REPO / pkg).rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


# Each module imported first, with every project module forgotten before it (third-party
# packages stay loaded, which keeps this fast): an import cycle fails when it is entered from
# the module that closes it, so every module must get its turn to be first.
_IMPORT_EACH = """
import importlib, sys, traceback
names = sys.argv[1:]
ours = lambda m: m.split('.')[0] in {packages!r}
bad = []
for name in names:
    for m in [m for m in sys.modules if ours(m)]:
        del sys.modules[m]
    try:
        importlib.import_module(name)
    except Exception:
        bad.append(name + ': ' + traceback.format_exc(limit=-3).strip().splitlines()[-1])
print('\\n'.join(bad))
sys.exit(1 if bad else 0)
"""


@pytest.mark.slow
def test_every_module_imports_on_its_own_first():
    names = _modules()
    code = _IMPORT_EACH.format(packages=PACKAGES)
    out = subprocess.run([sys.executable, "-c", code, *names], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, f"modules that fail to import first:\n{out.stdout}{out.stderr[-2000:]}"


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(REPO).with_suffix("").parts)


def test_layering_is_one_way():
    """scenes <- drivesim <- policies <- drivesim.cli / drivesim.experiments: scenes imports none
    of the others, drivesim's core not policies nor the programs, policies not the programs."""
    app = lambda m: any(m == a or m.startswith(a + ".") for a in APPLICATION)  # noqa: E731
    rules = {"scenes": lambda m: m.split(".")[0] in ("drivesim", "policies"),
             "drivesim": lambda m: m.split(".")[0] == "policies" or app(m),
             "policies": app}
    bad = []
    for pkg, banned in rules.items():
        for path in (REPO / pkg).rglob("*.py"):
            if app(_module_name(path)):
                continue  # the application layer may import everything below it
            bad += [f"{path.relative_to(REPO)} imports {m}" for m in _imports(path) if banned(m)]
    assert not bad, bad


def test_nothing_installs_a_generic_top_level_package():
    """The programs live under drivesim; ``tools/`` keeps scripts only (no package to install)."""
    assert not (REPO / "tools" / "__init__.py").exists() and not (REPO / "experiments" / "__init__.py").exists()
    import tomllib

    found = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    assert sorted(found["include"]) == sorted(f"{p}*" for p in PACKAGES)


def test_tests_share_code_through_conftest_and_helpers_only():
    bad = []
    for path in (REPO / "tests").rglob("*.py"):
        for m in _imports(path):
            if m.startswith("tests.") and m.split(".")[-1].startswith("test_"):
                bad.append(f"{path.relative_to(REPO)} imports {m}")
    assert not bad, bad
