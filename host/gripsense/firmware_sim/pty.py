"""The real AVR image in simavr behind a pty, in real time: a serial port people (and GripperLink) can open."""

from __future__ import annotations

import subprocess
from pathlib import Path

from gripsense.firmware_sim.build import build
from gripsense.firmware_sim.line_protocol import stop_child
from gripsense.firmware_sim.simavr import SimError


class PtyBoard:
    """gs_sim --pty as a child process; `path` is the pty to open (1 Mbaud is accepted, the line is simulated)."""

    def __init__(self, eeprom_path: str | Path | None = None, adc: list[int] | None = None):
        elf, sim = build("avr"), build("sim")
        args = [str(sim), "--pty"]
        if eeprom_path is not None:
            args += ["--eeprom", str(eeprom_path)]
        if adc is not None:
            if len(adc) != 9 or any(not 0 <= int(a) <= 1023 for a in adc):
                raise SimError(f"--adc needs nine counts 0-1023 (A0-A7, A8), got {adc}")
            args += ["--adc", ",".join(str(int(a)) for a in adc)]
        args.append(str(elf))
        # stdin stays a pipe: gs_sim exits when it closes, so the child never outlives us.
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        line = self.proc.stdout.readline().strip()
        if not line.startswith("/dev/"):
            err = self.proc.stderr.read()[-2000:]
            self.proc.kill()
            raise SimError(f"gs_sim --pty did not start: {line or err}")
        self.path = line

    def close(self) -> None:
        stop_child(self.proc, timeout_s=10)

    def __enter__(self) -> "PtyBoard":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
