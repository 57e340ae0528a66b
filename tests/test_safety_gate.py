"""The gate's contract: following, limits, stops, checks, and surviving Ruckig."""

import logging
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import ruckig

import safety
from safety.checks import SLOWDOWN_S
from safety import (
    LIMITED,
    OK,
    STOPPED,
    STOPPING,
    SafetyGate,
    WorkspaceBox,
    WorkspaceCheck,
    audit_commands,
    braking_time_and_distance,
    fault,
    lwr4plus_limits,
)

LIM = lwr4plus_limits()
DT = 0.002
Q0 = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0])


def run(gate, targets, v_targets=None):
    commands = []
    for i, q in enumerate(targets):
        commands.append(gate.step(q, None if v_targets is None else v_targets[i]))
    return commands


def run_up(v):
    """Distance to reach speed v from rest: a target moving at v that far ahead is catchable."""
    return braking_time_and_distance(v, np.zeros_like(v), LIM)[1]


def assert_safe(gate, commands, q0):
    q = np.array([q0] + [c.q for c in commands])
    report = audit_commands(q, DT, gate.limits, gate.lower, gate.upper)
    assert report.ok, report


def test_safety_imports_from_this_project_and_nothing_of_the_robot_stack():
    assert Path(safety.__file__).resolve().parent == Path(__file__).resolve().parents[1] / "safety"
    code = (
        "import sys, safety, safety.stop_hook; "
        "bad = [m for m in ('lwr_control', 'dmp', 'perception', 'torch') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    root = Path(__file__).resolve().parents[1]
    result = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_follows_a_reachable_target_as_fast_as_ruckig():
    goal = Q0 + np.array([0.8, -0.4, 0.6, 0.5, -1.0, 0.3, 1.2])
    inp = ruckig.InputParameter(7)
    inp.current_position, inp.target_position = Q0, goal
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = LIM.v_max, LIM.a_max, LIM.j_max
    trajectory = ruckig.Trajectory(7)
    ruckig.Ruckig(7).calculate(inp, trajectory)
    gate = SafetyGate(LIM, DT, Q0, max_target_step=None)
    commands = run(gate, [goal] * int(trajectory.duration / DT + 50))
    assert all(c.status == OK for c in commands)
    arrived = next(i for i, c in enumerate(commands) if np.max(np.abs(c.q - goal)) < 1e-12)
    assert arrived + 1 == pytest.approx(trajectory.duration / DT, abs=1.0)
    assert_safe(gate, commands, Q0)


def test_tracks_a_moving_target_closer_with_its_velocity():
    t = np.arange(1500) * DT
    targets = Q0 + 0.3 * np.sin(2.0 * t)[:, None] * np.ones(7)
    v_targets = 0.6 * np.cos(2.0 * t)[:, None] * np.ones(7)
    errors = []
    for v in (v_targets, None):
        gate = SafetyGate(LIM, DT, targets[0])
        commands = run(gate, targets, v)
        assert {c.status for c in commands} == {OK}
        assert_safe(gate, commands, targets[0])
        errors.append(np.max(np.abs(np.array([c.q for c in commands[500:]]) - targets[500:])))
    # Ruckig aims at the target's position and velocity with zero
    # acceleration, so a curving target keeps a small lag
    assert errors[0] < 0.02 and errors[0] < 0.2 * errors[1], errors


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_brakes_before_a_limit_when_the_target_races_past_it(side):
    gate = SafetyGate(LIM, DT, np.zeros(7), max_target_step=None)
    bound = gate.upper if side > 0 else gate.lower
    # a target sweeping past the limit at full speed, with its velocity
    targets = [side * np.minimum(LIM.v_max * (k * DT), 10.0) for k in range(1500)]
    commands = run(gate, targets, [side * LIM.v_max] * 1500)
    assert_safe(gate, commands, np.zeros(7))
    assert any("position_limit" in c.reasons or "target_clipped" in c.reasons for c in commands)
    np.testing.assert_allclose(commands[-1].q, bound, atol=1e-6)
    assert not np.any(commands[-1].v)


def test_brakes_when_ruckig_would_take_a_run_up_past_the_limit():
    # A target 0.05 rad above the arm, passing it at full speed upwards: the
    # time-optimal way there first backs up ~0.5 rad for a run-up, through
    # the lower limit 0.1 rad behind the arm.
    q0 = np.zeros(7)
    gate = SafetyGate(LIM, DT, q0, max_target_step=None)
    q0[0] = gate.lower[0] + 0.1
    gate = SafetyGate(LIM, DT, q0, max_target_step=None)
    target = q0 + np.r_[0.05, np.zeros(6)]
    v_target = np.r_[LIM.v_max[0], np.zeros(6)]
    commands = run(gate, [target] * 500, [v_target] * 500)
    assert any("position_limit" in c.reasons for c in commands)
    assert_safe(gate, commands, q0)
    # once the target stops, it is reached
    commands += run(gate, [target] * 300)
    np.testing.assert_allclose(commands[-1].q, target, atol=1e-9)
    assert_safe(gate, commands, q0)


def test_stop_is_latched_and_reset_is_refused_while_moving(caplog):
    gate = SafetyGate(LIM, DT, Q0, max_target_step=None)
    goal = Q0 + 1.0
    commands = run(gate, [goal] * 200)
    assert np.any(commands[-1].v)
    with caplog.at_level(logging.INFO, logger="safety"):
        gate.stop("operator")
        commands += run(gate, [goal] * 3)
        assert [c.status for c in commands[-3:]] == [STOPPING] * 3
        assert commands[-1].reasons == ("stop",)
        assert gate.latched and not gate.standstill
        assert gate.reset() is False, "reset refused while braking"
        commands += run(gate, [goal] * 400)
    assert gate.standstill and commands[-1].status == STOPPED
    held = commands[-1].q
    assert all(np.array_equal(c.q, held) for c in commands[-100:]), "holds while latched, whatever the target"
    assert gate.last_stop.reason == "operator" and gate.last_stop.check == "stop"
    assert "standstill" in caplog.text and "operator" in caplog.text
    assert gate.reset() is True
    commands += run(gate, [goal] * 300)
    assert commands[-1].status == OK and np.any(commands[-1].q != held), "follows again after reset"
    assert_safe(gate, commands, Q0)


def test_reset_without_stop_and_stop_at_rest():
    gate = SafetyGate(LIM, DT, Q0)
    assert gate.reset() is True
    gate.stop("at rest")
    assert gate.reset() is False, "a pending request is not at standstill yet"
    cmd = gate.step(Q0)
    assert cmd.status == STOPPED and gate.standstill
    assert gate.last_stop.duration == pytest.approx(DT) and gate.last_stop.max_distance == 0.0


@pytest.mark.parametrize("fraction", [0.33, 0.66, 1.0])
def test_stop_time_and_distance_match_the_prediction(fraction):
    """As ISO 10218-1 Annex B measures them: all joints at 33/66/100 % speed."""
    v = fraction * LIM.v_max
    q_start = LIM.q_min + 0.3
    gate = SafetyGate(LIM, DT, q_start, max_target_step=None)
    commands = [gate.step(q_start + run_up(v) + v * k * DT, v) for k in range(1, 351)]
    state = gate.state
    assert np.all(np.abs(state.v) >= 0.95 * v), "at the test speed"
    t_pred, d_pred = braking_time_and_distance(state.v, state.a, LIM)
    gate.stop(f"{fraction:.0%} speed")
    while not gate.standstill:
        commands.append(gate.step(q_start))
    record = gate.last_stop
    assert np.max(t_pred) <= record.duration < np.max(t_pred) + DT + 1e-12
    np.testing.assert_allclose(record.distance, d_pred, rtol=1e-9, atol=1e-12)
    assert record.t_standstill == pytest.approx(gate.time)
    assert_safe(gate, commands, q_start)


def test_non_finite_and_malformed_targets_are_faults():
    for bad in (np.full(7, np.nan), np.r_[np.inf, np.zeros(6)], np.zeros(6), "home", None, [10**400] * 7):
        gate = SafetyGate(LIM, DT, Q0)
        cmd = gate.step(bad)
        assert cmd.status == fault("finite"), bad
        assert np.all(np.isfinite(cmd.q)) and gate.latched
    gate = SafetyGate(LIM, DT, Q0)
    assert gate.step(Q0, np.full(7, np.nan)).status == fault("finite")


def test_rate_check_rejects_a_jump():
    gate = SafetyGate(LIM, DT, Q0, max_target_step=0.1)
    commands = run(gate, [Q0 + 0.001 * k for k in range(1, 100)])
    assert {c.status for c in commands} == {OK}
    jump = commands[-1].q.copy() + 0.5
    cmd = gate.step(jump)
    assert cmd.status == fault("rate") and cmd.reasons == ("rate",)
    commands += [cmd] + run(gate, [jump] * 300)
    assert gate.standstill and "rate" in gate.last_stop.reason
    assert np.all(np.abs(commands[-1].q - Q0) < 0.2), "the jump was not followed"
    assert gate.reset()
    # after a reset the next target is measured from where the arm stands
    assert gate.step(commands[-1].q + 0.05).status == OK
    assert_safe(gate, commands, Q0)


def test_watchdog_stops_on_stale_or_missing_ages():
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1})
    for k in range(100):
        assert gate.step(Q0, ages={"perception": 0.03}).status == OK
    # not reported any more: the last result ages with the gate clock
    statuses = [gate.step(Q0).status for _ in range(60)]
    trip = statuses.index(fault("watchdog"))
    assert (trip + 1) * DT == pytest.approx(0.1 - 0.03, abs=1.5 * DT)
    assert "perception" in gate.last_stop.reason
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1})
    assert gate.step(Q0, ages={"perception": 0.2}).status == fault("watchdog")
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1})
    assert gate.step(Q0, ages={"perception": math.nan}).status == fault("watchdog")
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1})
    assert gate.step(Q0, ages={"perception": 10**400}).status == fault("watchdog")   # too large for a float


