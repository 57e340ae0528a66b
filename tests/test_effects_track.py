"""A compact motion of a drawn scene codes its frames as rendered and keeps the camera's image effects
as a recipe (perception/effects_track.py): what is read back is the camera's frame bit for bit, at a
fraction of the size of the noisy frames coded losslessly; a recipe that is wrong is named."""
import json
import shutil

import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.tools.dataset_convert import convert_dataset
from lwr_control.tools.datasets import generate
from lwr_control.world.scenery import SceneOptions
from perception.dataset import FORMATS, DatasetError, MotionWriter, read_dataset, read_motion
from perception.effects_track import EffectsTrack
from perception.imaging import Effects


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """One short motion of drawn scene 1 (noise sigma 3.7, blur, JPEG at 95, white balance), with its
    frames without the trash, in both formats."""
    root = tmp_path_factory.mktemp("effects")
    for fmt in FORMATS:
        generate(root / fmt, 1, "marker", seed=3, config=SweepConfig(duration=0.5, video=False), workers=1,
                 backgrounds=True, format=fmt, scene=SceneOptions(seed=1))
    return root


def test_a_drawn_scene_codes_as_rendered_and_reads_as_the_camera_delivered(drawn, tmp_path):
    png, compact = read_dataset(drawn / "png")[0], read_dataset(drawn / "compact")[0]
    assert compact.effects is not None and compact.effects.effects.jpeg_quality == 95
    assert compact.effects.effects.noise > 3 and len(png) == 15
    for i in range(len(png)):
        assert np.array_equal(png.image(i), compact.image(i)), i
        assert np.array_equal(png.background(i), compact.background(i)), i
    # the delivered frames coded losslessly, as a conversion from the PNG layout writes them
    convert_dataset(drawn / "png", tmp_path / "plain", "compact")
    plain = read_motion(tmp_path / "plain" / png.name)
    assert plain.effects is None and np.array_equal(plain.image(7), compact.image(7))
    plain_size, size = ((m.path / "frames.mkv").stat().st_size for m in (plain, compact))
    assert plain_size > 5 * size, (plain_size, size)


def test_a_lossless_copy_keeps_the_recipe_and_a_lossy_one_the_delivered_frames(drawn, tmp_path):
    compact = read_dataset(drawn / "compact")[0]
    convert_dataset(drawn / "compact", tmp_path / "copy", "compact")
    convert_dataset(drawn / "compact", tmp_path / "lossy", "compact", crf=18)
    copy, lossy = (read_dataset(tmp_path / name)[0] for name in ("copy", "lossy"))
    assert copy.effects == compact.effects and lossy.effects is None
    assert np.array_equal(copy.exposure(5).rendered, compact.exposure(5).rendered)
    assert np.array_equal(copy.background(14), compact.background(14))
    assert 0 < np.abs(lossy.image(3).astype(int) - compact.image(3)).mean() < 8
    with pytest.raises(DatasetError, match="lossless compact format only"):
        MotionWriter(tmp_path, "m", format="compact", crf=18, effects=compact.effects.fresh())


def _tampered(drawn, tmp_path, change):
    motion = tmp_path / "c" / "motion_000"
    shutil.copytree(drawn / "compact", tmp_path / "c")
    info = json.loads((motion / "frames.json").read_text())
    change(info["effects"])
    (motion / "frames.json").write_text(json.dumps(info))
    return motion


def test_a_frame_whose_recipe_does_not_give_it_is_named(drawn, tmp_path):
    motion = _tampered(drawn, tmp_path, lambda e: e["noise_starts"]["imgs"].__setitem__(2, 5))
    read = read_motion(motion)
    read.image(1)
    with pytest.raises(DatasetError, match=r"frames.json: frame 2 of 'imgs'.*CRC-32 differs"):
        read.image(2)


@pytest.mark.parametrize("change, field", [
    (lambda e: e["noise_starts"]["imgs"].pop(), r"effects.noise_starts.imgs' must list 15"),
    (lambda e: e["crc32"].pop("backgrounds"), r"effects.crc32.backgrounds' must list 15"),
    (lambda e: e["noise_starts"]["imgs"].__setitem__(0, 10 ** 9), r"effects.noise_starts.imgs' must list 15 window starts"),
    (lambda e: e["effects"].__setitem__("noise", -1), r"effects.effects' is not a set of image effects"),
    (lambda e: e.__setitem__("noise_seed", "x"), r"effects.noise_seed' must be a list"),
    (lambda e: e.__setitem__("noise_starts", []), r"effects.noise_starts' must be an object of lists"),
    (lambda e: e.__setitem__("crc32", None), r"effects.crc32' must be an object of lists"),
])
def test_a_malformed_recipe_is_one_named_error(drawn, tmp_path, change, field):
    with pytest.raises(DatasetError, match=r"frames.json: field '" + field):
        read_motion(_tampered(drawn, tmp_path, change))


def test_a_recipe_is_kept_by_the_compact_format_only_and_with_each_frame_s_exposure(tmp_path):
    track = EffectsTrack(Effects(noise=1.0), [0, 31], (4, 4, 3))
    with pytest.raises(DatasetError, match="lossless compact format only"):
        MotionWriter(tmp_path, "m", format="png", effects=track)
    writer = MotionWriter(tmp_path, "m", format="compact", effects=track)
    with pytest.raises(DatasetError, match="each frame with its exposure"):
        writer.add(np.zeros((4, 4, 3), np.uint8), np.zeros(15))
    writer.abort()
