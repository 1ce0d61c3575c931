"""`gripsense pick --sim --firmware simavr`: the real AVR image in simavr as the pick's gripper board.

SimavrPort looks like a pyserial port, so the unmodified GripperLink talks to the firmware through
the simulated USART. Its far end steps in lock-step, 1 ms at a time: its ADC source steps the
physics with the servo pulse measured on the pin and hands back the nine ADC counts (eight FSRs,
the pressure), which go into the simulated ADC, then 1 ms of the AVR. A request runs the
simulation until its reply is out (a few ms of board time, which the next advance() then owes less).

The ADC source is the narrow interface `AdcSource`: `step(pulse_us) -> nine counts`, one
millisecond. Two exist:

- `ChainSource` (the vertical pick, `pipeline.rig.SimRig`): the emulator's `emulator.physics.World`
  with the board's own `SensorChain`, exactly what the Python board reads on that physics;
- `world.board_loop.WorldAdc` (the MuJoCo pick, `pipeline.world_rig.WorldRig`): one millisecond of
  the MuJoCo world and the counts its own sensor chain produced, the same counts
  `board_loop.attach` hands the Python board.
"""

from __future__ import annotations

import threading
from contextlib import ExitStack
from typing import Protocol

from gripsense.emulator.physics import World
from gripsense.emulator.sensors import SensorChain
from gripsense.errors import HardwareError
from gripsense.protocol.framing import DecodedFrame, FrameDecoder

REPLY_LIMIT_MS = 100
DT_S = 0.001


class AdcSource(Protocol):
    """What the AVR's pins are wired to: one millisecond of physics with the servo pulse measured
    on D11 (None before the first pulse), and the nine ADC counts the board then reads (A0-A7 the
    FSRs, A8 the pressure sensor)."""

    def step(self, pulse_us: int | None) -> list[int]: ...


class ChainSource:
    """The emulator's vertical physics through the FSR / divider / ADC chain (the vertical pick)."""

    def __init__(self, world: World, seed: int):
        self.world = world
        self.sensors = SensorChain(seed=seed + 1)

    def step(self, pulse_us: int | None) -> list[int]:
        forces = self.world.step(pulse_us, DT_S)
        return self.sensors.sample(forces, self.world.vacuum_pa, DT_S)


class SteppedPort:
    """A serial port whose other end is a firmware build stepped 1 ms at a time with its ADC fed by
    `source`; subclasses say how to run one millisecond of it (`_board_ms`) and to feed it bytes."""

    name = "stepped://"
    BOOT_MS = 5

    def __init__(self, source: AdcSource, timeout: float = 0.02):
        self.timeout = timeout
        self.source = source
        self.t_ms = 0
        self._target_ms = 0
        self._out = bytearray()
        self._lock = threading.Lock()
        self._data = threading.Condition(self._lock)
        self._rx = FrameDecoder()        # what the host sends, to know which replies to wait for
        self._tx = FrameDecoder()        # what the firmware sends
        self._replied: set[int] = set()
        self.is_open = True

    # -- what a firmware build provides -----------------------------------------------------------
    @property
    def pulse_us(self) -> int | None:
        """The servo pulse the board drives now (None: none yet)."""
        raise NotImplementedError

    def _board_ms(self, counts: list[int]) -> bytes:
        """One millisecond of the firmware with these nine ADC counts; the bytes it sent."""
        raise NotImplementedError

    def _board_rx(self, data: bytes) -> bytes:
        """Bytes into the firmware's UART; the bytes it sent at once (none where the UART takes time)."""
        raise NotImplementedError

    def _board_close(self) -> None:
        raise NotImplementedError

    def _sent(self, data: bytes) -> None:
        if not data:
            return
        for item in self._tx.feed(data):
            if isinstance(item, DecodedFrame) and item.message.is_reply:
                self._replied.add(item.message.seq)
        with self._data:
            self._out += data
            self._data.notify_all()

    def _step_ms(self, n: int = 1) -> None:
        for _ in range(n):
            self._sent(self._board_ms(self.source.step(self.pulse_us)))
            self.t_ms += 1

    # -- the pyserial surface GripperLink uses ---------------------------------------------------
    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise HardwareError("the simulated board's port is closed")
        seqs = [i.message.seq for i in self._rx.feed(bytes(data))
                if isinstance(i, DecodedFrame) and i.message.spec.is_request]
        for seq in seqs:
            self._replied.discard(seq)
        self._sent(self._board_rx(bytes(data)))
        for seq in seqs:
            if seq in self._replied:
                continue
            for _ in range(REPLY_LIMIT_MS):
                self._step_ms()
                if seq in self._replied:
                    break
        return len(data)

    def read(self, size: int = 1) -> bytes:
        with self._data:
            if not self._out and self.is_open:
                self._data.wait(self.timeout)
            out = bytes(self._out[:size])
            del self._out[:size]
            return out

    @property
    def in_waiting(self) -> int:
        return len(self._out)

    def close(self) -> None:
        if self.is_open:
            self.is_open = False
            with self._data:
                self._data.notify_all()
            self._board_close()

    # -- the board surface the simulated pick uses -----------------------------------------------
    def advance(self, seconds: float) -> None:
        self._target_ms += round(seconds * 1000)
        if self._target_ms > self.t_ms:
            self._step_ms(self._target_ms - self.t_ms)

    @property
    def ahead_s(self) -> float:
        """How far replies ran the board ahead of the time it was asked to advance to."""
        return max(0, self.t_ms - self._target_ms) / 1000.0

    def set_world(self, world: World) -> None:
        """The vertical pick's physics for this grasp (the sensor chain stays)."""
        self.source.world = world

    def set_source(self, source: AdcSource) -> None:
        """Wire the pins to other physics (the MuJoCo rig, when it rebuilds its world for the cup)."""
        self.source = source