def test_watchdog_holds_a_still_target_on_old_data_then_stops():
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1}, max_hold=0.5)
    q = Q0 + 0.01
    for _ in range(200):
        gate.step(q, ages={"perception": 0.03})
    ages = [0.03 + (k + 1) * DT for k in range(400)]  # no new result from here on
    statuses = [gate.step(q, np.zeros(7), ages={"perception": age}).status for age in ages]
    trip = statuses.index(fault("watchdog"))
    assert ages[trip] == pytest.approx(0.1 + 0.5, abs=1.5 * DT) and "then held still 0.500 s" in gate.last_stop.reason
    assert not any(gate.state.v)  # it stopped an arm standing still
    # a fresh result ends the hold: the target may move again
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1}, max_hold=0.5)
    for age in (0.03, 0.3, 0.4):
        assert gate.step(Q0, ages={"perception": age}).status == OK
    assert gate.step(Q0 + 0.001, ages={"perception": 0.01}).status == OK


def slowing_target(gate, speeds, age0=0.1):
    """Steps past the watchdog's limit with a target moving at `speeds` (rad/s, one a tick; a pair:
    the velocity reported and the one the position moves at); the statuses."""
    q, statuses = Q0.copy(), []
    for k, speed in enumerate(speeds):
        told, moved = speed if isinstance(speed, tuple) else (speed, speed)
        q = q + moved * DT
        statuses.append(gate.step(q, np.full(7, told), ages={"perception": age0 + (k + 1) * DT}).status)
    return statuses


