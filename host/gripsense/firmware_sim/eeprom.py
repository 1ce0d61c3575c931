"""The firmware's EEPROM image (firmware/core/gs_store.c) built in Python, to preload the simulator."""

from __future__ import annotations

import struct

from gripsense.protocol import generated as g
from gripsense.protocol.crc import crc16_xmodem

EEPROM_SIZE = 4096
VERSION = 1


def image(config: dict[str, int], calibration: list[dict[str, list[int]]]) -> bytes:
    """magic 'GS', version, the 15 parameters (i32 LE, by id), 8 x (16 ADC knots, 16 forces) u16 LE, CRC-16 LE."""
    values = {spec.id: spec.default for spec in g.CONFIG_PARAMS.values()}
    for name, v in config.items():
        values[g.CONFIG_PARAMS[name].id] = int(v)
    body = b"GS" + bytes([VERSION])
    body += b"".join(struct.pack("<i", values[i]) for i in range(1, len(values) + 1))
    if len(calibration) != g.FSR_CHANNELS:
        raise ValueError(f"calibration needs {g.FSR_CHANNELS} tables, got {len(calibration)}")
    for table in calibration:
        body += struct.pack("<16H", *table["adc_counts"]) + struct.pack("<16H", *table["force_mn"])
    body += crc16_xmodem(body).to_bytes(2, "little")
    return body + b"\xff" * (EEPROM_SIZE - len(body))


def default_calibration() -> list[dict[str, list[int]]]:
    from gripsense.slip.calibration import DEFAULT_ADC_KNOTS, DEFAULT_FORCE_MN
    return [{"adc_counts": list(DEFAULT_ADC_KNOTS), "force_mn": list(DEFAULT_FORCE_MN)} for _ in range(g.FSR_CHANNELS)]


def read_config(data: bytes) -> dict[str, int]:
    """The parameters stored in an image (no CRC check: for tests that look inside)."""
    names = {spec.id: name for name, spec in g.CONFIG_PARAMS.items()}
    return {names[i]: struct.unpack_from("<i", data, 3 + 4 * (i - 1))[0] for i in names}
