"""Episodes on both cores: each worker process builds one Stack and runs jobs on it.

Stopping: SIGINT or SIGTERM to the parent cancels the jobs not started and ends the running ones
(SIGTERM, then SIGKILL after a grace period) rather than waiting for them, then raises Interrupted.
A worker's SIGTERM unwinds its job, so the job's own cleanup runs (a MotionWriter removes its
temporary folder). Workers ignore SIGINT, inherited from the parent that ignores it while starting
them, so Ctrl-C (SIGINT to the whole process group) is handled by the parent alone, with no
traceback per worker. A worker whose parent dies, even by SIGKILL, gets SIGTERM.

stream_on_stacks gives the results as they come and survives a worker's death: each worker is a
pool of one process that holds one job at a time, so a dead worker names the one job it lost; that
job runs once more on a fresh worker, and if that worker dies too its result is a WorkerLost.
"""
from __future__ import annotations

import ctypes
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass

from ..config import SweepConfig
from ..episode import DEFAULT_TEACHER, DEFAULT_WEIGHTS, Stack

_STACK: Stack | None = None
_FUNC = None
_IN_JOB = False   # a worker runs a job now (its SIGTERM unwinds the job; otherwise it just ends)
_PR_SET_PDEATHSIG = 1   # linux/prctl.h
STOP_GRACE_S = 2.0      # a worker's SIGTERM unwinds within one control tick; SIGKILL after this
ORPHAN_GRACE_S = 5.0    # an orphaned worker's SIGTERM cleanup, before it exits regardless
POLL_S = 0.1            # how often the pools' loop looks for a stop signal it has noted


def _init(config: SweepConfig, paths: dict, func) -> None:
    global _STACK, _FUNC
    # one core per worker: OpenMP threads (torch's) spinning beside the other worker and the
    # software renderer made some episodes 7x slower
    os.environ["OMP_NUM_THREADS"] = "1"
    _STACK, _FUNC = Stack(config, **paths), func


def _close_stack() -> None:
    """The stack of an in-process run: its worlds' renderers are freed, not left to the interpreter."""
    global _STACK
    if _STACK is not None:
        _STACK.close()
        _STACK = None


def _init_worker(parent_pid: int, config: SweepConfig, paths: dict, func) -> None:
    _die_with_parent(parent_pid)
    _init(config, paths, func)
    # only now: a SIGTERM while the stack is built ends the worker by the default action, silently
    # (the executor logs a traceback for any exception raised in the initializer)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)


def _die_with_parent(parent_pid: int) -> None:
    """SIGTERM this process when its parent ends, however it ends; end it for good if that has not
    within ORPHAN_GRACE_S (_watch_parent)."""
    prctl = getattr(ctypes.CDLL(None, use_errno=True), "prctl", None) if sys.platform == "linux" else None
    if prctl is not None and prctl(_PR_SET_PDEATHSIG, signal.SIGTERM) == 0 and os.getppid() != parent_pid:
        os.kill(os.getpid(), signal.SIGTERM)   # it died before prctl took effect
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    """An orphan is adopted by another process, so its parent pid changes: SIGTERM (which prctl may
    have sent already; the job cleans up), then the exit itself. Once, in a full test run, two
    orphans outlived their SIGKILLed parent by 30 s; this thread runs whatever the main one waits on."""
    while os.getppid() == parent_pid:
        time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(ORPHAN_GRACE_S)
    os._exit(128 + signal.SIGTERM)


def _exit_on_sigterm(signum, frame):
    if not _IN_JOB:   # idle, or on the way out after the pool's shutdown: nothing to clean up, and an
        os._exit(128 + signum)   # exception raised now could land in an exit finalizer, with a traceback
    # once: the executor terminates every worker again when it sees the first one gone, and a
    # second SystemExit would cut the job's cleanup short
    signal.signal(signum, signal.SIG_IGN)
    # the job is abandoned and its output removed: a stage the exit interrupts may fail on the way out
    # (seen: inside a compiled kernel's call, which the gate then reports as an internal error), and
    # that is not news to print
    logging.disable(logging.CRITICAL)
    raise SystemExit(128 + signum)


