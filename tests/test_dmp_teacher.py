"""The task-parameterized teacher F(s, T): reproduction, interpolation, determinism, persistence."""

import numpy as np
import pytest

from dmp import TaskParameterizedGMR
from dmp.gmr import GaussianMixtureRegression

PHASE = np.exp(-4.0 * np.linspace(0.0, 1.0, 200))  # s of a demo sampled uniformly in time


def synthetic_forcing(s, T):
    """Smooth made-up forcing terms (3,) per sample: bumps in s scaled by the trash offset."""
    T = np.broadcast_to(T, (np.size(s), 2))
    tx, ty = T[:, 0] - 0.6, T[:, 1] + 0.1
    bump = 4.0 * s * (1.0 - s)
    return np.column_stack([
        1.5 * tx * bump + 0.1 * np.cos(3.0 * s),
        1.5 * ty * bump + 0.5 * tx * s,
        5.0 * tx * ty * bump + 0.2 * np.sin(2.0 * np.pi * s),
    ])


def grid_demos():
    """16 demos, trash on a 4 x 4 grid over a 0.4 m x 0.4 m region."""
    Ts = [np.array([tx, ty]) for tx in np.linspace(0.4, 0.8, 4) for ty in np.linspace(-0.3, 0.1, 4)]
    return [PHASE] * len(Ts), Ts, [synthetic_forcing(PHASE, T) for T in Ts]


def rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


@pytest.fixture(scope="module")
def demos():
    return grid_demos()


@pytest.fixture(scope="module")
def teacher(demos):
    return TaskParameterizedGMR(seed=0).fit(*demos)


def test_reproduces_the_training_demonstrations(demos, teacher):
    s_list, T_list, F_list = demos
    F_range = np.ptp(np.concatenate(F_list))
    errors = np.concatenate([teacher.predict(s, T) - F for s, T, F in zip(s_list, T_list, F_list)])
    assert rms(errors) < 0.05 * F_range


@pytest.mark.parametrize("T", [[0.467, -0.233], [0.733, 0.033], [0.467, 0.033]])
def test_interpolates_between_demonstrations_better_than_their_mean(demos, teacher, T):
    _, _, F_list = demos
    truth = synthetic_forcing(PHASE, np.array(T))
    mean_demo = np.mean(F_list, axis=0)
    assert rms(teacher.predict(PHASE, T) - truth) < 0.5 * rms(mean_demo - truth)


def test_same_seed_same_model(demos):
    a = TaskParameterizedGMR(seed=7).fit(*demos).predict(PHASE, [0.55, -0.05])
    b = TaskParameterizedGMR(seed=7).fit(*demos).predict(PHASE, [0.55, -0.05])
    np.testing.assert_array_equal(a, b)


def test_save_load_round_trip(tmp_path, teacher):
    path = tmp_path / "teacher.npz"
    teacher.save(path)
    loaded = TaskParameterizedGMR.load(path)
    T = np.column_stack([np.linspace(0.4, 0.8, PHASE.size), np.linspace(0.1, -0.3, PHASE.size)])
    np.testing.assert_array_equal(loaded.predict(PHASE, T), teacher.predict(PHASE, T))
    assert (loaded.n_components, loaded.seed, loaded.reg_covar) == (
        teacher.n_components, teacher.seed, teacher.reg_covar)


def test_load_rejects_a_foreign_npz(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, format=np.array("something else"))
    with pytest.raises(ValueError, match="not a"):
        TaskParameterizedGMR.load(path)


def test_load_rejects_an_integer_field_of_infinity(tmp_path, teacher):
    teacher.save(tmp_path / "teacher.npz")
    with np.load(tmp_path / "teacher.npz") as f:
        arrays = {**f, "n_components": np.array(np.inf)}
    np.savez(tmp_path / "inf.npz", **arrays)
    with pytest.raises(ValueError, match="teacher file .*inf.npz: cannot convert float infinity"):
        TaskParameterizedGMR.load(tmp_path / "inf.npz")


def test_load_rejects_complex_arrays_instead_of_dropping_their_imaginary_part(tmp_path, teacher):
    teacher.save(tmp_path / "teacher.npz")
    with np.load(tmp_path / "teacher.npz") as f:
        arrays = {**f, "mean": f["mean"] + 1j}
    np.savez(tmp_path / "complex.npz", **arrays)
    with pytest.raises(ValueError, match="teacher file .*complex.npz: mean holds complex128 values, not real"):
        TaskParameterizedGMR.load(tmp_path / "complex.npz")


