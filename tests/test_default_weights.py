"""Shipped weights by object: the marker model for the marker, the real-objects model for the rest."""
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import DEFAULT_CONVRNN_WEIGHTS, Stack, default_weights
from lwr_control.tools.evaluation import evaluate
from lwr_control.world.trash import OBJECTS
from perception import ThesisCNN, load_npz, shipped_weights

REAL_OBJECTS = [name for name in OBJECTS if name != "marker"]


def test_each_object_maps_to_its_model():
    marker = default_weights("cnn", "marker")
    assert marker == shipped_weights("marker") and marker.name == "cnn_marker.npz"
    real = {default_weights("cnn", name) for name in REAL_OBJECTS}
    assert len(real) == 1 and real != {marker}
    assert default_weights("cnn") == marker                      # the marker unless told otherwise
    assert default_weights("convrnn", "sponge") == DEFAULT_CONVRNN_WEIGHTS
    assert default_weights("teacher", "sponge") is None


def test_the_real_objects_model_ships_and_loads():
    path = default_weights("cnn", "sponge")
    assert path.is_file() and path.name == "cnn_real.npz"
    model = load_npz(path)
    assert isinstance(model, ThesisCNN)
    assert model.input_size == load_npz(default_weights("cnn", "marker")).input_size


def test_a_stack_picks_weights_by_object_unless_given(tmp_path):
    stack = Stack(SweepConfig(video=False))
    try:
        assert stack.weights_for("cnn", "paper_ball") == default_weights("cnn", "paper_ball")
        assert stack.weights_for("cnn", "marker") == default_weights("cnn", "marker")
    finally:
        stack.close()
    given = tmp_path / "mine.npz"
    assert Stack(SweepConfig(video=False), weights_path=given).weights_for("cnn", "sponge") == given


def test_eval_runs_each_episode_with_its_objects_model_or_the_given_file(tmp_path):
    config = SweepConfig(duration=0.2, video=False)
    result = evaluate("cnn", 2, 0, ["bottle_cap", "marker"], config=config, workers=1)
    assert len(result["episodes"]) == 2
    with pytest.raises(ValueError, match="weights file not found"):
        evaluate("cnn", 1, 0, ["sponge"], config=config, workers=1, weights_path=tmp_path / "missing.npz")
