"""Episodes on both cores: results in job order, a worker that dies is an error, not a hang, and a
signal to the parent ends every process within seconds, keeping what finished."""
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from lwr_control.config import SweepConfig
from lwr_control.tools import parallel
from lwr_control.tools.parallel import Interrupted, WorkerDied, map_on_stacks, stream_on_stacks
from perception.dataset import read_dataset, read_motion


def _square(stack, job):
    return job * job


def _die_on_one(stack, job):
    if job == 1:
        os._exit(3)  # as a crash in native code would end it
    return job


@pytest.mark.parametrize("workers", [1, 2])
def test_a_ctrl_c_while_the_caller_handles_a_result_stops_the_stream_with_its_count(workers):
    stream = stream_on_stacks(_square, [1, 2, 3], SweepConfig(video=False), workers=workers)
    first = next(stream)
    assert first[1] == {0: 1, 1: 4, 2: 9}[first[0]]
    os.kill(os.getpid(), signal.SIGINT)  # while this caller handles the result: held back to the stream
    with pytest.raises(Interrupted, match=r"SIGINT: [1-3] of 3 jobs had finished"):
        list(stream)


def test_results_come_back_in_job_order():
    assert map_on_stacks(_square, [3, 1, 2, 5], SweepConfig(video=False), workers=2) == [9, 1, 4, 25]


def test_a_worker_that_dies_is_an_error_not_a_hang():
    with pytest.raises(WorkerDied, match="a worker process died"):
        map_on_stacks(_die_on_one, [0, 1, 2, 3], SweepConfig(video=False), workers=2)


class _DiesWhenIdle(ProcessPoolExecutor):
    """A pool whose worker is found dead when its second job is handed over, as one killed between jobs."""

    def submit(self, *args, **kwargs):
        self.handed = getattr(self, "handed", 0) + 1
        if self.handed == 2:
            raise BrokenProcessPool("a worker died while idle")
        return super().submit(*args, **kwargs)


def test_a_worker_that_dies_between_two_jobs_costs_no_job(monkeypatch):
    monkeypatch.setattr(parallel, "ProcessPoolExecutor", _DiesWhenIdle)
    results = dict(stream_on_stacks(_square, [1, 2, 3, 4], SweepConfig(video=False), workers=2))
    assert results == {0: 1, 1: 4, 2: 9, 3: 16}   # it used to end the whole stream


class Started:
    """`lwr ARGS` in its own session (so its process group holds it and its workers), stderr collected."""

    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", *args], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, start_new_session=True)
        self.t0 = time.monotonic()
        self._stderr = bytearray()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for chunk in iter(lambda: self.proc.stderr.read1(4096), b""):
            self._stderr.extend(chunk)

    @property
    def stderr(self) -> str:
        return self._stderr.decode(errors="replace")

    def wait_until(self, ready, timeout=180.0):
        """Poll `ready()` (the workers import torch and MuJoCo first: seconds, more on a busy machine)."""
        while not ready():
            assert self.proc.poll() is None, f"ended early ({self.proc.returncode}): {self.stderr}"
            assert time.monotonic() - self.t0 < timeout, f"nothing finished in {timeout} s: {self.stderr}"
            time.sleep(0.05)
        return time.monotonic() - self.t0

    def finished_one(self, total: int) -> bool:  # the progress bar's "k/total", k > 0
        return re.search(rf"\b[1-9]\d*/{total}\b", self.stderr) is not None

    def group(self) -> list[int]:
        """Live processes of the process group, the parent's and its workers' (from /proc: no psutil here)."""
        alive = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                state, _, pgrp = stat.read_text().rsplit(")", 1)[1].split()[:3]
            except (OSError, IndexError):  # ended meanwhile
                continue
            if int(pgrp) == self.proc.pid and state != "Z":
                alive.append(int(stat.parent.name))
        return alive

    def signal_and_wait(self, signum, to_group=False, within=30.0):
        """Send `signum`; the exit code once the whole process group has gone, which must take < `within` s.
        The bound only tells a hang from an end: alone this takes 0.1-3 s (printed), but late in the full
        suite SIGINT's teardown took over 5 s twice (the time is a benchmark's to hold, not a test's)."""
        t = time.monotonic()
        (os.killpg if to_group else os.kill)(self.proc.pid, signum)
        while (self.proc.poll() is None or self.group()) and time.monotonic() - t < within:
            time.sleep(0.05)
        gone = time.monotonic() - t
        assert self.proc.poll() is not None and not self.group(), \
            f"after {within} s still running: {self.group()}; {self.stderr}"
        self._reader.join(5.0)
        return self.proc.returncode, gone


@pytest.mark.parametrize("signame, to_group, code", [("SIGTERM", False, 143), ("SIGINT", True, 130),
                                                     ("SIGKILL", False, -signal.SIGKILL)])
def test_a_signal_to_eval_leaves_no_process_behind(signame, to_group, code):
    # SIGINT to the group is Ctrl-C in a terminal (the workers get it too); SIGKILL runs no handler
    # in the parent, so its workers must notice by themselves
    run = Started("eval", "--policy", "straight", "--episodes", "20", "--workers", "2")
    started = run.wait_until(lambda: run.finished_one(20))
    rc, gone = run.signal_and_wait(getattr(signal, signame), to_group)
    print(f"\neval {signame}: first episode after {started:.1f} s; exit {rc}, no process left {gone:.2f} s "
          f"after the signal")
    assert rc == code
    assert "Traceback" not in run.stderr
    if signame != "SIGKILL":
        assert re.search(rf"interrupted \({signame}: [1-9]\d* of 20 jobs had finished", run.stderr), run.stderr


@pytest.mark.slow
def test_sigterm_to_dataset_generate_keeps_complete_motions_and_a_rerun_completes(tmp_path):
    out = tmp_path / "ds"
    args = ("dataset", "generate", "--motions", "3", "--out", str(out), "--seed", "1", "--workers", "2")
    run = Started(*args)
    started = run.wait_until(lambda: out.is_dir() and any(p.name.startswith("motion_") for p in out.iterdir()))
    rc, gone = run.signal_and_wait(signal.SIGTERM)
    print(f"\ndataset SIGTERM: first motion after {started:.1f} s; exit {rc}, no process left {gone:.2f} s after")
    assert rc == 143 and "Traceback" not in run.stderr
    kept = sorted(p.name for p in out.iterdir() if p.is_dir())   # beside dataset.json and episodes.jsonl
    assert kept and all(not name.startswith(".") for name in kept)  # the motions being written were removed
    assert all(len(read_motion(out / name)) == 300 for name in kept)
    t = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "lwr_control.cli", *args, "--json"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    print(f"rerun: {report['recorded']} recorded, {report['kept']} kept, in {time.monotonic() - t:.1f} s")
    assert report["kept"] == len(kept) and report["recorded"] == 3 - len(kept)
    assert [m.name for m in read_dataset(out)] == ["motion_000", "motion_001", "motion_002"]
