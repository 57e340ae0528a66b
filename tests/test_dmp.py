"""The movement primitive: reproduction, the analytic case, goals, angles, time scaling, inputs."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmp import DMP, PhaseStop, interpolate_forcing, wrap
from dmp.discretisation import expm

DT = 0.002  # the 500 Hz control rate


def sweep_demo(duration=10.0, dt=DT):
    """A smooth 3-D demo (x, y in m, yaw in rad) starting and ending at rest; yaw crosses pi."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    u = t / duration
    u = 10 * u**3 - 15 * u**4 + 6 * u**5  # minimum jerk: at rest at both ends
    X = np.column_stack([
        0.5 + 0.3 * u + 0.08 * np.sin(2 * np.pi * t / duration) * np.sin(np.pi * u),
        -0.2 + 0.4 * u + 0.05 * np.sin(3 * np.pi * u),
        2.8 + 0.7 * u + 0.2 * np.sin(2 * np.pi * u),
    ])
    X[:, 2] = wrap(X[:, 2])  # as a sensor would report it: jumps from pi to -pi
    return t, X


def sweep_dmp(**overrides):
    params = dict(K=100.0, tau=10.0, alpha=4.0, angular=[False, False, True])
    params.update(overrides)
    return DMP(3, **params)


def test_fit_demo_then_rollout_reproduces_the_demo_below_a_millimetre():
    t, X = sweep_demo()
    d = sweep_dmp()
    s, F = d.fit_demo(t, X)
    d.reset(X[0], X[-1])
    Y = d.rollout(interpolate_forcing(s, F), DT, t.size - 1)
    error = Y - X
    error[:, 2] = wrap(error[:, 2])
    assert np.abs(error).max() < 1e-3
    assert d.t == (t.size - 1) * DT
    assert d.s == pytest.approx(s[-1], rel=1e-9)


def test_fit_demo_phase_and_forcing_at_rest():
    t, X = sweep_demo()
    rest = np.arange(1, 501) * DT  # one more second, resting at the goal
    t = np.concatenate([t, t[-1] + rest])
    X = np.concatenate([X, np.repeat(X[-1:], rest.size, axis=0)])
    d = sweep_dmp(tau=11.0)
    s, F = d.fit_demo(t, X)
    np.testing.assert_allclose(s, np.exp(-4.0 * t / 11.0))
    # At rest at the goal, F cancels the -K (g - x0) s term: F = g - x0 (shortest arc for yaw).
    g_minus_x0 = X[-1] - X[0]
    g_minus_x0[2] = wrap(g_minus_x0[2])
    np.testing.assert_allclose(F[-400:-5], np.broadcast_to(g_minus_x0, (395, 3)), atol=1e-6)


@pytest.mark.parametrize("F", [0.0, 0.3])
def test_constant_forcing_matches_the_analytic_solution(F):
    # e = x - g obeys e'' + 2 w e' + w^2 e = -w^2 (d - F) exp(-b t), w = sqrt(K)/tau, b = alpha/tau,
    # d = g - x0, e(0) = -d, e'(0) = 0 (critically damped).
    K, tau, alpha, x0, g = 100.0, 2.0, 4.0, 0.2, 0.7
    w, b, delta = math.sqrt(K) / tau, alpha / tau, g - x0
    c = -w**2 * (delta - F) / (w - b) ** 2
    a = -delta - c
    bb = w * a + b * c
    n = 3000
    t = np.arange(n + 1) * DT
    exact = g + (a + bb * t) * np.exp(-w * t) + c * np.exp(-b * t)

    d = DMP(1, K=K, tau=tau, alpha=alpha)
    d.reset([x0], [g])
    X = d.rollout(lambda s: np.array([F]), DT, n)
    np.testing.assert_allclose(X[:, 0], exact, atol=1e-10)


