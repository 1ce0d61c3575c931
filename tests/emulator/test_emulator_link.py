"""The emulator speaks the protocol as the board does: over emu:// in-process and over a real pty."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gripsense.emulator.board import BoardOptions, EmulatedBoard
from gripsense.protocol import generated as g
from gripsense.protocol.errors import NakError
from gripsense.protocol.framing import FrameDecoder, encode_frame
from gripsense.protocol.link import GripperLink

REPO = Path(__file__).resolve().parents[2]


def frames(board):
    return [f.message for f in FrameDecoder().feed(board.read_output())]


def request(board, name, fields=None, seq=1, flags=0):
    board.receive(encode_frame(name, fields or {}, seq, flags))
    out = frames(board)
    replies = [m for m in out if m.is_reply]
    assert len(replies) == 1 and replies[0].seq == seq
    return replies[0]


def test_boot_event_and_identify():
    board = EmulatedBoard(BoardOptions(object="ball"))
    boot, log = frames(board)
    assert (boot.name, boot["kind"], boot.flags, boot.seq) == ("event", g.EventKind.BOOT, 0, 0)
    assert log.name == "log" and "ball" in log["text"] and log.seq == 1
    reply = request(board, "identify_request", {"schema_hash": g.SCHEMA_HASH})
    assert reply.name == "identify_response" and reply.flags == g.FrameFlag.REPLY
    assert reply["schema_hash"] == g.SCHEMA_HASH and reply["board"] == g.Board.EMULATOR


def test_retransmission_is_answered_from_the_cache_not_executed_again():
    board = EmulatedBoard()
    request(board, "grip_close", seq=7)
    again = request(board, "grip_close", seq=7, flags=int(g.FrameFlag.RETRANSMIT))
    assert again.name == "ack"                       # a second close would be nak bad_state
    assert request(board, "grip_close", seq=8)["status"] == g.Status.BAD_STATE
    assert board.counters.retransmitted == 1


def test_version_mismatch_naks_until_a_matching_identify():
    board = EmulatedBoard()
    assert request(board, "identify_request", {"schema_hash": 0x12345678}, seq=1).name == "identify_response"
    assert request(board, "heartbeat", seq=2)["status"] == g.Status.VERSION_MISMATCH
    request(board, "identify_request", {"schema_hash": g.SCHEMA_HASH}, seq=3)
    assert request(board, "heartbeat", seq=4).name == "ack"


def test_unknown_id_bad_length_and_garbage():
    from cobs import cobs
    from gripsense.protocol.crc import crc16_xmodem
    board = EmulatedBoard()
    frames(board)
    body = bytes((0x3F, 9, 0))
    board.receive(cobs.encode(body + crc16_xmodem(body).to_bytes(2, "little")) + b"\0")
    (nak,) = frames(board)
    assert nak.name == "nak" and nak.seq == 9 and nak["status"] == g.Status.UNKNOWN_MESSAGE
    body = bytes((g.MESSAGES["config_get"].id, 10, 0, 1, 2))   # two payload bytes, one expected
    board.receive(cobs.encode(body + crc16_xmodem(body).to_bytes(2, "little")) + b"\0")
    (nak,) = frames(board)
    assert nak["status"] == g.Status.BAD_LENGTH
    board.receive(cobs.encode(b"\x02\x01\x00\x00\x00") + b"\x00" + b"\xff" * 300 + b"\x00")
    assert frames(board) == []
    assert request(board, "heartbeat", seq=11).name == "ack"
    c = board.counters
    assert c.bad_crc == 1 and c.oversize == 1 and c.unknown_id == 1


def test_link_over_emu_url_closes_lifts_and_reports_events():
    with GripperLink.open("emu://?object=bottle&seed=2&mu=0.3&mass=0.35") as link:
        assert link.identity["board"] == g.Board.EMULATOR
        port = link.port
        link.config_set("closing_speed_cdeg_per_s", 6000)
        link.grip_close()
        assert port.run_until(lambda b: b.core.state == g.GripState.HOLDING, timeout_s=3.0)
        port.advance(0.3)
        link.grip_lift()                                       # autolift: the world rises 0.1 m
        port.advance(1.5)
        deadline = time.monotonic() + 5
        seen = []
        while time.monotonic() < deadline and "compensation_applied" not in seen:
            msg = link.messages.get(timeout=1)
            if msg.name == "event":
                seen.append(g.EventKind(msg["kind"]).name.lower())
        assert seen[:3] == ["boot", "contact", "lifted"]
        assert "slip_detected" in seen and "compensation_applied" in seen
        assert port.world.state().lifted
        with pytest.raises(NakError):
            link.grip_close()                                  # not allowed while holding
        assert link.stats.events_lost == 0 and link.stats.frames_lost == 0


def test_config_survives_a_reset_only_when_saved(tmp_path):
    eeprom = tmp_path / "eeprom.json"
    url = f"emu://?object=box&eeprom={eeprom}"
    with GripperLink.open(url) as link:
        link.config_set("slip_threshold_micro", 7000)
        link.config_set("correlation_window", 32)
        link.config_save()
        link.config_set("correlation_window", 8)
        link.port.board.reset()
        link.handshake()                                     # a reset locks the board until identify, as on the AVR
        assert link.config_get("slip_threshold_micro") == 7000
        assert link.config_get("correlation_window") == 32
    with GripperLink.open(url) as link:                      # a new power-on reads the same EEPROM
        assert link.config_get("correlation_window") == 32
        cal = link.fsr_calibration_get(3)
        link.fsr_calibration_set(3, cal[0], [f + 1 for f in cal[1]])
        assert link.fsr_calibration_get(3)[1] == [f + 1 for f in cal[1]]


def test_pty_server_with_unmodified_link():
    proc = subprocess.Popen([str(Path(sys.executable).parent / "gripsense"), "emulate", "--pty", "--object", "ball",
                             "--seed", "3", "--seconds", "30"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=REPO, text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/pts/") and os.path.exists(path)
        with GripperLink.open(path) as link:
            assert link.identity["board"] == g.Board.EMULATOR
            assert link.config_get("contact_threshold_mn") == 400
            link.grip_close()
            deadline = time.monotonic() + 10
            contact = None
            while time.monotonic() < deadline and contact is None:
                msg = link.messages.get(timeout=2)
                if msg.name == "event" and msg["kind"] == g.EventKind.CONTACT:
                    contact = msg
            assert contact is not None and contact["value"] >= 400
            telemetry = None
            while telemetry is None:
                msg = link.messages.get(timeout=2)
                telemetry = msg if msg.name == "telemetry" else None
            assert telemetry["state"] in (g.GripState.HOLDING, g.GripState.COMPENSATING)
            assert telemetry["time_ms"] >= contact["time_ms"] and max(telemetry["force_mn"]) >= 400
            link.grip_open()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_realtime_clock_runs_without_stepping():
    with GripperLink.open("emu://?object=box&time=realtime&speed=20") as link:
        link.config_set("closing_speed_cdeg_per_s", 12000)
        link.grip_close()
        deadline = time.monotonic() + 20
        kinds = []
        while time.monotonic() < deadline and g.EventKind.CONTACT not in kinds:
            msg = link.messages.get(timeout=5)
            if msg.name == "event":
                kinds.append(msg["kind"])
        assert g.EventKind.CONTACT in kinds
        with pytest.raises(Exception, match="time=stepped"):
            link.port.advance(0.1)


def test_a_realtime_clock_that_falls_behind_still_answers_the_host():
    """speed=1000 asks more board time than any machine steps: the clock runs flat out, behind, and
    the host's requests and reads must still get the board between its chunks (before, the clock
    re-took the board's lock at once and heartbeats were sent again and again, some unanswered in 4 tries)."""
    with GripperLink.open("emu://?object=box&time=realtime&speed=1000") as link:
        start = link.port.board.t
        for _ in range(50):
            link.heartbeat()
        link.messages.get(timeout=5)
        assert link.port.board.t > start
        assert (link.stats.retransmitted, link.stats.timeouts) == (0, 0)


@pytest.mark.parametrize("restock", [0, 1])
def test_restock_puts_a_fresh_object_between_the_jaws_after_a_release(restock):
    """emu://...&restock=1 (the bench stand-in of a clearing run): the close after a release finds
    the next object; without it the jaws close on the air where the released object was."""
    with GripperLink.open(f"emu://?object=box&restock={restock}") as link:
        port = link.port
        link.config_set("closing_speed_cdeg_per_s", 6000)
        for pick in range(2):
            link.grip_close()
            port.run_until(lambda b: b.core.state != g.GripState.CLOSING, timeout_s=5.0)
            if pick == 1:
                break
            assert port.board.core.state == g.GripState.HOLDING
            link.grip_lift()
            port.advance(1.5)
            link.grip_open()
            port.run_until(lambda b: b.core.state == g.GripState.OPEN, timeout_s=5.0)
            port.advance(0.5)
            assert port.world.let_go()
        assert (port.board.core.state == g.GripState.HOLDING) == bool(restock)
        # restocked: a fresh object on the table; else still the one let go, which fell
        assert port.world.state().dropped != bool(restock)
