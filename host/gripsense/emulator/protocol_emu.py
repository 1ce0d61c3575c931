"""pyserial URL handler `emu://`: the emulated gripper board in-process, with a stepped or real-time clock.

    emu://?object=bottle&seed=1&mu=0.4                  stepped clock (the default in code)
    emu://?object=paper_cup&time=realtime&speed=5      a thread runs the board at 5x real time

A --port typed at the prompt (`gripsense device ...`, `calibrate ... --port`) goes through
`protocol.link.interactive_port`, which makes the real-time clock the default there: nothing at
a prompt would advance a stepped clock.

Options: object (ball, bottle, paper_cup, box, wooden_block), seed, mu, mass (kg), present (0/1:
an object between the jaws), ideal (0/1: sensors without spread, noise, hysteresis, drift),
pressure (0/1: pressure sensor fitted), autolift (0/1, default 1: the world lifts the gripper by
0.1 m when the firmware accepts grip_lift; with 0 move it yourself), restock (0/1, default 0: each
grip_close after the object was let go finds a fresh one between the jaws, as a clearing run's next
object), eeprom (a JSON file that keeps config_save across runs),
time (stepped | realtime: the clock), speed (real-time factor).

The stepped clock: simulated time stands still until the caller advances it through the port
object, e.g. ``link.port.advance(0.5)``, ``link.port.step(10)`` or
``link.port.run_until(lambda board: ..., timeout_s=3.0)``. Requests are answered as soon as they
are written, at the current sample, so a GripperLink works unchanged (its timeouts are wall
time, and replies take no simulated time). ``link.port.world`` is the physics (for example
``link.port.world.move_gripper(dz)`` when the simulated arm moves), ``link.port.board`` the board.
gripsense.protocol.link adds "gripsense.emulator" to serial.protocol_handler_packages itself;
other callers do that before serial.serial_for_url.
"""

from __future__ import annotations

import threading
import time
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from gripsense.emulator.board import BoardOptions, EmulatedBoard
from gripsense.errors import InputError

REALTIME_YIELD_S = 0.001   # the real-time clock's pause between chunks of board time, lock released

OPTIONS = ("object", "seed", "mu", "mass", "present", "ideal", "pressure", "autolift", "restock", "eeprom", "time",
           "speed")
USAGE = ("emu://?object=NAME&seed=N&mu=F&mass=KG&present=0|1&ideal=0|1&pressure=0|1&autolift=0|1&restock=0|1"
         "&eeprom=PATH"
         "&time=stepped|realtime&speed=F")


def parse_url(url: str) -> tuple[BoardOptions, str, float]:
    """(board options, clock, speed) from an emu:// URL; SerialException with the usage on bad input."""
    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "emu":
        raise SerialException(f"expected {USAGE}, not {url!r}")
    opts = BoardOptions()
    clock, speed = "stepped", 1.0
    try:
        for key, values in urllib.parse.parse_qs(parts.query, keep_blank_values=True).items():
            value = values[-1]
            if key == "object":
                from gripsense.objects import get_object
                opts.object = get_object(value).name
            elif key == "seed":
                opts.seed = int(value)
            elif key == "mu":
                opts.mu = float(value)
                if not 0.0 < opts.mu < 3.0:
                    raise ValueError(f"mu={value} must lie in (0, 3)")
            elif key == "mass":
                opts.mass_kg = float(value)
                if not 0.0 < opts.mass_kg < 5.0:
                    raise ValueError(f"mass={value} kg must lie in (0, 5)")
            elif key in ("present", "ideal", "pressure", "autolift", "restock"):
                if value not in ("0", "1"):
                    raise ValueError(f"{key}={value!r} must be 0 or 1")
                setattr(opts, {"present": "present", "ideal": "ideal_sensors", "pressure": "pressure_sensor",
                         "autolift": "autolift", "restock": "restock"}[key],
                        value == "1")
            elif key == "eeprom":
                opts.eeprom_path = value
            elif key == "time":
                if value not in ("stepped", "realtime"):
                    raise ValueError(f"time={value!r} must be stepped or realtime")
                clock = value
            elif key == "speed":
                speed = float(value)
                if not 0.0 < speed <= 1000.0:
                    raise ValueError(f"speed={value} must lie in (0, 1000]")
            else:
                raise ValueError(f"unknown option {key!r} (options: {', '.join(OPTIONS)})")
    except (ValueError, InputError) as exc:
        raise SerialException(f"bad emulator URL {url!r}: {exc}; expected {USAGE}") from None
    return opts, clock, speed


