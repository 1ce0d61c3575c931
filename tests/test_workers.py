"""Worker processes of the long runs go when their parent is killed, instead of running their task to its end."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

PARENT = r"""
import multiprocessing, os, sys, time
from gripsense.workers import init_worker

def task(_):
    time.sleep(120)            # a scene that would keep both cores busy after the parent is gone

if __name__ == "__main__":
    pool = multiprocessing.get_context("spawn").Pool(1, initializer=init_worker, initargs=(os.getpid(),))
    pool.map_async(task, [0])
    while not multiprocessing.active_children():
        time.sleep(0.05)
    print(multiprocessing.active_children()[0].pid, flush=True)
    time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in state          # a zombie has exited; only its parent's reaping is left


def test_a_worker_exits_when_its_parent_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "host")}
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env=env)
    try:
        worker = int(parent.stdout.readline())
        # the worker runs its task; the parent is killed outright (no Ctrl-C, no cleanup)
        time.sleep(1.0)
        assert _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        for _ in range(300):                     # up to 30 s: the task itself sleeps 120 s
            if not _alive(worker):
                break
            time.sleep(0.1)
        assert not _alive(worker), "the worker ran on without its parent"
    finally:
        parent.kill()
        parent.wait()
        try:
            os.kill(worker, signal.SIGKILL)
        except (ProcessLookupError, UnboundLocalError):
            pass
