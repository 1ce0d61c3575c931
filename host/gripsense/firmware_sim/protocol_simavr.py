"""pyserial URL handler `simavr://`: the real AVR image in simavr as a serial port, in lock-step with its reader.

    simavr://                                   idle inputs (no force, atmospheric pressure)
    simavr://?eeprom=/tmp/board.eeprom&adc=0,0,0,0,0,0,0,0,921

Simulated time advances while the port is read (in 1 ms steps until a byte is there or the read
timeout passes), so a GripperLink works unchanged and the firmware runs several times faster
than real time; `port.sim` is the SimBoard (set_adc, run_ms, pulses, stats) for tests. Import
gripsense.firmware_sim (it registers the scheme) or add "gripsense.firmware_sim" to
serial.protocol_handler_packages before serial.serial_for_url.
"""

from __future__ import annotations

import threading
import time
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

USAGE = "simavr://?eeprom=PATH&adc=C0,...,C8"


def parse_url(url: str) -> tuple[str | None, list[int] | None]:
    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "simavr":
        raise SerialException(f"expected {USAGE}, not {url!r}")
    eeprom = adc = None
    for key, values in urllib.parse.parse_qs(parts.query, keep_blank_values=True).items():
        value = values[-1]
        if key == "eeprom":
            eeprom = value
        elif key == "adc":
            try:
                adc = [int(x) for x in value.split(",")]
            except ValueError:
                adc = None
            if adc is None or len(adc) != 9 or any(not 0 <= a <= 1023 for a in adc):
                raise SerialException(f"bad simavr URL {url!r}: adc needs nine counts 0-1023; expected {USAGE}")
        else:
            raise SerialException(f"bad simavr URL {url!r}: unknown option {key!r}; expected {USAGE}")
    return eeprom, adc


class Serial(SerialBase):
    """A pyserial port whose other end is USART0 of the simulated ATmega2560."""

    def __init__(self, *args, **kwargs):
        self.sim = None
        self._lock = threading.RLock()
        super().__init__(*args, **kwargs)

    def open(self):
        from gripsense.firmware_sim.simavr import SimBoard
        if self.is_open:
            raise SerialException("Port is already open.")
        eeprom, adc = parse_url(self.port)
        self.sim = SimBoard(eeprom_path=eeprom, adc=adc if adc is not None else [0] * 8 + [921])
        self.is_open = True

    def close(self):
        with self._lock:
            if self.sim is not None:
                self.sim.close()
                self.sim = None
        self.is_open = False

    def _reconfigure_port(self):
        pass  # the simulated line runs at the firmware's 1 Mbaud whatever the host asks

    @property
    def in_waiting(self):
        if not self.is_open:
            raise PortNotOpenError()
        return len(self.sim.raw_tx)

    def read(self, size=1):
        if not self.is_open:
            raise PortNotOpenError()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        with self._lock:
            while not self.sim.raw_tx:
                self.sim.run_us(1000)
                if deadline is not None and time.monotonic() >= deadline:
                    break
            data = bytes(self.sim.raw_tx[:size])
            del self.sim.raw_tx[:size]
            return data

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        data = bytes(data)
        with self._lock:
            self.sim.write(data)
        return len(data)

    def reset_input_buffer(self):
        with self._lock:
            self.sim.raw_tx.clear()

    def reset_output_buffer(self):
        pass