def test_zero_forcing_converges_to_the_goal_without_overshoot():
    d = DMP(2, K=150.0, tau=1.0)
    x0, g = np.array([0.0, 0.5]), np.array([0.4, -0.3])
    d.reset(x0, g)
    X = d.rollout(lambda s: np.zeros(2), DT, 5000)
    progress = (X - x0) / (g - x0)  # 0 at the start, 1 at the goal, per dimension
    assert progress.max() <= 1.0 + 1e-12
    assert np.all(np.diff(progress, axis=0) >= -1e-12)  # monotone: no overshoot, no oscillation
    np.testing.assert_allclose(X[-1], g, atol=1e-6)
    np.testing.assert_allclose(d.xd, 0.0, atol=1e-5)


def test_default_damping_is_critical():
    assert DMP(1, K=64.0).D == pytest.approx(16.0)


def test_doubling_tau_gives_the_same_path_at_half_speed():
    def F_of_s(s):
        return np.array([0.3 * np.sin(3 * s), -0.2 * s * (1 - s)])

    fast, slow = DMP(2, K=100.0, tau=1.0), DMP(2, K=100.0, tau=2.0)
    for d in (fast, slow):
        d.reset([0.0, 0.1], [0.5, -0.2])
    X_fast = fast.rollout(F_of_s, DT, 1000)
    X_slow = slow.rollout(F_of_s, DT, 2000)
    np.testing.assert_allclose(X_slow[::2], X_fast, atol=1e-5)
    np.testing.assert_allclose(slow.xd, 0.5 * fast.xd, atol=1e-5)
    assert slow.s == pytest.approx(fast.s)


def test_goal_moved_mid_motion_gives_a_smooth_path_to_the_new_goal():
    d = DMP(2, K=100.0, tau=2.0)
    d.reset([0.0, 0.0], [0.5, 0.2])
    F_of_s = lambda s: np.array([0.1, -0.1]) * s * (1 - s)  # noqa: E731
    path, velocity = [d.x], [d.xd]
    for k in range(4000):
        if k == 1000:
            d.goal = [0.3, 0.4]
        path.append(d.step(F_of_s(d.mid_tick_phase(DT)), DT))
        velocity.append(d.xd)
    path, velocity = np.array(path), np.array(velocity)
    step_length = np.linalg.norm(np.diff(path, axis=0), axis=1)
    # No jump at the change: the tick after it moves as far as its neighbours.
    assert step_length[1000] < 1.05 * step_length[999] + 1e-9
    assert np.abs(velocity).max() < 0.5  # m/s, for a 0.5 m move with tau = 2 s
    # The goal jump steps the acceleration by K dg (1 - s) / tau^2 = 4.3 m/s^2: bounded, and
    # the velocity stays continuous.
    assert np.abs(np.diff(velocity, axis=0)).max() < 5.0 * DT
    np.testing.assert_allclose(path[-1], [0.3, 0.4], atol=1e-3)


def test_yaw_takes_the_short_arc_through_pi_without_a_jump():
    d = DMP(1, K=100.0, tau=1.0, angular=[True])
    d.reset([3.0], [-3.0])  # 0.28 rad apart through pi, 6 rad the other way
    X = d.rollout(lambda s: np.zeros(1), DT, 3000)[:, 0]
    assert np.abs(np.diff(X)).max() < 0.01  # continuous: no 2 pi jump
    assert X.min() >= 3.0 - 1e-9  # never turns the long way
    assert wrap(X[-1] - (-3.0)) == pytest.approx(0.0, abs=1e-6)
    assert X[-1] == pytest.approx(2 * math.pi - 3.0, abs=1e-6)


def test_linear_dimension_does_not_wrap():
    d = DMP(1, K=100.0, tau=1.0)
    d.reset([3.0], [-3.0])
    d.rollout(lambda s: np.zeros(1), DT, 5000)
    assert d.x[0] == pytest.approx(-3.0, abs=1e-6)


