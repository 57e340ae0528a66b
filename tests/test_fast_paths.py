"""The per-tick fast paths equal the formulas they stand in for.

The control tick's hot code is compiled, unrolled or folded (see the docstrings of
safety.braking._rest, safety.checks.position, dmp.gmr, lwr_control.ik._dls_step); each test here
computes the same quantity the plain way and holds the two equal.
"""

import math

import numpy as np
import pytest

from dmp.gmr import GaussianMixtureRegression
from lwr_control.ik import _as_se3, tool_pose
from safety import SafetyGate, lwr4plus_limits
from safety.braking import BrakeProfile, _advance, _phases, _rest, reach_bound
from safety.checks.position import PositionLimitCheck

LIM = lwr4plus_limits()


def random_states(n, seed):
    """Joint states (v, a) that a jerk-limited motion within LIM can have, plus exact zeros."""
    rng = np.random.default_rng(seed)
    a_max, j_max, v_max = LIM.a_max[0], LIM.j_max[0], LIM.v_max[0]
    states = [(0.0, 0.0), (-0.0, 0.0), (0.0, a_max), (v_max, 0.0), (-v_max, 0.0)]
    for _ in range(n):
        a = rng.uniform(-a_max, a_max)
        # v + a|a| / (2 j_max) within +-v_max: the gate's plausibility precondition
        coast = rng.uniform(-v_max, v_max) * 10.0 ** rng.uniform(-6, 0)
        states.append((coast - a * abs(a) / (2.0 * j_max), a))
    return states, a_max, j_max


def test_rest_position_is_advance_to_the_end_of_the_brake():
    states, a_max, j_max = random_states(5000, seed=0)
    saturated = 0
    for v, a in states:
        sign, t1, t2, t3 = _phases(v, a, a_max, j_max)
        saturated += t2 > 0.0
        assert _rest(0.3, v, a, sign, j_max, t1, t2, t3) == _advance(0.3, v, a, sign, j_max, t1, t2, t3, math.inf)[0]
    assert saturated > 100  # the zero-jerk phase was exercised


def test_phases_match_their_min_max_form():
    """_phases spells min/max/copysign as comparisons; the phase lengths still bring v and a to zero."""
    states, a_max, j_max = random_states(2000, seed=1)
    for v, a in states:
        sign, t1, t2, t3 = _phases(v, a, a_max, j_max)
        assert min(t1, t2, t3) >= 0.0
        q, v_end, a_end = _advance(0.0, v, a, sign, j_max, t1, t2, t3, t1 + t2 + t3)
        assert abs(v_end) < 1e-9 and abs(a_end) < 1e-9


def test_position_check_fast_bound_is_reach_bound():
    """Far from the bounds the check admits by reach_bound alone; just inside it, it must look closer."""
    lower, upper = LIM.q_min + 0.02, LIM.q_max - 0.02
    check = PositionLimitCheck(lower, upper)
    v = 0.5 * LIM.v_max
    a = np.zeros(7)
    reach = np.array([reach_bound(vi, 0.0, am, jm) for vi, am, jm in zip(v, LIM.a_max, LIM.j_max)])
    exact_stop = BrakeProfile.from_state(np.zeros(7), v, a, LIM).q_stop
    # the exact stop lies within the bound, and a start that close to the upper bound is refused
    assert np.all(np.asarray(exact_stop) <= reach)
    q_ok = upper - reach - 1e-3
    q_bad = upper - 0.5 * np.asarray(exact_stop)
    assert check.admits(None, BrakeProfile.from_state(q_ok, v, a, LIM))
    assert not check.admits(None, BrakeProfile.from_state(q_bad, v, a, LIM))


def test_gate_goal_velocity_is_clipped_to_the_limit():
    gate = SafetyGate(LIM, 0.002, np.zeros(7), max_target_step=None)
    command = gate.step(np.full(7, 1e-4), 10.0 * LIM.v_max)
    assert command.status == "limited" and "target_clipped" in command.reasons
    assert np.all(np.abs(command.v) <= LIM.v_max)


def test_gmr_fused_map_equals_the_textbook_formula():
    rng = np.random.default_rng(2)
    K, n_in, n_out = 5, 3, 3
    means = rng.normal(size=(K, n_in + n_out))
    A = rng.normal(size=(K, n_in + n_out, n_in + n_out))
    covariances = A @ np.transpose(A, (0, 2, 1)) + 0.3 * np.eye(n_in + n_out)
    weights = rng.dirichlet(np.ones(K))
    gmr = GaussianMixtureRegression(weights=weights, means=means, covariances=covariances, n_inputs=n_in)
    x = rng.normal(size=(7, n_in))
    # h_k ~ pi_k N(x; mu_I, S_II); E[y | x] = sum_k h_k (mu_O + S_OI S_II^-1 (x - mu_I))
    dens = np.empty((K, len(x)))
    local = np.empty((K, len(x), n_out))
    for k in range(K):
        S_II, S_OI = covariances[k, :n_in, :n_in], covariances[k, n_in:, :n_in]
        d = x - means[k, :n_in]
        maha = np.einsum("ni,ij,nj->n", d, np.linalg.inv(S_II), d)
        dens[k] = weights[k] * np.exp(-0.5 * maha) / np.sqrt(np.linalg.det(S_II))
        local[k] = means[k, n_in:] + d @ np.linalg.solve(S_II, S_OI.T)
    h = dens / dens.sum(axis=0)
    np.testing.assert_allclose(gmr.responsibilities(x), h, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(gmr.predict(x), np.einsum("kn,kni->ni", h, local), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(gmr.predict(x[:1]), gmr.predict(x)[:1], rtol=1e-12)


def test_ik_step_is_the_damped_least_squares_formula(lwr_ik):
    """dq = J^T A^-1 e + (I - J^T A^-1 J) k_p (q_posture - q), A = J J^T + lambda_0^2 I, away from singularities."""
    q = 0.5 * (lwr_ik.q_min + lwr_ik.q_max) + np.array([0.3, 0.5, -0.2, -1.2, 0.1, 0.6, 0.2])
    target = _as_se3(tool_pose(0.5, 0.1, 0.4, 0.05))
    e, J = lwr_ik._error_and_jacobian(q, target)
    c = lwr_ik.config
    A = J @ J.T + c.damping**2 * np.eye(6)
    assert np.sqrt(np.linalg.det(A)) > c.manipulability_threshold  # the plain damping applies
    pinv = J.T @ np.linalg.inv(A)
    z = c.posture_gain * (lwr_ik.posture - q)
    expected = pinv @ e + (np.eye(7) - pinv @ J) @ z
    np.testing.assert_allclose(lwr_ik._dls_step(q, e, J, c.posture_gain), expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("bad, message", [
    (np.diag([1.0, 1.0, 1.0, 1.0]) * np.array([1.0, 1.0, 1.001, 1.0]), "rotation"),
    (np.diag([1.0, -1.0, 1.0, 1.0]), "rotation"),  # a reflection: det R < 0
    (np.where(np.eye(4) > 0, np.inf, 0.0), "non-finite"),
])
def test_ik_target_check_on_floats_rejects_what_the_matrix_form_did(lwr_ik, bad, message):
    with pytest.raises(ValueError, match=message):
        _as_se3(bad)
    T = tool_pose(0.4, -0.1, 2.0, 0.03)
    np.testing.assert_array_equal(_as_se3(T).homogeneous, T)
