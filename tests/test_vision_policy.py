"""The `cnn` policy: the shipped marker model sweeps guided by the camera image alone."""
import numpy as np
import pytest
import torch

from lwr_control.config import EpisodeConfig
from lwr_control.episode import DEFAULT_WEIGHTS, Stack
from lwr_control.policies import Observation
from lwr_control.vision_policy import CNNForcing


def test_the_shipped_cnn_sweeps_the_marker_into_the_dustpan():
    stack = Stack(EpisodeConfig(video=False))
    summary = stack.run("cnn", "marker", stack.layout.region_point(0.4, 0.6))
    assert summary["success"] and summary["violations"] == 0 and summary["stop_reason"] is None, summary


def test_the_policy_perceives_a_frame_then_forces_with_the_network_head_every_tick():
    stack = Stack(EpisodeConfig(video=False))
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    policy = CNNForcing(DEFAULT_WEIGHTS)
    percept = policy.perceive(world.render())
    # the position it found is where the camera sees the trash (within 2 pixels of a 200x200 frame)
    from perception import to_normalized

    truth = to_normalized(world.project(world.trash_position()))
    assert np.abs(percept.position - truth).max() < 0.02, (percept.position, truth)
    for s in (0.9, 0.5, 0.1):  # between frames, only the clock changes the forcing
        F = policy.forcing(Observation(0.0, s, None, np.zeros(2)))
        with torch.no_grad():
            expected = policy.model.head(torch.tensor(percept.position[None], dtype=torch.float32),
                                         torch.tensor([s]))
        assert np.allclose(F, expected.numpy()[0], atol=1e-5)


def test_missing_weights_are_named(tmp_path):
    with pytest.raises(ValueError, match="weights file not found"):
        CNNForcing(tmp_path / "none.npz")


def test_a_frame_without_the_trash_is_lost():
    stack = Stack(EpisodeConfig(video=False))
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    policy = CNNForcing(DEFAULT_WEIGHTS)
    policy.perceive(world.render())
    with pytest.raises(ValueError, match="object lost"):
        policy.perceive(world.render(with_trash=False))
