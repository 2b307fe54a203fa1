"""What ``pip install .`` needs: every third-party import declared, setup.py and requirements.txt
alike, and the package data (shaders, presets, configs) inside the wheel.

The full check — a wheel installed with its dependencies into a fresh venv, then
``gym.make('drivesim:DriveSim-LaneKeep-v0')`` outside the repository — is ``make wheel-check``
(minutes: it installs torch and ManiSkill anew).
"""
import ast
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("scenes", "drivesim", "policies", "tools", "experiments")
# import name -> distribution name, where they differ
DIST = {"yaml": "pyyaml", "mani_skill": "mani-skill", "rsl_rl": "rsl-rl-lib", "cv2": "opencv-python-headless"}
STDLIB = set(sys.stdlib_module_names)


def _install_requires() -> list[str]:
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return [ast.literal_eval(e) for e in node.value.elts]
    raise AssertionError("setup.py has no install_requires")


def _extras_require() -> list[str]:
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "extras_require":
            return [r for reqs in ast.literal_eval(node.value).values() for r in reqs]
    return []


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[ ;]", requirement, maxsplit=1)[0].lower()


def test_setup_py_and_requirements_txt_list_the_same_pins():
    reqs = [ln.strip() for ln in (REPO / "requirements.txt").read_text().splitlines()
            if ln.strip() and not ln.startswith("#") and _name(ln) != "pytest"]
    assert sorted(reqs) == sorted(_install_requires())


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
    assert not missing, f"imported but not in setup.py install_requires: {missing}"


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
    configs = {p.relative_to(REPO).as_posix() for p in (REPO / "tools/configs").glob("*.yaml")}
    configs |= {p.relative_to(REPO).as_posix() for p in (REPO / "experiments/grids").glob("*.yaml")}
    assert shaders and presets and configs
    assert not (shaders | presets | configs) - set(names)
    assert not [n for n in names if n.startswith("tests/")]
