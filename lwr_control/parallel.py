"""Episodes on both cores: each worker process builds one Stack and runs jobs on it."""
from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from .config import EpisodeConfig
from .episode import DEFAULT_TEACHER, DEFAULT_WEIGHTS, Stack

_STACK: Stack | None = None
_FUNC = None


def _init(config: EpisodeConfig, paths: dict, func) -> None:
    global _STACK, _FUNC
    # one core per worker: OpenMP threads (torch's) spinning beside the other worker and the
    # software renderer made some episodes 7x slower
    os.environ["OMP_NUM_THREADS"] = "1"
    _STACK, _FUNC = Stack(config, **paths), func


def _call(job):
    return _FUNC(_STACK, job)


def map_on_stacks(func, jobs: list, config: EpisodeConfig, workers: int = 2, teacher_path=DEFAULT_TEACHER,
                  progress=None, weights_path=DEFAULT_WEIGHTS) -> list:
    """[func(stack, job) for job in jobs], in job order; func must be a module-level function.

    Every job runs on a fresh episode of a stack built from the same config, so results do not
    depend on which worker ran them.
    """
    results = []
    paths = {"teacher_path": teacher_path, "weights_path": weights_path}
    if workers <= 1 or len(jobs) <= 1:
        _init(config, paths, func)
        for job in jobs:
            results.append(_call(job))
            if progress:
                progress(len(results), len(jobs))
        return results
    ctx = mp.get_context("spawn")  # a fresh interpreter: no renderer or EGL context inherited
    # an executor, not a Pool: a Pool replaces a worker that died and waits for its job for ever
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init, initargs=(config, paths, func)) as pool:
        try:
            for r in pool.map(_call, jobs):
                results.append(r)
                if progress:
                    progress(len(results), len(jobs))
        except BrokenProcessPool:
            raise WorkerDied(f"a worker process died (killed, or a crash in native code) after {len(results)} "
                             f"of {len(jobs)} jobs") from None
    return results


class WorkerDied(RuntimeError):
    """A worker process ended without returning its job's result."""