def slowing(v0, ticks):
    return [v0 * (1 - k / ticks) for k in range(ticks)]


@pytest.mark.parametrize("case, speeds, trips_at", [
    ("slows to rest in the window, then holds", slowing(0.05, 45) + [0.0] * 100, None),
    ("keeps its speed", [0.05] * 60, 1),
    ("slows too little", slowing(0.05, 100), 1),
    ("speeds up", slowing(0.05, 45)[:10] + [0.05], 10),
    ("creeps on past the window", [0.0005] * 60, 50),
    ("moves again after coming to rest", [0.02, 0.01] + [0.0] * 10 + [0.01], 12),
    ("jumps, telling a small velocity", [(0.001, 5.0)], 0),
])
def test_watchdog_lets_a_target_on_old_data_only_slow_to_rest_in_its_window(case, speeds, trips_at):
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1}, max_hold=0.5)
    for _ in range(3):  # fresh, moving at 0.05 rad/s
        assert gate.step(Q0, np.full(7, 0.05), ages={"perception": 0.03}).status == OK
    statuses = slowing_target(gate, speeds)
    if trips_at is None:
        assert fault("watchdog") not in statuses, case
    else:
        slack = 1 if case.startswith("creeps") else 0  # the window's end falls on a tick: rounding
        assert abs(statuses.index(fault("watchdog")) - trips_at) <= slack, case
        while gate.last_stop is None:
            gate.step(Q0)
        assert "s old (limit 0.100 s)" in gate.last_stop.reason and "held" not in gate.last_stop.reason
    assert SLOWDOWN_S == pytest.approx(0.1)  # the window the cases are drawn for


