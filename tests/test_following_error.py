"""Following-error supervision: the measured arm must follow its commands, else a stop within 0.1 s."""
import csv

import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.events import Fault
from safety import SafetyGate, WorkspaceBox, WorkspaceCheck, fault, lwr4plus_limits
from safety.checks import FollowingErrorCheck

LIM = lwr4plus_limits()
DT = 0.002
Q0 = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0])


def test_a_lag_over_the_bound_for_the_given_ticks_latches_a_following_error_stop():
    gate = SafetyGate(LIM, DT, Q0, following_error=0.05, following_ticks=5)
    lagging = Q0 + np.array([0.0, 0.06, 0, 0, 0, 0, 0])
    for _ in range(4):  # four ticks over the bound, then back: no fault, the count starts again
        assert gate.step(Q0, measured=lagging).status == "ok"
    assert gate.step(Q0, measured=Q0).status == "ok"
    for _ in range(4):
        gate.step(Q0, measured=lagging)
    cmd = gate.step(Q0, measured=lagging)
    assert cmd.status == fault("following-error")
    while not gate.standstill:
        gate.step(Q0)
    assert gate.last_stop.check == "following-error"
    assert gate.last_stop.reason.startswith("following-error: measured joints [1] lag the command by [0.06]")


def test_a_lag_under_the_bound_and_a_step_without_measurement_pass():
    gate = SafetyGate(LIM, DT, Q0, following_error=0.05)
    for _ in range(50):
        assert gate.step(Q0, measured=Q0 + 0.049).status == "ok"
        assert gate.step(Q0).status == "ok"


@pytest.mark.parametrize("measurement", [np.full(7, np.nan), np.zeros(3), "seven angles"])
def test_an_unreadable_measurement_is_a_fault(measurement):
    gate = SafetyGate(LIM, DT, Q0, following_error=0.05)
    assert gate.step(Q0, measured=measurement).status == fault("following-error")


def test_the_measured_tool_outside_the_workspace_is_a_fault():
    def fk(q):  # a toy arm: joint 1 lifts the tool
        return np.array([0.5, 0.0, q[1]])

    box = WorkspaceBox(np.array([0.0, -1.0, 0.0]), np.array([1.0, 1.0, 1.0]))
    gate = SafetyGate(LIM, DT, Q0, workspace=WorkspaceCheck(fk, box))
    assert gate.step(Q0, measured=Q0).status == "ok"
    pushed_up = Q0 + np.array([0.0, 0.6, 0, 0, 0, 0, 0])  # tool at z = 1.1: above the box
    assert gate.step(Q0, measured=pushed_up).status == fault("measured-workspace")


def test_the_gate_refuses_a_following_error_bound_that_switches_the_check_off():
    with pytest.raises(ValueError, match="following_error = 1000.0 is outside its hard bound"):
        SafetyGate(LIM, DT, Q0, following_error=1e3)
    with pytest.raises(ValueError, match="following_ticks"):
        SafetyGate(LIM, DT, Q0, following_error=0.05, following_ticks=500)
    with pytest.raises(ValueError, match="following error"):
        FollowingErrorCheck(0.05, 0)


def _lags(log_path):
    """Per tick: the time and the largest |measured - command of the tick before| over the joints."""
    with open(log_path) as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    q = np.array([[float(r[f"q{i}"]) for i in range(1, 8)] for r in rows])
    q_cmd = np.array([[float(r[f"q{i}_cmd"]) for i in range(1, 8)] for r in rows])
    return t[1:], np.abs(q[1:] - q_cmd[:-1]).max(axis=1)


def test_commands_the_arm_cannot_follow_request_a_stop_within_0_1_s(tmp_path):
    stack = Stack(SweepConfig(video=False, duration=3.0))
    try:
        summary = stack.run("teacher", "marker", stack.layout.region_point(0.5, 0.5), out_dir=tmp_path,
                            faults=[Fault("arm-blocked", 1.0)])
    finally:
        stack.close()
    bound = summary["following_error"]["bound_rad"]
    t, lag = _lags(tmp_path / "log.csv")
    t_cross = t[np.argmax(lag > bound)]
    t_stop = summary["stop"]["t_request_s"]
    print(f"\nA1 blocked at 1.0 s: lag passed {bound} rad at {t_cross:.3f} s, stop requested at {t_stop:.3f} s "
          f"({1000 * (t_stop - t_cross):.0f} ms later); stop reason: {summary['stop_reason']}")
    assert summary["stop"]["check"] == "following-error" and summary["following_error"]["stopped"]
    assert summary["stop_reason"].startswith("following-error: measured joints [0]")
    assert 1.0 < t_cross <= t_stop <= t_cross + 0.1
    assert summary["violations"] == 0


def test_nominal_tracking_stays_far_below_the_bound():
    stack = Stack(SweepConfig(video=False, duration=4.0))
    try:
        summary = stack.run("teacher", "marker", stack.layout.region_point(0.2, 0.8))
    finally:
        stack.close()
    assert summary["stop_reason"] is None
    assert summary["following_error"]["max_rad"] < summary["following_error"]["bound_rad"] / 10
