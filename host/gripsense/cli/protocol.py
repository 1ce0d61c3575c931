"""CLI: `gripsense protocol decode` (read a serial capture) and `gripsense bench protocol`."""

from __future__ import annotations

import json
import sys

from gripsense.errors import InputError


def register(commands) -> None:
    commands.group("protocol", "the host-firmware protocol")
    commands.add("protocol decode", "decode a raw byte capture of the serial line, one JSON object per line",
                 _decode, _decode_args)
    commands.add("protocol info", "print the protocol version, schema hash and frame limits", _info,
                 lambda p: p.add_argument("--json", action="store_true", help="print JSON"))
    commands.group("bench", "measure speed and accuracy")
    commands.add("bench protocol", "encode+decode throughput of telemetry frames and line-rate limits",
                 _bench, _bench_args)


def _decode_args(p) -> None:
    p.add_argument("file", help="raw bytes as captured from the serial line ('-' for standard input)")


def _decode(args) -> int:
    from gripsense.protocol.capture import decode_capture

    def chunks():
        try:
            stream = sys.stdin.buffer if args.file == "-" else open(args.file, "rb")
        except OSError as exc:
            raise InputError(f"cannot read capture {args.file}: {exc.strerror}") from None
        with stream:
            while block := stream.read(65536):
                yield block

    for record in decode_capture(chunks()):
        print(json.dumps(record, ensure_ascii=False))
    return 0


def _info(args) -> int:
    from gripsense.protocol import generated as g
    info = {"protocol": f"{g.PROTOCOL_MAJOR}.{g.PROTOCOL_MINOR}", "schema_hash": f"{g.SCHEMA_HASH:08x}",
            "crc": g.CRC_NAME, "default_baud": g.DEFAULT_BAUD, "max_payload": g.MAX_PAYLOAD,
            "max_frame_on_wire": g.MAX_ENCODED + 1, "messages": len(g.MESSAGES)}
    if args.json:
        print(json.dumps(info))
    else:
        for k, v in info.items():
            print(f"{k:18} {v}")
    return 0


def _bench_args(p) -> None:
    p.add_argument("--frames", type=int, default=20000, help="telemetry frames to encode and decode")
    p.add_argument("--json", action="store_true", help="print JSON")


def _bench(args) -> int:
    from gripsense.protocol.bench import run
    if args.frames < 1:
        raise InputError("--frames must be at least 1")
    r = run(args.frames)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"telemetry frames encoded+decoded : {r['frames']}")
    print(f"encode                           : {r['encode_frames_per_s']:,.0f} frames/s")
    print(f"decode                           : {r['decode_frames_per_s']:,.0f} frames/s")
    print(f"encode+decode                    : {r['encode_decode_frames_per_s']:,.0f} frames/s")
    print(f"bytes per telemetry frame on wire: {r['telemetry_frame_bytes']}")
    print(f"largest telemetry rate, 115200   : {r['max_telemetry_hz_115200']:,.0f} Hz "
          f"({r['telemetry_frame_us_115200']:,.0f} us per frame)")
    print(f"largest telemetry rate, 1000000  : {r['max_telemetry_hz_1000000']:,.0f} Hz "
          f"({r['telemetry_frame_us_1000000']:,.0f} us per frame)")
    return 0
