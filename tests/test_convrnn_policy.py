"""The `convrnn` policy: the CONVRNN's work once per frame, a numpy head per tick, a closed-loop episode."""
import numpy as np
import pytest
import torch

from lwr_control.config import SweepConfig
from lwr_control.policies.convrnn import ConvRNNForcing
from lwr_control.episode import DEFAULT_CONVRNN_WEIGHTS, DEFAULT_WEIGHTS, Stack
from lwr_control.policies import Observation
from perception.models import ConvRNN
from perception.preprocess import preprocess
from perception.training.probe import make_probe, probe_path, save_probe
from perception.weights import save_npz


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    """An untrained ConvRNN at 32x32 and its probe, seeded."""
    path = tmp_path_factory.mktemp("convrnn") / "tiny.npz"
    save_npz(ConvRNN(input_size=32, seed=5), path)
    save_probe(make_probe(5), probe_path(path))
    return path


@pytest.fixture(scope="module")
def frame():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, size=(480, 640, 3), dtype=np.uint8)
    image[200:240, 400:440] = 255
    return image


def test_forcing_is_the_network_at_the_current_clock(weights, frame):
    policy = ConvRNNForcing(weights)
    percept = policy.perceive(frame)
    assert percept.position.shape == (2,) and 0.0 <= percept.confidence <= 1.0
    x = torch.from_numpy(preprocess(frame, 32))[None]
    with torch.no_grad():
        np.testing.assert_allclose(policy.predictor.encoding, policy.predictor.model.encode(x)[0].numpy(), atol=1e-6)
        for s in (1.0, 0.4, 0.0):
            F = policy.forcing(Observation(0.0, s, frame, np.zeros(2)))
            assert F.shape == (3,)
            np.testing.assert_allclose(F, policy.predictor.model(x, torch.tensor([s]))[0].numpy(), atol=1e-5)


def test_same_weights_and_frame_give_the_same_forcing(weights, frame):
    a, b = ConvRNNForcing(weights), ConvRNNForcing(weights)
    a.perceive(frame)
    b.perceive(frame.copy())
    obs = Observation(0.1, 0.8, frame, np.zeros(2))
    assert np.array_equal(a.forcing(obs), b.forcing(obs))
    # ticks between frames reuse the frame's encoding: only the clock changes F
    encoding = a.predictor.encoding.copy()
    assert not np.array_equal(a.forcing(obs), a.forcing(Observation(0.102, 0.79, frame, np.zeros(2))))
    assert np.array_equal(a.predictor.encoding, encoding)


def test_forcing_before_any_frame_is_refused(weights):
    with pytest.raises(ValueError, match="no camera frame"):
        ConvRNNForcing(weights).forcing(Observation(0.0, 1.0, None, np.zeros(2)))


def test_wrong_or_incomplete_weights_are_named(weights, tmp_path):
    with pytest.raises(ValueError, match="weights file not found"):
        ConvRNNForcing(tmp_path / "none.npz")
    with pytest.raises(ValueError, match="needs ConvRNN weights"):
        ConvRNNForcing(DEFAULT_WEIGHTS)
    lone = tmp_path / "lone.npz"
    lone.write_bytes(weights.read_bytes())
    with pytest.raises(ValueError, match="probe file not found"):
        ConvRNNForcing(lone)


def test_a_short_closed_loop_episode_with_the_shipped_weights():
    stack = Stack(SweepConfig(video=False, duration=1.5))
    try:
        summary = stack.run("convrnn", "marker", stack.layout.region_point(0.5, 0.5))
    finally:
        stack.close()
    assert stack.weights_for("convrnn") == DEFAULT_CONVRNN_WEIGHTS
    assert summary["policy"] == "convrnn" and summary["violations"] == 0 and summary["stop_reason"] is None, summary
    assert summary["sim_time_s"] == pytest.approx(1.5)
    assert set(summary["pixel_error"]) == {"horizontal", "vertical"}
