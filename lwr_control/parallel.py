"""Episodes on both cores: each worker process builds one Stack and runs jobs on it."""
from __future__ import annotations

import multiprocessing as mp

from .config import EpisodeConfig
from .episode import DEFAULT_TEACHER, Stack

_STACK: Stack | None = None
_FUNC = None


def _init(config: EpisodeConfig, teacher_path, func) -> None:
    global _STACK, _FUNC
    _STACK, _FUNC = Stack(config, teacher_path=teacher_path), func


def _call(job):
    return _FUNC(_STACK, job)


def map_on_stacks(func, jobs: list, config: EpisodeConfig, workers: int = 2, teacher_path=DEFAULT_TEACHER,
                  progress=None) -> list:
    """[func(stack, job) for job in jobs], in job order; func must be a module-level function.

    Every job runs on a fresh episode of a stack built from the same config, so results do not
    depend on which worker ran them.
    """
    results = []
    if workers <= 1 or len(jobs) <= 1:
        _init(config, teacher_path, func)
        for job in jobs:
            results.append(_call(job))
            if progress:
                progress(len(results), len(jobs))
        return results
    ctx = mp.get_context("spawn")  # a fresh interpreter: no renderer or EGL context inherited
    with ctx.Pool(workers, initializer=_init, initargs=(config, teacher_path, func)) as pool:
        for r in pool.imap(_call, jobs):
            results.append(r)
            if progress:
                progress(len(results), len(jobs))
    return results
