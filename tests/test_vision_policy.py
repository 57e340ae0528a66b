"""The `cnn` policy: the shipped marker model sweeps guided by the camera image alone."""
import numpy as np
import pytest
import torch

from lwr_control.config import GateConfig, SweepConfig
from lwr_control.episode import DEFAULT_WEIGHTS, Stack
from lwr_control.policies import Observation
from lwr_control.policies.cnn import CNNForcing


def test_the_shipped_cnn_sweeps_the_marker_into_the_dustpan():
    stack = Stack(SweepConfig(video=False))
    summary = stack.run("cnn", "marker", stack.layout.region_point(0.4, 0.6))
    assert summary["success"] and summary["violations"] == 0 and summary["stop_reason"] is None, summary


def test_the_policy_perceives_a_frame_then_forces_with_the_network_head_every_tick():
    stack = Stack(SweepConfig(video=False))
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    policy = CNNForcing(DEFAULT_WEIGHTS)
    percept = policy.perceive(world.render(crop=policy.crop))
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


def test_a_frame_without_the_trash_is_no_answer_and_keeps_the_last_position():
    stack = Stack(SweepConfig(video=False))
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    policy = CNNForcing(DEFAULT_WEIGHTS)
    seen = policy.perceive(world.render(crop=policy.crop)).position.copy()
    assert policy.perceive(world.render(with_trash=False, crop=policy.crop)) is None
    assert np.array_equal(policy.position, seen) and policy.confidence < 0.5


class _HidingCNN(CNNForcing):
    """The cnn, shown frames without the trash from frame `first` to `last` (the object hidden)."""

    def __init__(self, world, first: int, last: int):
        super().__init__(DEFAULT_WEIGHTS)
        self.world, self.first, self.last, self.frames = world, first, last, 0
        self.answered = 0  # the last perception that gave an answer

    def perceive(self, image):
        self.frames += 1
        if self.first <= self.frames <= self.last:
            image = self.world.render(with_trash=False, crop=self.crop)
        percept = super().perceive(image)
        self.answered = self.frames if percept is not None else self.answered
        return percept


@pytest.mark.parametrize("hidden, outcome", [(3, "moves on"), (30, "held, then moves on"), (60, "stops")])
def test_a_lost_object_holds_the_arm_still_then_stops_it_a_moment_hidden_does_neither(hidden, outcome):
    from lwr_control.episode import run_episode
    from lwr_control.episode.activation import FRAMES

    stack = Stack(SweepConfig(video=False, duration=3.0))
    world = stack.world("marker")
    # the activation check perceives FRAMES still frames first; then perception k sees the frame
    # taken at (k - 1) / 30 s (pipelined): the last confident one is 28/30 s
    policy = _HidingCNN(world, FRAMES + 30, FRAMES + 30 + hidden - 1)
    last_seen = 28 / 30
    summary = run_episode(world, stack.ik, stack.gate(), policy, stack.config, stack.q_home,
                          stack.layout.region_point(0.5, 0.5))
    assert summary["violations"] == 0
    hold = stack.config.perception_timeout + stack.config.gate.max_hold  # 1.2 s: then the stop latches
    if outcome == "stops":
        assert summary["stop_reason"].startswith("watchdog: perception is"), summary["stop_reason"]
        assert "then held still" in summary["stop_reason"], summary["stop_reason"]
        # 1.2 s after the last answer (a frame without the object can give one, a few frames long)
        last_answer = (policy.answered - FRAMES - 1) / 30
        assert last_seen <= last_answer < last_seen + hidden / 30
        assert last_answer + hold <= summary["stop"]["t_request_s"] <= last_answer + hold + 0.004
        assert summary["stop"]["max_distance_rad"] < 1e-9  # the arm already stood still
    else:
        assert summary["stop_reason"] is None
    # the DMP's clock stands still from about 0.24 s after the last confident frame until the next
    # one (within a few frames of the object's return: the filters confirm it) or the stop
    held = {"moves on": (0.0, 0.02), "held, then moves on": (0.55, 0.9), "stops": (0.9, 1.25)}[outcome]
    assert held[0] <= summary["held_s"] <= held[1], summary["held_s"]


def test_without_a_hold_a_lost_object_stops_the_moving_arm_at_the_perception_timeout():
    from lwr_control.episode import run_episode
    from lwr_control.episode.activation import FRAMES

    stack = Stack(SweepConfig(video=False, duration=3.0, gate=GateConfig(max_hold=0.0)))
    world = stack.world("marker")
    policy = _HidingCNN(world, FRAMES + 30, FRAMES + 59)
    summary = run_episode(world, stack.ik, stack.gate(), policy, stack.config, stack.q_home,
                          stack.layout.region_point(0.5, 0.5))
    assert summary["stop_reason"].startswith("watchdog: perception is") and summary["held_s"] == 0.0
    assert 28 / 30 + 0.2 <= summary["stop"]["t_request_s"] <= 28 / 30 + 0.2 + 0.004
    assert summary["stop"]["max_distance_rad"] > 1e-3 and summary["violations"] == 0  # braked from motion


class _FrameTaker:
    """A recorder that wants every 640x480 frame (as a video does): it keeps their shapes and counts the rows."""

    wants_frames = True

    def __init__(self):
        self.shapes, self.rows = [], 0

    def frame(self, image, marks=()):
        self.shapes.append(image.shape)

    def row(self, values):
        self.rows += 1


def test_the_network_sees_the_same_crop_with_or_without_a_video():
    stack = Stack(SweepConfig(video=False, duration=1.0))
    start = stack.layout.region_point(0.3, 0.6)
    forcing = {}
    try:
        for name, recorder in (("plain", None), ("video", _FrameTaker())):
            forcing[name] = []
            stack.run("cnn", "marker", start, recorder=recorder, on_tick=lambda obs, F: forcing[name].append(F.copy()))
        assert recorder.shapes and set(recorder.shapes) == {(480, 640, 3)} and recorder.rows == 500
    finally:
        stack.close()
    assert len(forcing["plain"]) == 500 and np.array_equal(forcing["plain"], forcing["video"])
