"""CRC-16/XMODEM (poly 0x1021, init 0, no reflection, xorout 0; check("123456789") = 0x31C3)."""

import binascii

CHECK_VALUE = 0x31C3


def crc16_xmodem(data: bytes, crc: int = 0) -> int:
    """The protocol's frame CRC over header and payload. binascii's CRC-CCITT with init 0 is XMODEM."""
    return binascii.crc_hqx(data, crc)
