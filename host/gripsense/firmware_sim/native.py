"""The firmware's portable core compiled natively (ASan + UBSan), driven line by line over a pipe."""

from __future__ import annotations

import subprocess

from gripsense.firmware_sim.build import build
from gripsense.firmware_sim.line_protocol import read_answer, send_line
from gripsense.protocol.framing import DecodedFrame, FrameDecoder, encode_frame
from gripsense.protocol.codec import Message


class NativeCoreError(RuntimeError):
    """The native core crashed (a sanitizer report) or answered something unexpected."""


class NativeCore:
    """One native firmware process. `cmd()` returns the answer lines; sent bytes are collected in `wire`."""

    def __init__(self):
        self.path = build("native")
        self.proc = subprocess.Popen([str(self.path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, bufsize=1)
        self.decoder = FrameDecoder()
        self.wire = bytearray()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
        err = self.proc.stderr.read()
        self.proc.stderr.close()
        self.proc.stdout.close()
        if self.proc.returncode:
            raise NativeCoreError(f"native core exited with {self.proc.returncode}:\n{err[-4000:]}")

    def __enter__(self) -> "NativeCore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def cmd(self, line: str) -> list[str]:
        """Send one command; returns its answer lines without the 'tx' lines (those go to `wire`)."""
        send_line(self.proc, line, NativeCoreError, "native core")
        return read_answer(self.proc, NativeCoreError, "native core", repr(line[:60]), self.wire.extend)

    def script(self, lines: list[str]) -> list[list[str]]:
        """Run many commands, pipelined (a thread writes while this one reads); returns all answer lines, split."""
        import threading

        def writer():
            try:
                for line in lines:
                    self.proc.stdin.write(line + "\n")
                self.proc.stdin.flush()
            except BrokenPipeError:
                pass
        th = threading.Thread(target=writer, daemon=True)
        th.start()
        out: list[list[str]] = []
        try:
            for line in lines:
                out += [got.split() for got in read_answer(self.proc, NativeCoreError, "native core",
                                                           repr(line[:60]), self.wire.extend)]
        finally:
            th.join()
        return out

    def one(self, line: str) -> list[str]:
        """A command with exactly one answer line, split into words."""
        out = self.cmd(line)
        if len(out) != 1:
            raise NativeCoreError(f"{line[:40]!r} answered {out!r}")
        return out[0].split()

    # ---- as a device on a wire
    def boot(self, cause: int = 0) -> list[Message]:
        self.cmd(f"boot {cause}")
        return self.take()

    def send_bytes(self, data: bytes) -> list[Message]:
        for i in range(0, len(data), 4000):
            self.cmd("rx " + data[i:i + 4000].hex())
        return self.take()

    def send(self, name: str, seq: int, flags: int = 0, **fields) -> list[Message]:
        return self.send_bytes(encode_frame(name, fields, seq, flags))

    def sample(self, adc: list[int], n: int = 1) -> list[Message]:
        """`n` samples of the same nine ADC counts (A0-A7, A8 pressure)."""
        if len(adc) != 9:
            raise ValueError(f"a sample has 9 ADC counts, got {len(adc)}")
        self.cmd("sample " + " ".join(str(int(a)) for a in adc) + f" {n}")
        return self.take()

    def poll(self, n: int = 1) -> list[Message]:
        self.cmd(f"poll {n}")
        return self.take()

    def state(self) -> dict[str, int]:
        w = self.one("state")
        return {w[i]: int(w[i + 1]) for i in range(0, len(w), 2)}

    def take(self) -> list[Message]:
        """The messages the firmware sent since the last call (the receiver's errors raise)."""
        items = self.decoder.feed(bytes(self.wire))
        self.wire.clear()
        msgs = []
        for item in items:
            if not isinstance(item, DecodedFrame):
                raise NativeCoreError(f"the firmware sent an invalid frame: {item}")
            msgs.append(item.message)
        return msgs
