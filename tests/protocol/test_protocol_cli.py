"""`gripsense protocol decode` and `gripsense bench protocol` as a user runs them."""

import json

from gripsense.cli import main

from vectors import load_vectors


def receivable_vectors():
    """Vectors a receiver accepts: the boundary ones at flags 255 set reserved bits and are rejected."""
    return [v for v in load_vectors() if not v["flags"] & ~3]


def test_decode_prints_frames_errors_and_a_summary(tmp_path, capsys):
    frames = [bytes.fromhex(v["frame_hex"]) for v in receivable_vectors()[:5]]
    capture = tmp_path / "line.bin"
    capture.write_bytes(b"\x00\xff\xfe\x00" + frames[0] + b"\x42" * 300 + b"\x00" + b"".join(frames[1:]) + b"\x07\x07")
    assert main(["protocol", "decode", str(capture)]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["error"] for r in records if "error" in r] == ["bad_cobs", "oversize"]
    assert [r["message"] for r in records if "message" in r] == [v["message"] for v in receivable_vectors()[:5]]
    assert records[1]["offset"] == 4 and records[1]["seq"] == receivable_vectors()[0]["seq"]
    summary = records[-1]["summary"]
    assert summary["frames_ok"] == 5 and summary["errors"] == 2 and summary["trailing_bytes"] == 2


def test_decode_of_a_missing_file_is_one_line(tmp_path, capsys):
    assert main(["protocol", "decode", str(tmp_path / "none.bin")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read capture" in err


def test_bench_protocol_reports_line_rates(capsys):
    assert main(["bench", "protocol", "--frames", "200", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["telemetry_frame_bytes"] == 40
    assert r["max_telemetry_hz_1000000"] == 1_000_000 / 400
    assert r["encode_decode_frames_per_s"] > 0
