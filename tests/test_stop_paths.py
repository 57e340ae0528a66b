"""Every way an episode can go wrong ends in a controlled stop, never in an episode left in motion."""
import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.events import Disturbance
from safety import SafetyGate, lwr4plus_limits


@pytest.fixture(scope="module")
def stack():
    s = Stack(SweepConfig(video=False, duration=1.5))
    yield s
    s.close()


def test_a_press_before_the_episode_stops_it_at_its_first_tick(stack):
    stack.stop("pressed while the policy loaded")
    summary = stack.run("straight", "marker", stack.layout.region_point(0.5, 0.5))
    assert summary["stop_reason"] == "pressed while the policy loaded"
    assert summary["stop"]["t_request_s"] == 0.0 and summary["violations"] == 0
    assert stack.run("straight", "marker", stack.layout.region_point(0.5, 0.5))["stop_reason"] is None


def test_a_failing_hook_stops_the_arm_under_control(stack):
    # a push that would carry the trash off the table raises inside the pushes' hook
    summary = stack.run("teacher", "marker", stack.layout.region_point(0.5, 0.5),
                        disturbances=[Disturbance(0.5, 3.0, 0.0)])
    assert summary["stop_reason"].startswith("Pushes failed: trash position"), summary["stop_reason"]
    assert 0.5 <= summary["stop"]["t_request_s"] <= 0.51 and summary["violations"] == 0
    assert summary["sim_time_s"] < 1.5  # it ended at standstill


def test_a_perception_age_from_the_future_counts_as_stale():
    q0 = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0])
    gate = SafetyGate(lwr4plus_limits(), 0.002, q0, max_age={"perception": 0.2})
    gate.step(q0, ages={"perception": -1e6})
    assert gate.latched  # the watchdog latched its stop at once
