#!/usr/bin/env bash
# Idempotent set-up for drivesim on a fresh Debian 12 (bookworm) or 13 (trixie) machine.
#  - system packages: Mesa lavapipe >= 24.3 (SAPIEN needs VK_KHR_external_semaphore_fd;
#    Debian 12's own Mesa 22.3 lacks it, so on bookworm it comes from bookworm-backports),
#    the Vulkan loader, libusb-1.0-0 (open3d), libegl1 / libgl1 for the renderer, and g++ with
#    Python's headers (torch.compile's CPU kernels: train.algorithm.compile_encoder);
#  - a virtual environment (default .venv, override with DRIVESIM_VENV) with the project
#    installed editable with the exact versions of constraints.txt (the one place they are pinned;
#    its torch pin takes the CPU build from the local disk where there is one).
# Safe to run again: it skips what is already done.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${DRIVESIM_VENV:-.venv}"
PY="${PYTHON:-python3}"

log() { printf '[setup] %s\n' "$*"; }

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

system_ok() {
  # lavapipe's ICD present and its package at >= 24.3, the other libraries, the toolchain
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge 24.3 && dpkg -s libvulkan1 libusb-1.0-0 >/dev/null 2>&1 && toolchain_ok
}

toolchain_ok() {
  # a C++ compiler and the headers of the Python the venv is made from
  command -v g++ >/dev/null 2>&1 && "$PY" -c 'import os, sysconfig, sys
sys.exit(not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")))'
}

install_system() {
  if [ "${DRIVESIM_SKIP_APT:-0}" = 1 ]; then log "DRIVESIM_SKIP_APT=1: not touching system packages"; return; fi
  if system_ok; then log "system packages present (mesa-vulkan-drivers $(dpkg-query -W -f='${Version}' mesa-vulkan-drivers))"; return; fi
  local codename
  codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
  export DEBIAN_FRONTEND=noninteractive
  local target=()
  if [ "$codename" = bookworm ]; then
    if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
      log "adding bookworm-backports (Mesa >= 24.3 for lavapipe)"
      echo "deb http://deb.debian.org/debian bookworm-backports main" | as_root tee /etc/apt/sources.list.d/drivesim-backports.list >/dev/null
    fi
    target=(-t bookworm-backports)
  fi
  log "apt-get update"
  as_root apt-get update -qq
  log "installing mesa-vulkan-drivers libvulkan1 libusb-1.0-0 libegl1 libgl1 ${target[*]}"
  as_root apt-get install -y -qq --no-install-recommends "${target[@]}" mesa-vulkan-drivers libvulkan1
  as_root apt-get install -y -qq --no-install-recommends libusb-1.0-0 libegl1 libgl1 libgomp1
  toolchain_ok || as_root apt-get install -y -qq --no-install-recommends g++ python3-dev
  system_ok || { log "ERROR: mesa-vulkan-drivers >= 24.3, g++ or Python's headers could not be installed"; exit 1; }
}

install_python() {
  if [ ! -x "$VENV/bin/python" ]; then
    log "creating virtual environment $VENV"
    "$PY" -m venv "$VENV"
  fi
  local stamp="$VENV/.drivesim-installed"
  local want
  want=$(cat pyproject.toml setup.py constraints.txt 2>/dev/null | sha256sum | cut -d' ' -f1 || true)
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    log "python packages up to date in $VENV"; return
  fi
  log "installing python packages into $VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  # torch first, at its constrained version: a resolve that reached it through another package
  # could pick a multi-GB CUDA build before the CPU one on disk.
  "$VENV/bin/python" -m pip install -q -c constraints.txt torch
  # the [ray] extra (drivesim-experiment --backend ray), [test] and [docs] (mkdocs): the test
  # suite exercises all three (tests/test_docs.py builds the site)
  "$VENV/bin/python" -m pip install -q -c constraints.txt -e ".[ray,test,docs]"
  echo "$want" > "$stamp"
}

install_system
install_python
log "done: activate with 'source $VENV/bin/activate'"
