"""Episodes on both cores: results in job order, and a worker that dies is an error, not a hang."""
import os

import pytest

from lwr_control.config import EpisodeConfig
from lwr_control.parallel import WorkerDied, map_on_stacks


def _square(stack, job):
    return job * job


def _die_on_one(stack, job):
    if job == 1:
        os._exit(3)  # as a crash in native code would end it
    return job


def test_results_come_back_in_job_order():
    assert map_on_stacks(_square, [3, 1, 2, 5], EpisodeConfig(video=False), workers=2) == [9, 1, 4, 25]


def test_a_worker_that_dies_is_an_error_not_a_hang():
    with pytest.raises(WorkerDied, match="a worker process died"):
        map_on_stacks(_die_on_one, [0, 1, 2, 3], EpisodeConfig(video=False), workers=2)
