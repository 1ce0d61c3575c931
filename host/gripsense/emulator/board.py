"""The emulated gripper board: the reference firmware (GripCore) speaking the protocol, wired to the physics.

Bytes from the host go in through `receive()`; frames for the host come out of `read_output()`.
Time is stepped: `step(n)` advances n samples of 1 ms (physics, sensors, firmware), so a caller
decides how fast simulated time runs. Requests are carried out when they arrive, at the current
sample index (BEHAVIOUR.md: requests are handled at the start of the next sample), and answered
at once. Receiver rules, reply cache and version check follow protocol/README.md.
"""

from __future__ import annotations

import json
import threading
from collections import deque
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from cobs import cobs

from gripsense.atomic import replace_file
from gripsense.errors import InputError
from gripsense.protocol import generated as g
from gripsense.protocol.codec import CodecError, decode_payload
from gripsense.protocol.crc import crc16_xmodem
from gripsense.protocol.framing import encode_frame
from gripsense.emulator.physics import World
from gripsense.emulator.sensors import SensorChain
from gripsense.slip.calibration import FsrCalibration, table_problem
from gripsense.slip.grip import GripCore, Reply, SampleResult, pulse_us

FIRMWARE_VERSION = (0, 1, 0)
OUTPUT_LIMIT_BYTES = 1 << 20     # the host's receive buffer; beyond it frames are dropped and counted
DT_S = 0.001
EXECUTED_KEYS = 8                # firmware/core/gs_app.h GS_EXECUTED_KEYS: what request_status_get can tell about


@dataclass
class LinkCounters:
    """The firmware's receive/transmit counters (the link_stats message)."""

    frames_ok: int = 0
    bad_crc: int = 0
    bad_cobs: int = 0
    oversize: int = 0
    truncated: int = 0
    unknown_id: int = 0
    dropped: int = 0
    retransmitted: int = 0
    # UART receive errors: the emulator has no UART (bytes arrive whole), so these stay 0 as on native
    framing_errors: int = 0
    overrun_errors: int = 0
    parity_errors: int = 0
    rx_overflow: int = 0


@dataclass
class BoardOptions:
    """How to build an emulated board (the emu:// URL and `gripsense emulate` options)."""

    object: str = "bottle"
    seed: int = 0
    mu: float | None = None
    mass_kg: float | None = None
    present: bool = True
    ideal_sensors: bool = False
    pressure_sensor: bool = True
    eeprom_path: str | None = None
    autolift: bool = True          # the world lifts the gripper 0.1 m when the firmware takes grip_lift
    restock: bool = False          # each grip_close after a release finds a fresh object between the jaws
                                   # (a clearing run on the bench stand-in: the next object, not the one let go)
    extra: dict = field(default_factory=dict)


