"""`--task sort --policy cnn`: the shipped object detector sees the objects, and the arm sorts them by it."""
from __future__ import annotations

import json

import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.config import SweepConfig
from lwr_control.episode.recorder import draw_marks
from lwr_control.policies import Observation
from lwr_control.policies.demonstrator import DemoTiming
from lwr_control.sort.camera_policy import LOST
from lwr_control.sort.config import pan_layout
from lwr_control.sort.detector_data import UPSIDE_DOWN, draw_upside_down, detector_frames
from lwr_control.sort.runner import sort_policy
from lwr_control.world.scenery import SceneOptions
from lwr_control.world.sort_world import SortWorld

pytestmark = pytest.mark.usefixtures("private_stop_button")

NAMES = ("paper_ball", "bottle_cap", "sponge", "cardboard")
STARTS = [(0.45, -0.05), (0.55, 0.05), (0.60, -0.06), (0.47, 0.07)]


@pytest.fixture(scope="module")
def scene():
    config = SweepConfig()
    layout = config.scene
    world = SortWorld(NAMES, {c.name: pan_layout(layout, c) for c in config.sort.classes}, layout)
    world.reset_objects(np.zeros(7), STARTS)  # the arm folded up, out of the table's view
    yield config, world
    world.close()


def test_the_detector_sees_every_object_of_its_kind_where_it_is(scene):
    config, world = scene
    policy = sort_policy("cnn", config, config.scene)
    percept = policy.perceive(world.render(crop=policy.crop))
    assert percept is not None
    seen = {policy.kinds[key]: (xy, c) for key, xy, c, _ in policy.objects_on_table(world)}
    assert set(seen) == set(NAMES)
    for i, name in enumerate(NAMES):
        xy, class_name = seen[name]
        assert class_name == config.sort.class_of(name).name
        assert np.hypot(*(np.array(xy) - STARTS[i])) < 0.015, (name, xy, STARTS[i])
        key = policy.kinds.index(name)
        assert policy.world_index(key, world) == i
    labels = [label for _, label in policy.marks(world)]
    assert "paper_ball paper" in labels and "sponge rest" in labels


def test_frames_without_objects_see_none_and_soon_are_no_answer(scene):
    config, _ = scene
    policy = sort_policy("cnn", config, config.scene)
    grey = np.full((policy.crop.resolution,) * 2 + (3,), 128, dtype=np.uint8)
    answers = [policy.perceive(grey) for _ in range(LOST + 1)]
    assert policy.seen_uv == {} and policy.objects_on_table(None) == []
    # the object followed may go unseen for LOST frames (behind the arm), then the perception ages
    assert all(a is not None for a in answers[:-1]) and answers[-1] is None


def test_objects_last_seen_in_a_push_count_again_only_once_seen_after_it(scene):
    # the bottle cap pushed into the rest pan from behind: its corridor reaches the cardboard ahead
    # of it (carried along) and the sponge behind its via point (where the blade comes down), not the
    # paper ball; each of them hidden since is not where it was last seen
    config, world = scene
    policy = sort_policy("cnn", config, config.scene)
    frame = world.render(crop=policy.crop)
    policy.perceive(frame)
    grey = np.full_like(frame, 128)
    kind = {name: policy.kinds.index(name) for name in NAMES}
    goal = np.array(pan_layout(config.scene, config.sort.class_of("bottle_cap")).goal)
    timing = DemoTiming()
    policy.begin_sweep(np.array(config.sort.home), kind["bottle_cap"], STARTS[1], goal, 0.0, timing)
    on_table = lambda: {policy.kinds[key] for key, *_ in policy.objects_on_table(world)}  # noqa: E731
    for t in (1.0, timing.approach + timing.push - 0.1, timing.approach + timing.push + 0.1):
        policy.perceive(grey)
        policy.forcing(Observation(t, 0.5, grey, np.zeros(2)))
        if t < timing.approach + timing.push:
            assert on_table() == set(NAMES), t   # the push goes on: every object where it was seen
    assert on_table() == {"paper_ball"}
    policy.perceive(frame)
    assert on_table() == set(NAMES)


def test_marks_carry_their_labels():
    image = np.zeros((480, 640, 3), dtype=np.uint8)
    plain = draw_marks(image, [(300.0, 200.0)])
    labelled = draw_marks(image, [(300.0, 200.0)], ["sponge rest"])
    assert (labelled[180:200, 311:400] != plain[180:200, 311:400]).any()
    assert (plain[180:195, 315:400] == 0).all()


