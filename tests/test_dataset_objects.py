"""Datasets of several objects: one object per motion, balanced and drawn with the seed."""
import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.tools.datasets import generate, motion_objects
from perception.dataset import read_dataset


def test_objects_are_balanced_and_follow_the_seed():
    names = ["sponge", "paper_ball", "bottle_cap", "cardboard"]
    drawn = motion_objects(names, 10, np.random.default_rng(5))
    assert sorted(drawn.count(n) for n in names) == [2, 2, 3, 3]
    assert drawn == motion_objects(names, 10, np.random.default_rng(5))
    assert drawn != motion_objects(names, 10, np.random.default_rng(6))


def test_generation_records_each_motion_with_its_object_and_the_same_starts(tmp_path):
    config = SweepConfig(duration=0.2, video=False)
    report = generate(tmp_path / "mixed", 2, ["paper_ball", "bottle_cap"], seed=2, config=config, workers=1,
                      backgrounds=True)
    assert report["objects"] == {"paper_ball": 1, "bottle_cap": 1}
    motions = read_dataset(tmp_path / "mixed")
    assert sorted(m.sidecar["object"] for m in motions) == ["bottle_cap", "paper_ball"]
    assert all(m.has_backgrounds for m in motions)
    # the objects are drawn after the starts: a one-object dataset of the same seed starts alike
    single = generate(tmp_path / "single", 2, "sponge", seed=2, config=config, workers=1)
    assert single["objects"] == {"sponge": 2}
    starts = [m.sidecar["trash_start"] for m in read_dataset(tmp_path / "single")]
    assert starts == [m.sidecar["trash_start"] for m in motions]


@pytest.mark.parametrize("objects, match", [(["sponge", "sponge"], "distinct"), ([], "distinct"),
                                            (["sponge", "teapot"], "unknown object")])
def test_bad_object_lists_are_refused(tmp_path, objects, match):
    with pytest.raises(ValueError, match=match):
        generate(tmp_path, 2, objects, seed=0)


def test_the_command_line_takes_several_objects_or_one():
    from lwr_control.cli import build_parser

    args = build_parser().parse_args(["dataset", "generate", "--out", "d", "--objects", "sponge,cardboard"])
    assert args.objects == ["sponge", "cardboard"]
    with pytest.raises(SystemExit):
        build_parser().parse_args(["dataset", "generate", "--out", "d", "--object", "marker", "--objects", "sponge"])
    assert build_parser().parse_args(["train", "--data", "d", "--out", "o", "--augment", "paste"]).augment == "paste"
