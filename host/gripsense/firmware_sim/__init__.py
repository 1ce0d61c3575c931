"""Drive the firmware off the board: the native core (sanitized C) and the real AVR image in simavr."""

import serial

from gripsense.firmware_sim.build import FIRMWARE_DIR, build
from gripsense.firmware_sim.native import NativeCore

# `simavr://` URLs (protocol_simavr.py) for serial.serial_for_url and hence GripperLink.open.
if "gripsense.firmware_sim" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("gripsense.firmware_sim")

__all__ = ["FIRMWARE_DIR", "NativeCore", "build"]