def test_ticks_are_counted_so_n_steps_end_at_n_dt():
    d = DMP(1)
    d.reset([0.0], [1.0])
    for _ in range(5000):
        d.step([0.0], DT)
    assert d.t == 5000 * DT
    for _ in range(7):
        d.step([0.0], 0.001)
    assert d.t == 5000 * DT + 7 * 0.001
    assert d.s == pytest.approx(math.exp(-4.0 * d.t), rel=1e-12)


def test_fit_demo_stays_finite_where_the_phase_is_tiny():
    t, X = sweep_demo()
    d = sweep_dmp(alpha=20.0)  # s ends at exp(-20), far below s_floor
    s, F = d.fit_demo(t, X)
    assert np.all(np.isfinite(F))
    assert np.abs(s[:, None] * F).max() < 1.0  # the forcing contribution s K F stays bounded
    d.reset(X[0], X[-1])
    Y = d.rollout(interpolate_forcing(s, F), DT, t.size - 1 + 1500)
    error = Y[: t.size] - X
    error[:, 2] = wrap(error[:, 2])
    above_floor = s > d.s_floor
    assert np.abs(error[above_floor]).max() < 1e-3  # exact while s > s_floor
    assert np.abs(error[~above_floor]).max() > 1e-3  # faded below it
    np.testing.assert_allclose(wrap(Y[-1] - X[-1]), 0.0, atol=1e-3)  # and still ends at the goal


def test_interpolate_forcing_reads_an_unsorted_table_and_holds_the_ends():
    F_of_s = interpolate_forcing([1.0, 0.5, 0.1], [[1.0, 0.0], [2.0, 1.0], [4.0, 2.0]])
    np.testing.assert_allclose(F_of_s(0.75), [1.5, 0.5])
    np.testing.assert_allclose(F_of_s(0.01), [4.0, 2.0])
    np.testing.assert_allclose(F_of_s(1.0), [1.0, 0.0])


def test_expm_matches_a_rotation_and_survives_a_large_norm():
    theta = 40.0
    R = expm(np.array([[0.0, -theta], [theta, 0.0]]))
    c, s = np.cos(theta), np.sin(theta)
    np.testing.assert_allclose(R, [[c, -s], [s, c]], atol=1e-10)
    np.testing.assert_allclose(expm(np.diag([-3.0, 0.5])), np.diag(np.exp([-3.0, 0.5])), rtol=1e-13)


def test_wrap_range_is_half_open_at_minus_pi():
    np.testing.assert_allclose(wrap([math.pi, -math.pi, 3 * math.pi, 0.1 - 2 * math.pi]),
                               [math.pi, math.pi, math.pi, 0.1])


# -- inputs --------------------------------------------------------------------

