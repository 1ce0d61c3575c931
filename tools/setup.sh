#!/usr/bin/env bash
# Installs everything gripsense and its tests need on Debian/Ubuntu: apt packages, then a
# virtual environment in .venv with the package installed editable. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

# libusb for pyrealsense2; the AVR toolchain, Arduino core and simavr for the firmware build and
# hardware-in-the-loop tests; clang for the native core's sanitizers and fuzzing; jemalloc for CPU
# training and the grasp bench (grasp README, Allocator).
APT_PACKAGES=(python3-venv libusb-1.0-0 gcc-avr avr-libc binutils-avr arduino-core-avr
              simavr libsimavr-dev libelf-dev pkg-config clang libclang-rt-dev make libjemalloc2)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing apt packages: ${missing[*]}"
  sudo_cmd=(); [[ $(id -u) == 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

PYTHON=${PYTHON:-python3}
if [[ ! -x .venv/bin/python ]]; then
  echo "setup: creating .venv with $($PYTHON --version)"
  "$PYTHON" -m venv .venv
fi
if ! .venv/bin/python -c "import gripsense, torch, torchvision" 2>/dev/null \
   || [[ pyproject.toml -nt .venv/.gripsense-installed ]]; then
  echo "setup: installing Python packages into .venv (torch takes a while)"
  .venv/bin/pip install -q --upgrade pip
  # A torch/torchvision pair known to work together; pip takes them from a local cache where one exists.
  .venv/bin/pip install -q "torch==2.14.1" "torchvision==0.29.1"
  .venv/bin/pip install -q -e ".[test]"
  touch .venv/.gripsense-installed
fi
echo "setup: ready (.venv/bin/gripsense)"