def test_watchdog_after_a_reset_on_old_data_holds_the_arm_where_it_stands():
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1}, max_hold=1.0)
    gate.step(Q0, ages={"perception": 0.03})
    gate.stop("test")
    while not gate.standstill:
        gate.step(Q0, ages={"perception": 0.03})
    assert gate.reset()
    assert gate.step(gate.state.q, np.zeros(7), ages={"perception": 0.15}).status == OK  # stands: held
    assert gate.step(gate.state.q + 0.01, np.zeros(7), ages={"perception": 0.152}).status == fault("watchdog")


def test_watchdog_without_hold_stops_a_still_target_at_the_limit_and_the_hold_is_bounded():
    gate = SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1})
    assert gate.step(Q0, ages={"perception": 0.03}).status == OK
    assert gate.step(Q0, ages={"perception": 0.11}).status == fault("watchdog")
    with pytest.raises(ValueError, match=r"max_hold = 3.0 is outside its hard bound \[0, 2\] s"):
        SafetyGate(LIM, DT, Q0, max_age={"perception": 0.1}, max_hold=3.0)


def toy_fk(q):
    """A planar two-link arm on joints 0 and 1 (1 m links), lifted 0.5 m; z follows joint 1."""
    x = np.cos(q[0]) + np.cos(q[0] + q[1])
    y = np.sin(q[0]) + np.sin(q[0] + q[1])
    return np.array([x, y, 0.5 - 0.5 * q[1]])


def test_workspace_check_stops_inside_the_box():
    box = WorkspaceBox.above_table(x=(-3.0, 3.0), y=(-3.0, 3.0), table_z=0.2, height=1.0, contact_allowance=0.01)
    assert box.lower[2] == pytest.approx(0.19)
    q0 = np.zeros(7)
    gate = SafetyGate(LIM, DT, q0, max_target_step=None, workspace=WorkspaceCheck(toy_fk, box))
    # joint 1 up to 1.0 rad lowers the tool to z = 0 < 0.19: must stop before
    goal = np.r_[0.0, 1.0, np.zeros(5)]
    commands = run(gate, [goal] * 800)
    statuses = [c.status for c in commands]
    assert fault("workspace") in statuses and gate.standstill
    assert all(box.contains(toy_fk(c.q)) for c in commands)
    assert toy_fk(commands[-1].q)[2] < 0.19 + 0.02, "it used the room it had"
    assert_safe(gate, commands, q0)


def test_workspace_check_faults_on_a_broken_fk():
    box = WorkspaceBox(lower=[-1, -1, -1], upper=[1, 1, 1])
    gate = SafetyGate(LIM, DT, Q0, workspace=WorkspaceCheck(lambda q: np.full(3, np.nan), box))
    assert gate.step(Q0).status == fault("workspace")


