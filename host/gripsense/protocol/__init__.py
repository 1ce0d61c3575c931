"""The host side of the gripsense protocol: codec, framing, and the serial link to the firmware.

The message tables in generated.py come from protocol/gripsense.toml (tools/gen-protocol).
"""

from gripsense.protocol.codec import CodecError, Message, decode_payload, encode_payload
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, FrameError, FrameStats, encode_frame

__all__ = ["CodecError", "DecodedFrame", "FrameDecoder", "FrameError", "FrameStats", "Message",
           "decode_payload", "encode_frame", "encode_payload"]
