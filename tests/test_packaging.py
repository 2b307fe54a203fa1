"""What ``pip install .`` needs: every third-party import declared as a range in pyproject.toml,
every declared package pinned in constraints.txt within that range, and the package data
(shaders, presets, configs) inside the wheel.

The full check — a wheel installed with its dependencies into a fresh venv, then
``gym.make('drivesim:DriveSim-LaneKeep-v0')`` outside the repository — is ``make wheel-check``
(minutes: it installs torch and ManiSkill anew).
"""
import ast
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("scenes", "drivesim", "policies")
# import name -> distribution name, where they differ
DIST = {"yaml": "pyyaml", "mani_skill": "mani-skill", "rsl_rl": "rsl-rl-lib", "cv2": "opencv-python-headless"}
STDLIB = set(sys.stdlib_module_names)
PROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def _install_requires() -> list[str]:
    return list(PROJECT["dependencies"])


def _extras_require() -> list[str]:
    return [r for reqs in PROJECT["optional-dependencies"].values() for r in reqs]


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[ ;]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _constraints() -> dict[str, Version]:
    pins = {}
    for line in (REPO / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, version = line.strip().partition("==")
            assert version, f"constraints.txt: {line!r} is not an exact pin"
            pins[_name(name)] = Version(version)
    return pins


def test_metadata_gives_ranges_and_constraints_pin_a_version_inside_each():
    pins = _constraints()
    for text in _install_requires() + _extras_require():
        req = Requirement(text)
        assert not any(s.operator in ("==", "===") for s in req.specifier), f"{text}: a pin, not a range"
        assert _name(req.name) in pins, f"{req.name} is declared but constraints.txt does not pin it"
        assert req.specifier.contains(pins[_name(req.name)], prereleases=True), \
            f"constraints.txt pins {req.name}=={pins[_name(req.name)]}, outside {text}"


def test_the_torch_pin_is_written_once():
    """tools/setup.sh and the wheel check install torch through constraints.txt, nowhere else pinned."""
    pinned = [str(p.relative_to(REPO)) for p in (*REPO.glob("*.*"), *(REPO / "tools").glob("*"), REPO / "Makefile")
              if p.is_file() and re.search(r"torch==\d", p.read_text(errors="ignore")) and p.name != "CHANGELOG.md"]
    assert pinned == ["constraints.txt"]


def test_the_version_is_one():
    init = (REPO / "drivesim" / "__init__.py").read_text()
    version = re.search(r'^__version__ = "([^"]+)"', init, re.M).group(1)
    assert PROJECT["dynamic"] == ["version"] and Version(version)
    assert f"version: {version}" in (REPO / "CITATION.cff").read_text()


def test_every_third_party_import_is_declared():
    declared = {_name(r) for r in _install_requires() + _extras_require()}  # an extra's import is lazy
    missing = {}
    for pkg in PACKAGES:
        for path in (REPO / pkg).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else []
                for name in names:
                    top = name.split(".")[0]
                    if top in STDLIB or top in PACKAGES:
                        continue
                    if DIST.get(top, top).lower().replace("_", "-") not in declared:
                        missing.setdefault(top, str(path.relative_to(REPO)))
    if "torch" in declared:  # SummaryWriter imports tensorboard
        assert "tensorboard" in declared
    assert not missing, f"imported but not in pyproject.toml dependencies: {missing}"


@pytest.mark.slow
def test_the_wheel_carries_the_package_data(tmp_path):
    # built from a copy: setuptools writes build/ and *.egg-info into the source tree
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(".git", ".venv", "runs", "outputs", "build", "dist",
                                                             "*.egg-info", "__pycache__", "docs"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), str(src)], check=True, capture_output=True)
    wheel = next(tmp_path.glob("drivesim-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    shaders = {p.relative_to(REPO).as_posix() for p in (REPO / "drivesim/sensors/shaders").rglob("*") if p.is_file()}
    presets = {p.relative_to(REPO).as_posix() for p in (REPO / "scenes/presets").glob("*.yaml")}
    configs = {p.relative_to(REPO).as_posix() for p in (REPO / "drivesim/cli/configs").glob("*.yaml")}
    configs |= {p.relative_to(REPO).as_posix() for p in (REPO / "drivesim/experiments/grids").glob("*.yaml")}
    assert shaders and presets and configs
    assert not (shaders | presets | configs) - set(names)
    assert not [n for n in names if n.startswith("tests/")]