class Serial(SerialBase):
    """A pyserial port whose other end is an EmulatedBoard."""

    def __init__(self, *args, **kwargs):
        self.board: EmulatedBoard | None = None
        self._runner: threading.Thread | None = None
        self._stop = threading.Event()
        self.clock = "stepped"
        self.speed = 1.0
        super().__init__(*args, **kwargs)

    def open(self):
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        options, self.clock, self.speed = parse_url(self.port)
        self.board = EmulatedBoard(options)
        self.is_open = True
        self._stop.clear()
        if self.clock == "realtime":
            self._runner = threading.Thread(target=self._run_realtime, name="gripsense-emu-clock", daemon=True)
            self._runner.start()

    def close(self):
        self._stop.set()
        if self._runner is not None and self._runner is not threading.current_thread():
            self._runner.join(timeout=1.0)
        self._runner = None
        if self.board is not None:
            with self.board.lock:
                self.board.data_ready.notify_all()
        self.is_open = False

    def _reconfigure_port(self):
        pass  # baud rate, parity and the like mean nothing in-process

    def _run_realtime(self):
        start = time.monotonic()
        done = 0
        while not self._stop.is_set():
            due = int((time.monotonic() - start) * 1000.0 * self.speed)
            if due > done:
                self.board.step(min(due - done, 50))
                done += min(due - done, 50)
            # Sleep between chunks even when behind: a clock slower than `speed` (a busy machine, a
            # high factor) re-took the board's lock at once and starved the host's reader and
            # writer, so requests timed out on a board that was running.
            self._stop.wait(REALTIME_YIELD_S if due > done else 0.002)

    # -- the emulator's clock (stepped mode) ----------------------------------------------------

    @property
    def world(self):
        return self.board.world

    def advance(self, seconds: float) -> None:
        """Advance simulated time by `seconds` (stepped clock)."""
        self._require_stepped()
        self.board.advance(seconds)

    def step(self, samples: int = 1) -> None:
        """Advance `samples` firmware samples of 1 ms (stepped clock)."""
        self._require_stepped()
        self.board.step(samples)

    def run_until(self, predicate, timeout_s: float, chunk_samples: int = 5) -> bool:
        """Step until predicate(board) is true or timeout_s of simulated time passed; the outcome."""
        self._require_stepped()
        end = self.board.t + int(round(timeout_s * 1000))
        while self.board.t < end:
            if predicate(self.board):
                return True
            self.board.step(min(chunk_samples, end - self.board.t))
        return bool(predicate(self.board))

    def _require_stepped(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        if self.clock != "stepped":
            raise SerialException("this emulator port runs on the real-time clock; open it with time=stepped to step it")

    # -- pyserial interface ---------------------------------------------------------------------

    @property
    def in_waiting(self):
        if not self.is_open:
            raise PortNotOpenError()
        return self.board.output_waiting

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        board = self.board
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        with board.lock:
            while board.output_waiting == 0 and self.is_open:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    break
                board.data_ready.wait(remaining if remaining is not None else 0.1)
            return board.read_output(size)

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        data = bytes(data)
        self.board.receive(data)
        return len(data)

    def reset_input_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()
        self.board.read_output()

    def reset_output_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()

    @property
    def out_waiting(self):
        return 0

    def _update_dtr_state(self):
        pass

    def _update_rts_state(self):
        pass

    def _update_break_state(self):
        pass

    @property
    def cts(self):
        return True

    @property
    def dsr(self):
        return True

    @property
    def ri(self):
        return False

    @property
    def cd(self):
        return True
