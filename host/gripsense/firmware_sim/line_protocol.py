"""The firmware's child processes (native core, gs_sim): their text protocol, and stopping them.

A command is one line; its answer is lines up to a lone ".". "error ..." ends an answer as a
failure, and "tx HEX" lines (native core only) carry bytes the firmware sent.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable

_STDERR_TAIL = 4000


def send_line(proc: subprocess.Popen, line: str, error: type[Exception], name: str) -> None:
    """Write one command line; `error` says that `name` died if the pipe is gone."""
    try:
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
    except BrokenPipeError:
        raise error(f"{name} died before {line[:60]!r}: {proc.stderr.read()[-_STDERR_TAIL:]}") from None


def read_answer(proc: subprocess.Popen, error: type[Exception], name: str, context: str,
                on_tx: Callable[[bytes], None] | None = None) -> list[str]:
    """The answer lines of one command (without the "."); "tx" lines go to `on_tx` where given."""
    out = []
    while True:
        got = proc.stdout.readline()
        if not got:
            raise error(f"{name} died on {context}: {proc.stderr.read()[-_STDERR_TAIL:]}")
        got = got.rstrip("\n")
        if got == ".":
            return out
        if on_tx is not None and got.startswith("tx "):
            on_tx(bytes.fromhex(got[3:]))
        elif got.startswith("error "):
            raise error(got)
        else:
            out.append(got)


def stop_child(proc: subprocess.Popen, timeout_s: float) -> None:
    """End a child that exits when its stdin closes; kill it if it has not after `timeout_s`."""
    if proc.poll() is None:
        proc.stdin.close()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    proc.stdout.close()
    proc.stderr.close()
