"""The gate follows moving targets closely: the jerk tracker near the target, Ruckig further away."""
import numpy as np

from safety import SafetyGate, audit_commands, lwr4plus_limits
from safety.records import JointState
from safety.tracker import JerkTracker

LIM = lwr4plus_limits()
DT = 0.002
Q0 = np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0])


def sine(omega, n=3000, amplitude=0.3):
    t = np.arange(n) * DT
    return (Q0 + amplitude * np.sin(omega * t)[:, None] * np.ones(7),
            amplitude * omega * np.cos(omega * t)[:, None] * np.ones(7))


def test_a_smooth_moving_target_is_followed_within_a_milliradian_or_so():
    for omega in (1.0, 2.0):  # up to 0.6 rad/s and 1.2 rad/s^2, well inside the limits
        q_t, v_t = sine(omega)
        gate = SafetyGate(LIM, DT, q_t[0])
        commands = [gate.step(q, v) for q, v in zip(q_t, v_t)]
        lag = np.abs(np.array([c.q for c in commands]) - q_t)[500:].max()
        assert lag < 0.005, (omega, lag)
        assert audit_commands(np.vstack([q_t[0]] + [c.q for c in commands]), DT, LIM).ok


def test_after_a_jump_ruckig_catches_up_and_the_tracker_takes_over():
    q_t, v_t = sine(1.0)
    q_t[1500:] += 0.2
    gate = SafetyGate(LIM, DT, q_t[0], max_target_step=None)
    commands = [gate.step(q, v) for q, v in zip(q_t, v_t)]
    assert np.abs(np.array([c.q for c in commands]) - q_t)[2500:].max() < 0.005
    assert audit_commands(np.vstack([q_t[0]] + [c.q for c in commands]), DT, LIM).ok


def test_one_tracker_tick_is_an_exact_constant_jerk_step_within_the_limits():
    tracker = JerkTracker(LIM, DT)
    state = JointState(Q0.copy(), np.full(7, 0.3), np.full(7, 1.0))
    new = tracker.step(state, Q0 + 0.004, np.full(7, 0.31), np.full(7, 1.0))
    j = (new.a - state.a) / DT
    assert np.all(np.abs(j) <= LIM.j_max + 1e-9) and np.all(np.abs(new.a) <= LIM.a_max)
    assert np.allclose(new.v, state.v + state.a * DT + j * DT**2 / 2)
    assert np.allclose(new.q, state.q + state.v * DT + state.a * DT**2 / 2 + j * DT**3 / 6)


def test_a_target_at_rest_is_left_to_ruckig():
    state = JointState(Q0.copy(), np.zeros(7), np.zeros(7))
    assert not JerkTracker.captures(state, Q0 + 0.001, np.zeros(7))
    assert JerkTracker.captures(state, Q0 + 0.001, np.full(7, 0.01))
    assert not JerkTracker.captures(state, Q0 + 0.1, np.full(7, 0.01))
