"""Drive the firmware off the board: the native core (sanitized C) and the real AVR image in simavr."""

from gripsense.firmware_sim.build import FIRMWARE_DIR, build
from gripsense.firmware_sim.native import NativeCore

__all__ = ["FIRMWARE_DIR", "NativeCore", "build"]