@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(K=0.0), "K"),
        (dict(K=-5.0), "K"),
        (dict(K=float("nan")), "K"),
        (dict(tau=0.0), "tau"),
        (dict(tau=-1.0), "tau"),
        (dict(tau=float("inf")), "tau"),
        (dict(alpha=0.0), "alpha"),
        (dict(D=-1.0), "D"),
        (dict(s_floor=1.5), "s_floor"),
        (dict(angular=[True]), "angular"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DMP(3, **kwargs)


@pytest.mark.parametrize("n_dims", [0, -1, 2.5, True])
def test_bad_n_dims_raises(n_dims):
    with pytest.raises(ValueError, match="n_dims"):
        DMP(n_dims)


def test_bad_state_inputs_raise_value_error_naming_them():
    d = DMP(3)
    with pytest.raises(ValueError, match="x0"):
        d.reset([0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="g"):
        d.reset([0.0, 0.0, 0.0], [1.0, np.nan, 1.0])
    d.reset(np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="g"):
        d.goal = np.ones(4)
    with pytest.raises(ValueError, match="F"):
        d.step(np.zeros(2), DT)
    with pytest.raises(ValueError, match="F"):
        d.step(np.array([0.0, np.inf, 0.0]), DT)
    with pytest.raises(ValueError, match="F"):
        d.step(np.zeros((3, 1)), DT)
    with pytest.raises(ValueError, match="dt"):
        d.step(np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="dt"):
        d.step(np.zeros(3), float("nan"))
    with pytest.raises(ValueError, match="n_steps"):
        d.rollout(lambda s: np.zeros(3), DT, -1)
    with pytest.raises(ValueError, match="F"):
        d.rollout(lambda s: np.zeros(2), DT, 3)
    np.testing.assert_array_equal(d.x, np.zeros(3))  # a refused tick changes nothing


def test_bad_demonstrations_raise_value_error_naming_them():
    d = DMP(3)
    t = np.linspace(0.0, 1.0, 50)
    with pytest.raises(ValueError, match="X"):
        d.fit_demo(t, np.zeros((50, 2)))
    with pytest.raises(ValueError, match="X"):
        d.fit_demo(t, np.full((50, 3), np.nan))
    with pytest.raises(ValueError, match="t"):
        d.fit_demo(t[::-1], np.zeros((50, 3)))
    with pytest.raises(ValueError, match="t"):
        d.fit_demo(t[:2], np.zeros((2, 3)))


def test_state_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        DMP(2).step(np.zeros(2), DT)


def test_dmp_imports_none_of_the_robot_stack():
    code = (
        "import sys, dmp; "
        "bad = [m for m in ('lwr_control', 'perception', 'safety', 'torch') if m in sys.modules]; "
        "print(', '.join(bad)); sys.exit(1 if bad else 0)"
    )
    repo_root = str(Path(__file__).resolve().parents[1])
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=repo_root, check=False
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_phase_stop_halts_the_clock_smoothly_holds_the_state_and_restarts():
    stop = PhaseStop(stop=0.2, restart=0.3)
    down = np.array([stop.update(True, DT) for _ in range(120)])
    rest = int(np.argmax(down == 0.0))
    assert 0.15 <= rest * DT <= 0.2 and np.all(down[rest:] == 0.0) and np.all(np.diff(down) <= 0)
    up = np.array([stop.update(False, DT) for _ in range(200)])
    assert 0.25 <= int(np.argmax(up == 1.0)) * DT <= 0.3 and np.all(np.diff(up) >= 0)
    # a hold that ends half-way turns back without a jump in the rate: it changes by at most
    # 4 / stop^2 * dt a tick, but on the ticks that land on 0 or 1
    stop = PhaseStop(stop=0.2, restart=0.3)
    turn = np.array([1.0] + [stop.update(True, DT) for _ in range(20)] + [stop.update(False, DT) for _ in range(300)])
    rates = np.diff(turn) / DT
    inside = (turn[1:-1] > 0.0) & (turn[1:-1] < 1.0) & (turn[2:] > 0.0) & (turn[2:] < 1.0)
    assert np.max(np.abs(np.diff(rates))[inside]) <= 4 / 0.2 ** 2 * DT + 1e-9
    assert np.min(turn) > 0.1 and turn[-1] == 1.0  # it turned before the halt
    # on the scaled clock the DMP keeps its path: two ticks at kappa 0.5 end where one at 1 does
    full, slowed = sweep_dmp(), sweep_dmp()
    for d in (full, slowed):
        d.reset([0.0, 0.0, 0.0], [1.0, 0.5, 0.2])
    for _ in range(200):
        full.step(np.full(3, 0.3), DT)
        slowed.step(np.full(3, 0.3), 0.5 * DT)
        slowed.step(np.full(3, 0.3), 0.5 * DT)
    assert np.allclose(full.x, slowed.x, atol=1e-9) and full.s == pytest.approx(slowed.s, rel=1e-12)
    with pytest.raises(ValueError, match="stop must be a positive number of seconds"):
        PhaseStop(stop=0.0, restart=0.3)