def _call(job):
    global _IN_JOB
    _IN_JOB = True
    try:
        return _FUNC(_STACK, job)
    except SystemExit as exc:  # SIGTERM (_exit_on_sigterm): the job has cleaned up; end, do not take the next job
        os._exit(exc.code)
    finally:
        _IN_JOB = False


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped map_on_stacks (the CLI exits 128 + signum); the message says how
    many jobs had finished."""

    def __init__(self, signum: int, message: str = ""):
        super().__init__(message or signal.Signals(signum).name)
        self.signum = signum


def _raise_interrupted(signum, frame):  # SIGTERM as Ctrl-C: the same stop, not an orphaned pool
    raise Interrupted(signum)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the jobs not started and end the running workers now, not when their jobs finish."""
    processes = list(pool._processes.values())  # no public list before Python 3.14's terminate_workers()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    deadline = time.monotonic() + STOP_GRACE_S
    for p in processes:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()
    pool.shutdown(wait=True)


def map_on_stacks(func, jobs: list, config: SweepConfig, workers: int = 2, teacher_path=DEFAULT_TEACHER,
                  progress=None, weights_path=DEFAULT_WEIGHTS) -> list:
    """[func(stack, job) for job in jobs], in job order; func must be a module-level function.

    Every job runs on a fresh episode of a stack built from the same config, so results do not
    depend on which worker ran them. SIGINT or SIGTERM raises Interrupted once the workers are gone.
    """
    results = []
    paths = {"teacher_path": teacher_path, "weights_path": weights_path}
    with _handling(_raise_interrupted, signal.SIGTERM):
        if workers <= 1 or len(jobs) <= 1:
            try:
                _init(config, paths, func)
                for job in jobs:
                    results.append(func(_STACK, job))
                    if progress:
                        progress(len(results), len(jobs))
            except KeyboardInterrupt as exc:
                raise _interrupted(exc, len(results), len(jobs)) from None
            finally:
                _close_stack()
            return results
        ctx = mp.get_context("spawn")  # a fresh interpreter: no renderer or EGL context inherited
        # an executor, not a Pool: a Pool replaces a worker that died and waits for its job for ever
        pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                   initargs=(os.getpid(), config, paths, func))
        futures = []
        try:
            with _ignoring(signal.SIGINT):
                futures = [pool.submit(_call, job) for job in jobs]
            for future in futures:
                results.append(future.result())
                if progress:
                    progress(len(results), len(jobs))
        except BaseException as exc:
            finished = sum(f.done() and not f.cancelled() and f.exception() is None for f in futures)
            with _ignoring(signal.SIGINT, signal.SIGTERM):  # a second Ctrl-C must not cut the stop short
                _stop(pool)
            if isinstance(exc, BrokenProcessPool):
                raise WorkerDied(f"a worker process died (killed, or a crash in native code) after {finished} "
                                 f"of {len(jobs)} jobs") from None
            if isinstance(exc, KeyboardInterrupt):
                raise _interrupted(exc, finished, len(jobs)) from None
            raise
        pool.shutdown()
    return results


def _ignoring(*signums: int):
    """Ignore the signals meanwhile; processes started meanwhile ignore them for good (across exec)."""
    return _handling(signal.SIG_IGN, *signums)


@contextmanager
def _handling(handler, *signums: int):
    """`handler` for the signals meanwhile, in the main thread (the only one that may set them)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in signums}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def _interrupted(exc: KeyboardInterrupt, finished: int, total: int) -> Interrupted:
    signum = getattr(exc, "signum", signal.SIGINT)
    return Interrupted(signum, f"{signal.Signals(signum).name}: {finished} of {total} jobs had finished; "
                               f"the others were cancelled")


class WorkerDied(RuntimeError):
    """A worker process ended without returning its job's result."""


RETRIES = 1   # a job whose worker died runs once more, on a fresh worker


@dataclass(frozen=True)
class WorkerLost:
    """The result of a job whose worker died on it RETRIES + 1 times."""
    message: str


def stream_on_stacks(func, jobs: list, config: SweepConfig, workers: int = 2, teacher_path=DEFAULT_TEACHER,
                     weights_path=DEFAULT_WEIGHTS) -> Iterator[tuple[int, object]]:
    """(position in `jobs`, func(stack, job)) for every job, in the order they finish; a job whose
    workers died is given as a WorkerLost and the others go on. One worker runs the jobs in this
    process (where a death is the caller's). SIGINT or SIGTERM raises Interrupted, as map_on_stacks."""
    paths = {"teacher_path": teacher_path, "weights_path": weights_path}
    with _handling(_raise_interrupted, signal.SIGTERM):
        if workers <= 1 or len(jobs) <= 1:
            yield from _stream_in_process(func, jobs, config, paths)
        else:
            yield from _stream_on_pools(func, jobs, config, paths, min(workers, len(jobs)))


