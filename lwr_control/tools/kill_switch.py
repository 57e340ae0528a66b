"""A test's way to kill a worker in the middle of its episode, as a native crash would end it.

LWR_KILL_WORKER_AT="INDEX" makes the process that starts episode (or motion) INDEX of an
`lwr eval` or `lwr dataset generate` kill itself with SIGKILL, every time it is tried;
"INDEX:FILE" only the first time: FILE is made just before the kill, and while it exists the
episode runs. For tests only (tests/test_streamed_results.py); unset, nothing happens.
"""
from __future__ import annotations

import os
import signal
from pathlib import Path

ENV = "LWR_KILL_WORKER_AT"


def maybe_kill(index: int) -> None:
    """SIGKILL this process if LWR_KILL_WORKER_AT names episode `index` (see the module's text)."""
    setting = os.environ.get(ENV)
    if not setting:
        return
    at, _, once = setting.partition(":")
    if int(at) != index or (once and Path(once).exists()):
        return
    if once:
        Path(once).touch()
    os.kill(os.getpid(), signal.SIGKILL)