def test_scalar_phase_gives_one_forcing_vector(teacher):
    batch = teacher.predict(PHASE, [0.6, -0.1])
    single = teacher.predict(float(PHASE[17]), [0.6, -0.1])
    assert single.shape == (3,)
    np.testing.assert_allclose(single, batch[17], rtol=1e-12, atol=1e-14)


def test_task_parameter_may_vary_in_time(demos):
    s_list, T_list, F_list = demos
    per_sample = [np.tile(T, (s.size, 1)) for s, T in zip(s_list, T_list)]
    a = TaskParameterizedGMR(seed=0).fit(s_list, T_list, F_list)
    b = TaskParameterizedGMR(seed=0).fit(s_list, per_sample, F_list)
    np.testing.assert_array_equal(a.predict(PHASE, [0.5, 0.0]), b.predict(PHASE, [0.5, 0.0]))


def test_task_parameters_on_a_line_still_fit():
    # All demos at the same Ty: that coordinate has no spread and must not break the scaling.
    Ts = [np.array([tx, -0.1]) for tx in np.linspace(0.4, 0.8, 10)]
    F_list = [synthetic_forcing(PHASE, T) for T in Ts]
    teacher = TaskParameterizedGMR(seed=0).fit([PHASE] * len(Ts), Ts, F_list)
    errors = np.concatenate([teacher.predict(PHASE, T) - F for T, F in zip(Ts, F_list)])
    assert np.all(np.isfinite(errors))
    assert rms(errors) < 0.05 * np.ptp(np.concatenate(F_list))


def test_gmr_of_one_gaussian_is_its_linear_regression():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    cov = A @ A.T + 0.5 * np.eye(4)
    mean = rng.normal(size=4)
    gmr = GaussianMixtureRegression(weights=[1.0], means=[mean], covariances=[cov], n_inputs=2)
    x = rng.normal(size=(5, 2))
    expected = mean[2:] + (x - mean[:2]) @ np.linalg.solve(cov[:2, :2], cov[:2, 2:])
    np.testing.assert_allclose(gmr.predict(x), expected, rtol=1e-12)


def test_gmr_weights_components_by_their_input_likelihood():
    # Two narrow components far apart: near each one, its own mean wins.
    cov = np.diag([0.01, 0.01])
    gmr = GaussianMixtureRegression(
        weights=[0.5, 0.5], means=[[0.0, 1.0], [5.0, -1.0]], covariances=[cov, cov], n_inputs=1)
    x = np.array([[0.1], [4.9], [2.5]])
    np.testing.assert_allclose(gmr.predict(x)[:, 0], [1.0, -1.0, 0.0], atol=1e-9)


# -- inputs --------------------------------------------------------------------

def test_bad_inputs_raise_value_error_naming_them(demos):
    s_list, T_list, F_list = demos
    with pytest.raises(ValueError, match="n_components"):
        TaskParameterizedGMR(0)
    with pytest.raises(ValueError, match="reg_covar"):
        TaskParameterizedGMR(reg_covar=0.0)
    with pytest.raises(ValueError, match="seed"):
        TaskParameterizedGMR(seed=None)
    with pytest.raises(ValueError, match="equal length"):
        TaskParameterizedGMR().fit(s_list, T_list[:-1], F_list)
    with pytest.raises(ValueError, match=r"T_list\[0\]"):
        TaskParameterizedGMR().fit(s_list, [np.zeros(3)] + T_list[1:], F_list)
    bad_F = [F.copy() for F in F_list]
    bad_F[2][5, 1] = np.nan
    with pytest.raises(ValueError, match=r"F_list\[2\]"):
        TaskParameterizedGMR().fit(s_list, T_list, bad_F)
    with pytest.raises(ValueError, match=r"F_list\[1\]"):
        TaskParameterizedGMR().fit(s_list, T_list, [F_list[0], F_list[1][:-1]] + F_list[2:])
    teacher = TaskParameterizedGMR(3).fit(s_list, T_list, F_list)
    with pytest.raises(ValueError, match="T"):
        teacher.predict(PHASE, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="s"):
        teacher.predict(np.zeros((2, 2)), [0.5, 0.0])


def test_predict_before_fit_is_an_error():
    with pytest.raises(RuntimeError, match="fit"):
        TaskParameterizedGMR().predict(0.5, [0.5, 0.0])