class EmulatedBoard:
    """Firmware behaviour + protocol + physics world + sensor chain, in lock-step."""

    def __init__(self, options: BoardOptions | None = None):
        self.options = options or BoardOptions()
        o = self.options
        self.world = World(o.object, mu=o.mu, mass_kg=o.mass_kg, seed=o.seed, present=o.present)
        self.sensors = SensorChain(seed=o.seed + 1, ideal=o.ideal_sensors)
        self.lock = threading.RLock()
        self._out = bytearray()
        self.data_ready = threading.Condition(self.lock)
        self.counters = LinkCounters()
        self._rx = bytearray()
        self._rx_overflow = False
        self._tx_seq = 0
        self.trace: list[SampleResult] | None = None   # set to [] to record every sample
        self.requests: list[tuple[str, dict]] | None = None   # set to [] to record every executed request
        # The link's latency (`set_link_latency`; 0: frames handled and sent at once, as before)
        self.latency_samples = 0
        self._inbox: deque[tuple[int, bytes]] = deque()     # (due sample, raw frame) host -> board
        self._held: deque[tuple[int, bytes]] = deque()      # (release sample, frame) board -> host
        self._immediate = 0
        self.on_wait: Callable[[float], None] | None = None
        # The first boot starts unlocked, unlike the AVR image: in-process users (world.board_loop,
        # the bench) talk to it without a handshake, and every host link identifies first anyway.
        self.core = self._boot(g.ResetCause.POWER_ON, locked=False)

    # -- life cycle ------------------------------------------------------------------------------

    def _boot(self, cause: g.ResetCause, locked: bool = True) -> GripCore:
        """Start the firmware from scratch: RAM state (config, grip, counters, reply cache) lost,
        EEPROM kept; locked until an identify with the host's schema hash, as the AVR image."""
        config, calibration = None, None
        stored = self._load_eeprom()
        # The file is replaced whole (atomic.replace_file), so it holds the last complete save or nothing:
        # there is no older copy to fall back to, and a damaged file is a person's edit (InputError).
        self.reset_cause = cause
        self.config_source, self.store_sequence = g.ConfigSource.DEFAULTS_BLANK, 0
        if stored is not None:
            config, calibration, self.store_sequence = stored
            self.config_source = g.ConfigSource.EEPROM
        core = GripCore(config=config, calibration=calibration, pressure_sensor=self.options.pressure_sensor,
                        reset_cause=cause)
        self._forget_requests()
        self._version_ok = not locked
        self._pulse: int | None = None          # the servo is not driven until a command moves it
        self._tx_seq = 0
        self.counters = LinkCounters()
        self.core = core
        for event in core.take_events():
            self._send_event(event)
        o = self.options
        self.log(g.LogLevel.INFO, f"gripsense emulator {'.'.join(map(str, FIRMWARE_VERSION))}: "
                 f"{o.object if o.present else 'no object'}, seed {o.seed}")
        return core

    def reset(self, cause: g.ResetCause = g.ResetCause.EXTERNAL) -> None:
        """A reset (DTR toggle, watchdog): RAM state is lost, EEPROM kept; the servo pulse goes on unless it
        is a power-on (the AVR board's .noinit record, BEHAVIOUR.md section 7 "Reset")."""
        with self.lock:
            held = None if cause == g.ResetCause.POWER_ON else self._pulse
            self._rx.clear()
            self._inbox.clear()                 # frames still on their way in are lost with the RAM
            # board time restarts at 0: frames already on the wire out keep what is left of their delay
            t = self.t
            self._held = deque((max(0, due - t), frame) for due, frame in self._held)
            self.core.t = 0                     # so the 0x00 is timed as the new boot's own frames
            self._queue(b"\x00")                # ends any frame the reset cut off (protocol/README.md)
            self._boot(cause)
            if held is not None:
                self.core.resume_pulse(held)
                self._pulse = pulse_us(self.core.angle)

    def _load_eeprom(self):
        path = self.options.eeprom_path
        data = getattr(self, "_eeprom", None)
        if data is None and path and Path(path).exists():
            try:
                data = json.loads(Path(path).read_text())
            except (OSError, ValueError, RecursionError) as exc:
                why = " ".join(str(exc).split()) or type(exc).__name__
                raise InputError(f"emulator EEPROM file {path} is unreadable ({why}): delete it to start fresh") from None
            return _eeprom_contents(data, path)
        if data is None:
            return None
        return _eeprom_contents(data, "<memory>")

    def _save_eeprom(self) -> None:
        stored = self.core.eeprom
        sequence = (self.store_sequence + 1) & 0xFFFFFFFF     # as the firmware's two-slot store counts saves
        image = {"sequence": sequence, "config": stored["config"],
                 "calibration": [c.to_dict() for c in stored["calibration"]]}
        if self.options.eeprom_path:
            # Whole or not at all: a crash mid-write leaves the previous save in place.
            replace_file(self.options.eeprom_path, json.dumps(image))
        self._eeprom = image
        self.store_sequence = sequence

    # -- host -> board ---------------------------------------------------------------------------

    def receive(self, data: bytes) -> None:
        """Bytes from the host's transmit line; complete frames are handled at once (with a link
        latency: `latency_samples` later, the board stepping until the reply is back, see
        `set_link_latency`)."""
        with self.lock:
            delayed = False
            for byte in bytes(data):
                if byte == 0:
                    if self._rx_overflow:
                        self.counters.oversize += 1
                    elif self._rx:
                        if self.latency_samples and not self._immediate:
                            self._inbox.append((self.t + self.latency_samples, bytes(self._rx)))
                            delayed = True
                        else:
                            self._frame(bytes(self._rx))
                    self._rx.clear()
                    self._rx_overflow = False
                elif not self._rx_overflow:
                    self._rx.append(byte)
                    if len(self._rx) > g.MAX_ENCODED:
                        self._rx_overflow = True
                        self._rx.clear()
            if delayed:
                # the host waits for the reply: the frame travels, is handled, the reply travels back
                n = 2 * self.latency_samples
                self.step(n)
                if self.on_wait is not None:
                    self.on_wait(n * DT_S)

    def set_link_latency(self, samples: int, on_wait: Callable[[float], None] | None = None) -> None:
        """Delay the link by `samples` ms each way, in board time (a simple model of USB frames, UART
        and a non-real-time host: `world.bench_errors.latency_steps`).

        A frame from the host is handled at the start of the sample `samples` after it arrived, and
        every frame the board sends (replies, events, telemetry) reaches the host `samples` after it
        was queued. A request's writer is the host waiting for its reply, so `receive` steps the board
        through the round trip (2 x samples) before it returns and calls `on_wait(seconds)`, for the
        host's clock to count the wait. Frames sent inside `immediate()` skip the link (the simulated
        clock's own barrier heartbeats, which the bench's asynchronous heartbeat thread would send)."""
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
            raise InputError(f"link latency {samples!r} samples: give a non-negative whole number of ms")
        with self.lock:
            self.latency_samples = samples
            self.on_wait = on_wait
            if samples == 0:
                self._release(flush=True)
                while self._inbox:
                    self._frame(self._inbox.popleft()[1])

    @contextmanager
    def immediate(self):
        """Frames written in this block are handled at once, their replies sent at once (after what
        the link already delivered): a simulation barrier, no part of the modelled link."""
        with self.lock:
            self._immediate += 1
        try:
            yield
        finally:
            with self.lock:
                self._immediate -= 1

    def _release(self, flush: bool = False) -> None:
        """Move the frames whose link delay has passed to the host's side (all with `flush`)."""
        held = self._held
        if not held:
            return
        t = self.t
        while held and (flush or held[0][0] <= t):
            self._out += held.popleft()[1]
            self.data_ready.notify_all()

    def _frame(self, raw: bytes) -> None:
        c = self.counters
        try:
            body = cobs.decode(raw)
        except cobs.DecodeError:
            c.bad_cobs += 1
            return
        if len(body) < g.HEADER_SIZE + g.CRC_SIZE:
            c.truncated += 1
            return
        if crc16_xmodem(body[:-2]) != int.from_bytes(body[-2:], "little"):
            c.bad_crc += 1
            return
        msg_id, seq, flags = body[0], body[1], body[2]
        spec = g.MESSAGES_BY_ID.get(msg_id)
        if spec is None or not spec.is_request:
            c.unknown_id += 1
            if spec is None and msg_id < 0x80:
                self._reply(seq, Reply.nak(g.Status.UNKNOWN_MESSAGE, msg_id), cache=False)
            return
        c.frames_ok += 1
        self.core.note_host_frame()
        payload = body[g.HEADER_SIZE:-2]
        if spec.name == "request_status_get":
            self._status_query(spec, seq, payload)
            return
        key = (seq, msg_id, crc16_xmodem(payload))
        # identify starts a session and always runs: a new host may start at the cached seq.
        if spec.name != "identify_request" and key == self._cache_key and self._cache_reply is not None:
            c.retransmitted += 1
            self._queue(self._cache_reply, reply=True)
            return
        self._cache_key, self._cache_reply = key, None   # this request's reply replaces the cached one
        try:
            fields = decode_payload(spec, payload)
        except CodecError:
            self._reply(seq, Reply.nak(g.Status.BAD_LENGTH, 0))
            return
        if spec.name == "identify_request" or self._version_ok:
            self._executed.append(key)   # refused or not, it ran: its reply (ack or nak) says how
            if self.requests is not None:
                self.requests.append((spec.name, fields))
        self._reply(seq, self._execute(spec.name, fields))

    def _forget_requests(self) -> None:
        """The reply cache and the executed-request ring, as after a reset (RAM lost)."""
        self._cache_key: tuple[int, int, int] | None = None   # (seq, id, payload CRC) the cached reply answers
        self._cache_reply: bytes | None = None
        self._executed: deque[tuple[int, int, int]] = deque(maxlen=EXECUTED_KEYS)

    def _status_query(self, spec, seq: int, payload: bytes) -> None:
        """request_status_get: never cached, never changes the cache, needs the handshake (as the C core)."""
        try:
            q = decode_payload(spec, payload)
        except CodecError:
            self._reply(seq, Reply.nak(g.Status.BAD_LENGTH, 0), cache=False)
            return
        if not self._version_ok:
            self._reply(seq, Reply.nak(g.Status.VERSION_MISMATCH), cache=False)
            return
        # config_save completes at once here, so in_progress (a save still writing) never arises.
        done = (q["seq"], q["msg_id"], q["payload_crc"]) in self._executed
        outcome = g.RequestOutcome.EXECUTED if done else g.RequestOutcome.NOT_SEEN
        self._reply(seq, Reply("request_status", {"seq": q["seq"], "msg_id": q["msg_id"], "outcome": int(outcome)}),
                    cache=False)

    def _execute(self, name: str, fields: dict) -> Reply:
        if name == "identify_request":
            self._version_ok = fields["schema_hash"] == g.SCHEMA_HASH
            return Reply("identify_response", self.identity())
        if not self._version_ok:
            return Reply.nak(g.Status.VERSION_MISMATCH)
        if name == "link_stats_get":
            return Reply("link_stats", dict(vars(self.counters)))
        if name == "board_status_get":
            return Reply("board_status", self.board_status())
        if name == "grip_close" and self.options.restock and self.world.let_go():
            self.world.restock()
        reply = self.core.handle(name, fields)
        if name == "config_save" and reply.name == "ack":
            try:
                self._save_eeprom()
            except OSError:
                reply = Reply.nak(g.Status.STORAGE_ERROR)   # as the firmware's failed verify; the old file stays
        if name == "grip_lift" and reply.name == "ack" and self.options.autolift:
            self.world.start_lift()
        for event in self.core.take_events():
            self._send_event(event)
        return reply

    def board_status(self) -> dict:
        """The board_status fields: this boot's reset cause, where its settings came from, the save count."""
        return {"reset_cause": int(self.reset_cause), "config_source": int(self.config_source),
                "store_sequence": self.store_sequence, "uptime_ms": self.t & 0xFFFFFFFF}

    def identity(self) -> dict:
        """The identify_response fields of this board."""
        options = g.BuildOption.SIMULATED | (g.BuildOption.PRESSURE_SENSOR if self.options.pressure_sensor else 0)
        major, minor, patch = FIRMWARE_VERSION
        return {"protocol_major": g.PROTOCOL_MAJOR, "protocol_minor": g.PROTOCOL_MINOR,
                "schema_hash": g.SCHEMA_HASH, "firmware_major": major, "firmware_minor": minor,
                "firmware_patch": patch, "board": int(g.Board.EMULATOR), "sensor_count": g.FSR_CHANNELS,
                "sample_rate_hz": 1000, "build_options": int(options)}

    def _reply(self, seq: int, reply: Reply, cache: bool = True) -> None:
        fields = dict(reply.fields)
        if reply.name == "nak":
            fields = {"status": int(fields["status"]), "detail": int(fields["detail"]) & 0xFF}
        frame = encode_frame(reply.name, fields, seq, int(g.FrameFlag.REPLY))
        if cache:
            self._cache_reply = frame
        self._queue(frame, reply=True)

    # -- board -> host ---------------------------------------------------------------------------

    def _queue(self, frame: bytes, reply: bool = False) -> None:
        with self.lock:
            self._queue_locked(frame, reply)

    def _queue_locked(self, frame: bytes, reply: bool) -> None:
        if len(self._out) + len(frame) > OUTPUT_LIMIT_BYTES and not reply:
            self.counters.dropped += 1
            return
        if self.latency_samples and not self._immediate:
            self._held.append((self.t + self.latency_samples, frame))     # on the wire until then
            return
        self._out += frame
        self.data_ready.notify_all()

    def _unsolicited(self, name: str, fields: dict) -> None:
        self._queue(encode_frame(name, fields, self._tx_seq, 0))
        self._tx_seq = (self._tx_seq + 1) & 0xFF

    def _send_event(self, event) -> None:
        self._unsolicited("event", {"time_ms": event.t & 0xFFFFFFFF, "event_index": event.index,
                                    "kind": int(event.kind), "detail": event.detail & 0xFF,
                                    "value": max(-(1 << 31), min((1 << 31) - 1, event.value))})

    def log(self, level: g.LogLevel, text: str) -> None:
        with self.lock:
            self._unsolicited("log", {"level": int(level), "text": text.encode()[:100]})

    def read_output(self, size: int | None = None) -> bytes:
        """Take up to `size` bytes (all if None) of what the board has sent."""
        with self.lock:
            n = len(self._out) if size is None else min(size, len(self._out))
            data = bytes(self._out[:n])
            del self._out[:n]
            return data

    @property
    def output_waiting(self) -> int:
        return len(self._out)

    # -- time ------------------------------------------------------------------------------------

    @property
    def t(self) -> int:
        """The next sample index (= firmware time in ms)."""
        return self.core.t

    def step(self, samples: int = 1) -> None:
        """Advance `samples` ms: physics with the current servo pulse, sensors, one firmware sample."""
        with self.lock:
            for _ in range(samples):
                if self._inbox:             # frames whose link delay has passed: start of this sample
                    while self._inbox and self._inbox[0][0] <= self.t:
                        self._frame(self._inbox.popleft()[1])
                forces = self.world.step(self._pulse, DT_S)
                adc = self.sensors.sample(forces, self.world.vacuum_pa, DT_S)
                result = self.core.step(adc)
                self._pulse = None if result.servo_cdeg is None else pulse_us(result.servo_cdeg)
                for event in result.events:
                    self._send_event(event)
                if result.telemetry is not None:
                    tm = dict(result.telemetry)
                    tm["servo_angle_cdeg"] = max(-32768, min(32767, tm["servo_angle_cdeg"]))
                    self._unsolicited("telemetry", tm)
                if self.trace is not None:
                    self.trace.append(result)
                if self._held:
                    self._release()

    def advance(self, seconds: float) -> None:
        """Advance simulated time by `seconds` (rounded to whole samples)."""
        self.step(int(round(seconds / DT_S)))


