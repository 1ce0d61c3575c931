"""`--firmware native`: the firmware's portable C core compiled natively (`firmware_sim.native`,
ASan + UBSan) as the simulated pick's gripper board.

`NativePort` is a `simavr_board.SteppedPort`: the same pyserial surface for the unmodified
GripperLink and the same `AdcSource` on its pins (the vertical physics' `ChainSource`, or the
MuJoCo world's `board_loop.WorldAdc`). Each millisecond: the source steps with the pulse the
core's HAL drives, its nine counts go into one `tick` (a sample period and one background pass,
as the board's main loop runs them). Bytes from the host go straight into the core's receiver
and its replies come at once (no UART timing: that is the AVR image's), as on the Python board.
"""

from __future__ import annotations

from contextlib import ExitStack

from gripsense.firmware_sim.native import NativeCore, NativeCoreError
from gripsense.pipeline.simavr_board import AdcSource, SteppedPort, open_stepped_link, scenario_source


class NativePort(SteppedPort):
    """The other end is firmware/build/native/gs_native: the portable core on the host CPU."""

    def __init__(self, source: AdcSource, timeout: float = 0.02):
        super().__init__(source, timeout)
        self.name = "native://gs_native"
        self.core = NativeCore()
        self._pulse: int | None = None
        self.core.cmd("boot 0")
        self._sent(self._take())
        self._step_ms(self.BOOT_MS)

    def _take(self) -> bytes:
        data = bytes(self.core.wire)
        self.core.wire.clear()
        return data

    @property
    def pulse_us(self) -> int | None:
        return self._pulse

    def _board_ms(self, counts: list[int]) -> bytes:
        (line,) = self.core.cmd("tick " + " ".join(str(int(c)) for c in counts))
        word, value = line.split()
        if word != "servo":
            raise NativeCoreError(f"tick answered {line!r}")
        self._pulse = None if int(value) < 0 else int(value)
        return self._take()

    def _board_rx(self, data: bytes) -> bytes:
        for i in range(0, len(data), 4000):
            self.core.cmd("rx " + data[i:i + 4000].hex())
        return self._take()

    def _board_close(self) -> None:
        self.core.close()


def open_native_link(source: AdcSource, stack: ExitStack):
    """(port, link): the native core with its pins on `source`, the link handshaken; closed by `stack`."""
    return open_stepped_link(NativePort, source, stack)


def open_native_board(scenario, stack: ExitStack, source: AdcSource | None = None):
    """(board, link) with the native core behind the link (the vertical physics unless `source`)."""
    return open_native_link(scenario_source(scenario) if source is None else source, stack)
