"""Build firmware targets with `make -C firmware` (Debian's avr-gcc, clang, libsimavr)."""

from __future__ import annotations

import shutil
import subprocess
import threading
from pathlib import Path

from gripsense.errors import GripsenseError

FIRMWARE_DIR = Path(__file__).resolve().parents[3] / "firmware"
BUILD_DIR = FIRMWARE_DIR / "build"

TARGETS = {
    "avr": BUILD_DIR / "gripsense.elf",
    "native": BUILD_DIR / "native" / "gs_native",
    "fuzz": BUILD_DIR / "fuzz" / "gs_fuzz",
    "sim": BUILD_DIR / "sim" / "gs_sim",
}
_MAKE_TARGET = {"avr": "all"}
_TOOLS = {"avr": "avr-gcc", "native": "clang", "fuzz": "clang", "sim": "cc"}
_lock = threading.Lock()


class FirmwareBuildError(GripsenseError):
    """The firmware could not be built."""


def build(target: str) -> Path:
    """Build `target` (avr, native, fuzz, sim) if it is out of date; returns the binary's path."""
    if target not in TARGETS:
        raise FirmwareBuildError(f"unknown firmware target {target!r}: choose one of {', '.join(TARGETS)}")
    if not (FIRMWARE_DIR / "Makefile").exists():
        raise FirmwareBuildError(f"{FIRMWARE_DIR}/Makefile is missing: run from a gripsense checkout")
    tool = _TOOLS[target]
    if shutil.which(tool) is None or shutil.which("make") is None:
        raise FirmwareBuildError(f"{tool} or make is not installed: run tools/setup.sh")
    with _lock:
        proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), _MAKE_TARGET.get(target, target)],
                              capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-15:]
        raise FirmwareBuildError(f"building firmware target {target} failed:\n" + "\n".join(tail))
    return TARGETS[target]


def build_output(target: str = "avr") -> str:
    """The size line `make` prints for the AVR image (flash and static RAM)."""
    build(target)
    proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), "size"], capture_output=True, text=True, check=True)
    return proc.stdout