class FailingRuckig(ruckig.Ruckig):
    """Works for `works` updates, then fails in the way given."""

    works = 150
    mode = "raise"

    def update(self, inp, out):
        type(self).works -= 1
        if type(self).works >= 0:
            return super().update(inp, out)
        if self.mode == "raise":
            raise ruckig.RuckigError("")
        if self.mode == "result":
            return ruckig.Result.ErrorSynchronizationCalculation
        super().update(inp, out)
        out.new_position = [math.nan] * 7
        return ruckig.Result.Working


@pytest.mark.parametrize("mode", ["raise", "result", "nan"])
def test_a_failing_ruckig_ends_in_a_safe_brake(monkeypatch, mode):
    monkeypatch.setattr(ruckig, "Ruckig", FailingRuckig)
    monkeypatch.setattr(FailingRuckig, "works", 150)
    monkeypatch.setattr(FailingRuckig, "mode", mode)
    gate = SafetyGate(LIM, DT, Q0, max_target_step=None)
    goal = Q0 + 1.0
    commands = run(gate, [goal] * 150)
    state = gate.state
    t_pred, _ = braking_time_and_distance(state.v, state.a, LIM)
    assert np.max(np.abs(state.v)) > 0.5
    commands += run(gate, [goal] * 400)
    assert all(c.reasons == ("ruckig",) and c.status == LIMITED for c in commands[150:])
    at_rest = next(i for i, c in enumerate(commands[150:]) if not np.any(c.v))
    assert (at_rest + 1) * DT == pytest.approx(np.max(t_pred), abs=DT)
    assert_safe(gate, commands, Q0)


def test_follows_the_input_on_which_time_synchronised_ruckig_raises():
    """Ruckig 0.19.4 raises on this moving target with its default time synchronisation (upstream
    issues pantor/ruckig#24, #160); the gate plans each joint on its own and follows it safely."""
    limits = safety.JointLimits(-np.full(2, 5.0), np.full(2, 5.0), [2.0] * 2, [5.0] * 2, [50.0] * 2)
    otg, inp, out = ruckig.Ruckig(2, DT), ruckig.InputParameter(2), ruckig.OutputParameter(2)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = limits.v_max, limits.a_max, limits.j_max
    raised = False
    for i in range(1000):
        inp.target_position = np.full(2, 1.0 + 0.001 * i)
        try:
            otg.update(inp, out)
        except ruckig.RuckigError:
            raised = True
            break
        out.pass_to_input(inp)
    assert raised, "the upstream error still happens with time synchronisation"
    gate = SafetyGate(limits, DT, np.zeros(2), max_target_step=None, margin=0.0)
    commands = [gate.step(np.full(2, 1.0 + 0.001 * i)) for i in range(1000)]
    assert all(c.status == OK for c in commands)
    report = audit_commands(np.array([np.zeros(2)] + [c.q for c in commands]), DT, limits, gate.lower, gate.upper)
    assert report.ok, report


def test_internal_error_is_a_controlled_stop(monkeypatch):
    gate = SafetyGate(LIM, DT, Q0)
    commands = run(gate, [Q0 + 0.001 * k for k in range(1, 50)])

    def broken(*args, **kwargs):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(gate, "_goal", broken)
    commands.append(gate.step(Q0))
    assert commands[-1].status == fault("internal") and gate.latched
    commands += run(gate, [Q0] * 400)
    assert gate.standstill
    assert_safe(gate, commands, Q0)


def test_constructor_rejects_bad_configuration():
    with pytest.raises(ValueError, match="q0 outside"):
        SafetyGate(LIM, DT, LIM.q_max)
    with pytest.raises(ValueError, match="dt"):
        SafetyGate(LIM, 0.0, Q0)
    with pytest.raises(ValueError, match="margin"):
        SafetyGate(LIM, DT, Q0, margin=10.0)
    with pytest.raises(ValueError, match="max_target_step"):
        SafetyGate(LIM, DT, Q0, max_target_step=0.0)
    with pytest.raises(ValueError, match="max_age"):
        SafetyGate(LIM, DT, Q0, max_age={"perception": -1.0})


def test_commands_are_read_only():
    gate = SafetyGate(LIM, DT, Q0)
    cmd = gate.step(Q0 + 0.01)
    with pytest.raises(ValueError):
        cmd.q[0] = 3.0
