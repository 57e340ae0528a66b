"""The brake model: closed forms, self-consistency, and the LWR defaults."""

import numpy as np
import pytest

from safety import JointLimits, braking_time_and_distance, lwr4plus_limits
from safety.braking import BrakeProfile, _phases

LIM = lwr4plus_limits()
DT = 0.002


def closed_form_from_speed(v, limits):
    """Stop from constant speed v (a = 0): the profile is symmetric, so d = v T / 2."""
    a, j = limits.a_max, limits.j_max
    t = np.where(v >= a**2 / j, v / a + a / j, 2.0 * np.sqrt(v / j))
    return t, v * t / 2.0


def test_lwr4plus_defaults():
    deg = np.pi / 180.0
    np.testing.assert_allclose(LIM.v_max / deg, [110, 110, 128, 128, 204, 184, 184])
    np.testing.assert_allclose(LIM.q_max / deg, [170, 120, 170, 120, 170, 120, 170])
    np.testing.assert_allclose(LIM.q_min, -LIM.q_max)
    assert np.all((LIM.a_max > 2.0) & (LIM.a_max < 10.0))
    assert np.all((LIM.j_max > 10.0) & (LIM.j_max < 100.0))


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("q_max", [-1.0, 1.0], "q_min must be below q_max"),
        ("v_max", [1.0, 0.0], "v_max"),
        ("j_max", [1.0, np.nan], "finite"),
        ("a_max", [1.0], "expected 2 values"),
    ],
)
def test_joint_limits_validation(field, value, message):
    kwargs = dict(q_min=[-1.0, -1.0], q_max=[1.0, 1.0], v_max=[1.0, 1.0], a_max=[1.0, 1.0], j_max=[1.0, 1.0])
    kwargs[field] = value
    with pytest.raises(ValueError, match=message):
        JointLimits(**kwargs)


@pytest.mark.parametrize("fraction", [0.33, 0.66, 1.0])
def test_braking_time_and_distance_at_iso_speeds(fraction):
    v = fraction * LIM.v_max
    t, d = braking_time_and_distance(v, np.zeros(7), LIM)
    t_ref, d_ref = closed_form_from_speed(v, LIM)
    np.testing.assert_allclose(t, t_ref, rtol=1e-12)
    np.testing.assert_allclose(d, d_ref, rtol=1e-12)
    # symmetric in the direction of motion
    t_neg, d_neg = braking_time_and_distance(-v, np.zeros(7), LIM)
    np.testing.assert_allclose(t_neg, t, rtol=1e-12)
    np.testing.assert_allclose(d_neg, d, rtol=1e-12)


def test_full_speed_stop_of_the_defaults():
    t, d = braking_time_and_distance(LIM.v_max, np.zeros(7), LIM)
    np.testing.assert_allclose(t, 0.5)
    np.testing.assert_allclose(d, LIM.v_max * 0.25)


def random_states(rng, count):
    """Jerk-limited states: |a| <= a_max and v + a|a|/(2j) within v_max."""
    a = rng.uniform(-1.0, 1.0, (count, 7)) * LIM.a_max
    head = a * np.abs(a) / (2.0 * LIM.j_max)
    v = rng.uniform(-1.0, 1.0, (count, 7)) * (LIM.v_max - np.abs(head)) - head * (rng.random((count, 7)) < 0.5)
    return v, a


def test_brake_is_its_own_continuation_and_ends_at_rest():
    rng = np.random.default_rng(7)
    for v, a in zip(*random_states(rng, 200)):
        q = rng.uniform(-1.0, 1.0, 7)
        profile = BrakeProfile.from_state(q, v, a, LIM)
        lowest, highest = map(np.array, profile.extent())
        state = (q, v, a)
        path = [q]
        for _ in range(int(np.max(profile.time) / DT) + 2):
            state = BrakeProfile.from_state(*state, LIM).at(DT)
            path.append(np.array(state[0]))
        path = np.array(path)
        np.testing.assert_allclose(path[-1], profile.q_stop, atol=1e-9)
        assert not np.any(state[1]) and not np.any(state[2]), "exactly at rest"
        assert np.all(path >= lowest - 1e-9) and np.all(path <= highest + 1e-9)
        travelled = np.sum(np.abs(np.diff(path, axis=0)), axis=0)
        assert np.all(travelled <= profile.distance + 1e-9)
        assert np.all(travelled >= profile.distance - 2 * np.max(np.abs(v)) * DT)


def test_brake_respects_velocity_acceleration_and_jerk():
    rng = np.random.default_rng(11)
    for v, a in zip(*random_states(rng, 200)):
        profile = BrakeProfile.from_state(np.zeros(7), v, a, LIM)
        times = np.linspace(0.0, np.max(profile.time) + 0.01, 400)
        samples = np.array([np.array(profile.at(t)) for t in times])  # (T, 3, n)
        assert np.all(np.abs(samples[:, 1]) <= LIM.v_max * (1 + 1e-9))
        assert np.all(np.abs(samples[:, 2]) <= LIM.a_max * (1 + 1e-9))
        signs, t1, t2, t3 = np.array([_phases(*args) for args in zip(v, a, LIM.a_max, LIM.j_max)]).T
        assert np.all(np.array([t1, t2, t3]) >= 0.0)


def test_turn_point_bounds_a_reversing_brake():
    # moving down while accelerating up hard: the joint turns, then rests above
    v, a = -0.05, LIM.a_max[0]
    profile = BrakeProfile.from_state([0.0] * 7, [v] * 7, [a] * 7, LIM)
    lowest, highest = profile.extent()
    assert lowest[0] < 0.0 < highest[0] == profile.q_stop[0]


def test_the_cheap_reach_bound_covers_the_exact_brake():
    from safety.braking import reach_bound, stop_interval

    rng = np.random.default_rng(5)
    for _ in range(20000):
        a_max, j_max = rng.uniform(1.0, 10.0), rng.uniform(10.0, 100.0)
        a = rng.uniform(-a_max, a_max)
        # states a jerk-limited motion can be in: v + a|a|/(2 j) within the velocity limit
        v_max = rng.uniform(0.5, 3.0)
        v = rng.uniform(-v_max, v_max) - a * abs(a) / (2 * j_max)
        lo, hi = stop_interval(0.0, v, a, a_max, j_max)
        assert max(-lo, hi) <= reach_bound(v, a, a_max, j_max) + 1e-12
