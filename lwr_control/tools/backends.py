"""Where episodes run: `local` (worker processes on this machine, tools/parallel.py) or `ray`
(actors on a Ray instance or cluster, tools/ray_backend.py); both give (position, result) pairs as
the jobs finish, a job whose workers died as a parallel.WorkerLost."""
from __future__ import annotations

from dataclasses import dataclass

from .parallel import stream_on_stacks

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Backend:
    name: str = "local"
    address: str | None = None   # ray: the cluster's head (host:port); None starts a local instance

    def stream(self, func, jobs: list, config, workers: int, teacher_path, weights_path):
        if self.name == "ray":
            from .ray_backend import stream_on_ray

            return stream_on_ray(func, jobs, config, workers, teacher_path, weights_path, self.address)
        return stream_on_stacks(func, jobs, config, workers, teacher_path, weights_path)


LOCAL = Backend()