def _eeprom_contents(data, path) -> tuple[dict[str, int], list[FsrCalibration], int]:
    """(config, calibration, sequence) from an emulator EEPROM image, or an InputError naming what is wrong and
    the fix. Files from before the sequence number count as sequence 0."""
    def bad(why: str) -> InputError:
        return InputError(f"emulator EEPROM file {path} has the wrong structure ({why}); delete it to start fresh "
                          "or give a file written by the emulator's config_save")
    if not isinstance(data, dict) or not isinstance(data.get("config"), dict) or not isinstance(data.get("calibration"), list):
        raise bad('expected {"config": {...}, "calibration": [...]}')
    sequence = data.get("sequence", 0)
    if isinstance(sequence, bool) or not isinstance(sequence, int) or not 0 <= sequence < 1 << 32:
        raise bad(f"sequence is {sequence!r}, not an integer 0..2^32-1")
    config = data["config"]
    unknown = sorted(set(config) - set(g.CONFIG_PARAMS))
    if unknown:
        raise bad(f"unknown config parameter {unknown[0]!r}")
    missing = sorted(set(g.CONFIG_PARAMS) - set(config))
    if missing:
        raise bad(f"config lacks {missing[0]!r}")
    for name, value in config.items():
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(f"config {name} is {value!r}, not an integer")
    calibration = data["calibration"]
    if len(calibration) != g.FSR_CHANNELS:
        raise bad(f"calibration has {len(calibration)} tables, need {g.FSR_CHANNELS}")
    tables = []
    for i, c in enumerate(calibration):
        if not isinstance(c, dict) or not all(isinstance(c.get(k), list) and all(
                isinstance(x, int) and not isinstance(x, bool) for x in c[k]) for k in ("adc_counts", "force_mn")):
            raise bad(f"calibration[{i}] needs integer lists adc_counts and force_mn")
        problem = table_problem(c["adc_counts"], c["force_mn"])
        if problem is not None:
            raise bad(f"calibration[{i}]: {problem[1]}")
        tables.append(FsrCalibration(tuple(c["adc_counts"]), tuple(c["force_mn"])))
    return dict(config), tables, sequence
