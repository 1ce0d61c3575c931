"""Worker processes of the long runs (`bench clear`, `experiment`): they leave Ctrl-C to the parent and go when it goes.

Ctrl-C reaches the whole process group: the parent stops its workers and keeps what finished,
so a worker ignores SIGINT (or each would print its own traceback). A parent killed outright
(SIGKILL, SIGTERM) cannot stop them: a worker then ran its scene to the end (a minute or two of
both cores) before it found the parent's pipe closed, so each also watches its parent and exits
the moment it is gone. Workers write nothing themselves: what finished is the parent's to keep.
"""

from __future__ import annotations

import os
import signal
import threading
import time

PARENT_POLL_S = 0.5          # how often a worker looks for its parent


def init_worker(parent_pid: int) -> None:
    """A pool's `initializer` (give it `os.getpid()` of the parent)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_without, args=(parent_pid,), daemon=True, name="parent-watch").start()


def _exit_without(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(1)             # the parent is gone: nothing here is anyone's to keep
