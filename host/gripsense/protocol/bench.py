"""Benchmark of the protocol codec: telemetry encode+decode throughput and the line rates it allows."""

from __future__ import annotations

import time

from gripsense.protocol import generated as g
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame

BITS_PER_BYTE = 10  # 8N1: start bit, 8 data bits, stop bit


def sample_telemetry(i: int) -> dict:
    return {"time_ms": i, "force_mn": [(i * 37 + k * 101) % 20000 for k in range(8)],
            "correlation_q15": (i * 13) % 32767, "slip_determinant_micro": (i * 7) % 100000,
            "state": int(g.GripState.HOLDING), "servo_angle_cdeg": 6500, "vacuum_pressure_pa": -1200}


def run(frames: int = 20000) -> dict:
    """Encode and decode `frames` telemetry frames; returns the measured numbers."""
    samples = [sample_telemetry(i) for i in range(frames)]
    t0 = time.perf_counter()
    wire = [encode_frame("telemetry", s, i & 0xFF) for i, s in enumerate(samples)]
    t1 = time.perf_counter()
    decoder = FrameDecoder()
    decoded = sum(isinstance(x, DecodedFrame) for w in wire for x in decoder.feed(w))
    t2 = time.perf_counter()
    if decoded != frames:
        raise RuntimeError(f"decoded {decoded} of {frames} frames")
    size = max(len(w) for w in wire)
    return {
        "frames": frames,
        "encode_frames_per_s": frames / (t1 - t0),
        "decode_frames_per_s": frames / (t2 - t1),
        "encode_decode_frames_per_s": frames / (t2 - t0),
        "telemetry_frame_bytes": size,
        "max_telemetry_hz_115200": 115200 / (BITS_PER_BYTE * size),
        "max_telemetry_hz_1000000": 1_000_000 / (BITS_PER_BYTE * size),
        "telemetry_frame_us_115200": size * BITS_PER_BYTE / 115200 * 1e6,
        "telemetry_frame_us_1000000": size * BITS_PER_BYTE / 1_000_000 * 1e6,
    }