class SimavrPort(SteppedPort):
    """The other end is firmware/build/gripsense.elf running in simavr: the pulse measured on D11,
    the counts into the simulated ADC, requests through the simulated USART (replies take ms)."""

    def __init__(self, source: AdcSource, timeout: float = 0.02):
        from gripsense.firmware_sim.simavr import SimBoard
        super().__init__(source, timeout)
        self.name = "simavr://gripsense.elf"
        self.sim = SimBoard()
        self._step_ms(self.BOOT_MS)

    @property
    def pulse_us(self) -> int | None:
        return self.sim.last_pulse_us

    def _board_ms(self, counts: list[int]) -> bytes:
        self.sim.set_adc(counts)
        self.sim.run_us(1000)
        data = bytes(self.sim.raw_tx)
        self.sim.raw_tx.clear()
        return data

    def _board_rx(self, data: bytes) -> bytes:
        self.sim.write(data)
        return b""

    def _board_close(self) -> None:
        self.sim.close()


def scenario_source(scenario) -> ChainSource:
    """The pins on the vertical physics of `scenario` with no object yet, until the rig's `set_world`."""
    world = World(scenario.object, mu=scenario.mu, mass_kg=scenario.mass_kg, seed=scenario.seed, present=False)
    return ChainSource(world, scenario.seed)


def open_stepped_link(port_class, source: AdcSource, stack: ExitStack):
    """(port, link): a `SteppedPort` of `port_class` with its pins on `source`, the link
    handshaken; both closed by `stack`."""
    from gripsense.protocol.link import GripperLink
    port = port_class(source)
    stack.callback(port.close)
    link = GripperLink(port, name=port.name, timeout_s=2.0)
    stack.callback(link.close)
    link.handshake(timeout_s=10.0)
    return port, link


def open_simavr_board(scenario, stack: ExitStack, source: AdcSource | None = None):
    """(board, link) with the AVR image behind the link; builds the image first if needed.

    Without `source` the pins see the vertical physics with no object (`scenario_source`), until
    the rig's `set_world`; the MuJoCo rig passes its world's `WorldAdc` from the start."""
    return open_simavr_link(scenario_source(scenario) if source is None else source, stack)


def open_simavr_link(source: AdcSource, stack: ExitStack):
    """(port, link): the AVR image with its pins on `source`, the link handshaken; closed by `stack`."""
    return open_stepped_link(SimavrPort, source, stack)