class _StopNoted:
    """While entered, SIGINT and SIGTERM only note themselves; `check` raises the first as Interrupted.
    The stop then comes where the stream counts its finished jobs, not at whatever the process runs
    when the signal lands (in the caller's code it would leave the stream without that count; in a
    finalizer run by the garbage collector Python would swallow it and the run go on)."""

    def __init__(self):
        self.held: list[int] = []
        self._handling = _handling(lambda signum, frame: self.held.append(signum), signal.SIGINT, signal.SIGTERM)

    def __enter__(self):
        self._handling.__enter__()
        return self

    def __exit__(self, *exc):
        return self._handling.__exit__(*exc)

    def check(self) -> None:
        if self.held:
            raise Interrupted(self.held[0])


def _handed_over(item):
    """Yield `item` with a stop that comes while the caller handles it noted, raised at the caller's next request."""
    with _StopNoted() as stop:
        yield item
    stop.check()


def _stream_in_process(func, jobs: list, config: SweepConfig, paths: dict):
    finished = 0
    try:
        _init(config, paths, func)
        for position, job in enumerate(jobs):
            result = func(_STACK, job)
            finished += 1
            yield from _handed_over((position, result))
    except KeyboardInterrupt as exc:
        raise _interrupted(exc, finished, len(jobs)) from None
    finally:
        _close_stack()


class _Pools:
    """One-process pools running `jobs`: each takes the next waiting job when its last one ends; a job
    whose worker died goes to a fresh pool, RETRIES times, then comes back as a WorkerLost."""

    def __init__(self, func, jobs: list, config: SweepConfig, paths: dict):
        self.ctx = mp.get_context("spawn")  # a fresh interpreter: no renderer or EGL context inherited
        self.jobs, self.initargs = jobs, (os.getpid(), config, paths, func)
        self.waiting = list(range(len(jobs)))[::-1]   # positions, the next one last
        self.deaths, self.running, self.started = {}, {}, set()   # started: the pools whose worker runs

    def fresh(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(1, mp_context=self.ctx, initializer=_init_worker, initargs=self.initargs)

    def submit(self, pool: ProcessPoolExecutor) -> None:
        if not self.waiting:
            pool.shutdown()
            return
        position = self.waiting.pop()
        try:
            if pool in self.started:  # no process starts: a Ctrl-C now must reach this process, not be ignored
                future = pool.submit(_call, self.jobs[position])
            else:
                with _ignoring(signal.SIGINT):   # the worker starts here, and ignores SIGINT for good
                    future = pool.submit(_call, self.jobs[position])
                self.started.add(pool)
        except BrokenProcessPool:   # its worker died between two jobs: the job goes to a fresh one
            pool.shutdown()
            self.waiting.append(position)
            self.submit(self.fresh())
            return
        self.running[future] = (pool, position)

    def outcome(self, future):
        """(position, result) of a finished future, the next job given to its pool; None where its
        worker died and the job went to a fresh one to run again."""
        pool, position = self.running.pop(future)
        if not isinstance(future.exception(), BrokenProcessPool):
            self.submit(pool)
            return position, future.result()
        pool.shutdown()
        pool, self.deaths[position] = self.fresh(), self.deaths.get(position, 0) + 1
        retry = self.deaths[position] <= RETRIES
        if retry:
            self.waiting.append(position)
        self.submit(pool)
        return None if retry else (position, WorkerLost(f"its worker died {self.deaths[position]} times (killed, "
                                                        f"or a crash in native code)"))


def _stream_on_pools(func, jobs: list, config: SweepConfig, paths: dict, workers: int):
    """The jobs on `workers` pools of one process each (_Pools). A stop signal is noted (_StopNoted)
    for the whole run and checked at least every POLL_S."""
    pools, finished = _Pools(func, jobs, config, paths), 0
    try:
        with _StopNoted() as stop:
            for _ in range(workers):
                pools.submit(pools.fresh())
            while pools.running:
                done = wait(pools.running, timeout=POLL_S, return_when=FIRST_COMPLETED)[0]
                stop.check()
                for item in filter(None, map(pools.outcome, done)):
                    finished += 1
                    yield item   # the caller's handling of it runs with the stop noted, too
                    stop.check()
    except BaseException as exc:
        with _ignoring(signal.SIGINT, signal.SIGTERM):  # a second Ctrl-C must not cut the stop short
            for pool, _ in set(pools.running.values()):
                _stop(pool)
        if isinstance(exc, KeyboardInterrupt):
            raise _interrupted(exc, finished, len(jobs)) from None
        raise