def test_the_camera_sorts_three_objects_in_the_default_scene(tmp_path, capsys, monkeypatch):
    """Episode 5 of `lwr eval --task sort --seed 1` (docs/results/eval_sort_cnn.json): the marker is
    hidden behind the arm at the paper pan when the next object is chosen, and must be remembered."""
    monkeypatch.chdir(tmp_path)
    rc = main(["run", "--task", "sort", "--objects", "cardboard,marker,paper_ball", "--trash-xy", "0.555", "0.046",
               "--trash-xy", "0.428", "0.062", "--trash-xy", "0.584", "-0.073", "--no-video", "--json", "--out", "run"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["policy"] == "cnn"
    # an object may go along into its own pan with another's sweep, never swept as its own class
    assert all(o["outcome"] == "sorted" and o["class_predicted"] in (None, o["class_true"]) for o in out["objects"]), \
        out["objects"]
    assert out["violations"] == 0 and out["stop_reason"] is None
    assert out["pixel_error"]["horizontal"] < 1.0 and out["pixel_error"]["vertical"] < 1.5


def test_sort_detector_data_then_train_from_the_command_line(tmp_path, capsys):
    data, weights = tmp_path / "frames.npz", tmp_path / "w.npz"
    rc = main(["sort-detector", "data", "--out", str(data), "--episodes", "2", "--every", "30", "--workers", "1",
               "--json"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 0 and report["frames"] > 10 and report["kinds"] == list(SweepConfig().sort.members)
    rc = main(["sort-detector", "train", "--data", str(data), "--out", str(weights), "--epochs", "1", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert rc == 0 and len(result["history"]) == 1 and result["validation_frames"] > 0
    policy = sort_policy("cnn", SweepConfig(), SweepConfig().scene, weights)
    assert policy.kinds == tuple(SweepConfig().sort.members)
    # an existing output is not overwritten, a file that is not detector data is named
    assert main(["sort-detector", "train", "--data", str(data), "--out", str(weights)]) == 2
    assert main(["sort-detector", "train", "--data", str(weights), "--out", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "exists; use --overwrite" in err[0] and "not detector data" in err[1]
    assert not (tmp_path / "x.npz").exists()
    # --overwrite with other settings trains afresh instead of refusing the earlier run's checkpoint
    rc = main(["sort-detector", "train", "--data", str(data), "--out", str(weights), "--epochs", "2", "--overwrite",
               "--json"])
    assert rc == 0 and len(json.loads(capsys.readouterr().out)["history"]) == 2


def test_detector_frames_are_drawn_in_the_scene_asked_for():
    default = detector_frames(1, 0, every=30, workers=1)
    drawn = detector_frames(1, 0, every=30, workers=1, scene=SceneOptions(seed=5))
    # the same motion (the teacher does not look), seen in another scene and from the drawn camera pose
    assert len(drawn["views"]) == len(default["views"]) and not np.array_equal(drawn["views"], default["views"])
    assert np.abs(drawn["positions"] - default["positions"]).max() > 0
    with pytest.raises(ValueError, match="--distractors is not there yet"):
        detector_frames(1, 0, scene=SceneOptions(distractors=1))


def test_an_object_turned_over_lies_upside_down_where_it_was(scene):
    config, world = scene
    world.reset_objects(np.zeros(7), STARTS)
    before = world.object_positions()
    world.turn_over(2)
    after = world.object_positions()
    assert np.allclose(after, before, atol=1e-3)
    up = world._data.xmat[world._slots[2][2]].reshape(3, 3)[:, 2]  # the sponge's own z axis, in the world
    assert up[2] == pytest.approx(-1.0)
    world.reset_objects(np.zeros(7), STARTS)  # as the module's other tests found it
    assert world._data.xmat[world._slots[2][2]].reshape(3, 3)[2, 2] == pytest.approx(1.0)


def test_the_detector_sees_a_sponge_turned_over(scene):
    """A knock turns the sponge yellow side up: the shipped detector was trained on some upside down."""
    config, world = scene
    world.reset_objects(np.zeros(7), STARTS)
    world.turn_over(2)
    try:
        policy = sort_policy("cnn", config, config.scene)
        policy.perceive(world.render(crop=policy.crop))
        seen = {policy.kinds[key]: xy for key, xy, *_ in policy.objects_on_table(world)}
        assert set(seen) == set(NAMES)
        assert np.hypot(*(np.array(seen["sponge"]) - STARTS[2])) < 0.015
    finally:
        world.reset_objects(np.zeros(7), STARTS)  # as the module's other tests found it


def test_some_objects_start_upside_down_drawn_from_the_seed_alone():
    draws = [draw_upside_down(0, index, 3) for index in range(400)]
    assert draws == [draw_upside_down(0, index, 3) for index in range(400)]
    share = sum(len(d) for d in draws) / (3 * len(draws))
    assert abs(share - UPSIDE_DOWN) < 0.05
    assert draws != [draw_upside_down(1, index, 3) for index in range(400)]
    assert all(set(d) <= {0, 1, 2} for d in draws)


def test_the_readme_example_sorts_every_object_by_camera(tmp_path, capsys, monkeypatch):
    """`lwr run --task sort --objects paper_ball,bottle_cap,sponge` (README): the paper ball's sweep
    starts where the push aside of the sponge ended, its blade turned the short way would have
    wound the wrist into its limit (sort/wrist.py), the blade lagged and the ball rolled off it."""
    monkeypatch.chdir(tmp_path)
    rc = main(["run", "--task", "sort", "--objects", "paper_ball,bottle_cap,sponge", "--no-video", "--json",
               "--out", "run"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["stop_reason"] is None and out["violations"] == 0
    assert all(o["outcome"] == "sorted" for o in out["objects"]), out["objects"]
