"""Recorded motions in the thesis' layout: writing, reading, bad files, and generation in the simulator."""
import json

import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.tools.datasets import generate
from perception.dataset import COLUMNS, DatasetError, MotionWriter, read_dataset, read_motion


def write_motion(root, name="motion_000", n=3, sidecar=None):
    writer = MotionWriter(root, name)
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(n, len(COLUMNS)))
    for row in rows:
        writer.add(rng.integers(0, 255, size=(480, 640, 3), dtype=np.uint8), row)
    return writer.close(sidecar), rows


def test_round_trip_keeps_rows_images_and_sidecar(tmp_path):
    path, rows = write_motion(tmp_path, sidecar={"object": "marker", "trash_pixels": [[1, 2]] * 3})
    motion = read_motion(path)
    assert np.allclose(motion.data, rows, rtol=1e-8)
    assert motion.image(2).shape == (480, 640, 3) and motion.image(2).dtype == np.uint8
    assert motion.sidecar["object"] == "marker" and motion.trash_pixels.shape == (3, 2)
    assert [m.name for m in read_dataset(tmp_path)] == ["motion_000"]


def test_a_real_recording_without_sidecar_reads(tmp_path):
    path, _ = write_motion(tmp_path)
    assert read_motion(path).sidecar is None and read_motion(path).trash_pixels is None


@pytest.mark.parametrize("line, message", [("1,2,3", "line 2: 3 values, expected 15"),
                                           (",".join(["x"] * 15), "line 2: not a number"),
                                           (",".join(["nan"] * 15), "line 2: non-finite")])
def test_malformed_rows_name_the_file_and_line(tmp_path, line, message):
    path, _ = write_motion(tmp_path)
    lines = (path / "data.txt").read_text().splitlines()
    lines[1] = line
    (path / "data.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=message) as exc:
        read_motion(path)
    assert str(path / "data.txt") in str(exc.value)


def test_a_missing_image_is_named(tmp_path):
    path, _ = write_motion(tmp_path)
    (path / "imgs" / "1.png").unlink()
    with pytest.raises(DatasetError, match=r"imgs/1.png: missing image for line 2"):
        read_motion(path)


def test_an_aborted_motion_leaves_nothing_behind(tmp_path):
    writer = MotionWriter(tmp_path, "motion_000")
    writer.add(np.zeros((480, 640, 3), np.uint8), np.zeros(15))
    assert not (tmp_path / "motion_000").exists()  # only the temporary name exists while writing
    writer.abort()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(DatasetError, match="no motion folders"):
        read_dataset(tmp_path)


def test_a_killed_writers_folder_is_ignored_then_replaced(tmp_path):
    killed = MotionWriter(tmp_path, "motion_001")  # SIGKILL runs no abort(): its folder stays
    killed.add(np.zeros((480, 640, 3), np.uint8), np.zeros(15))
    write_motion(tmp_path, "motion_000")
    assert [m.name for m in read_dataset(tmp_path)] == ["motion_000"]
    path, _ = write_motion(tmp_path, "motion_001", n=2)  # the next run records that motion again
    assert len(read_motion(path)) == 2 and sorted(p.name for p in tmp_path.iterdir()) == ["motion_000", "motion_001"]


def test_generation_records_the_teacher_with_true_pixel_labels(tmp_path):
    config = SweepConfig(duration=1.0, video=False)
    report = generate(tmp_path, 2, "sponge", seed=4, config=config, workers=1)
    assert report["recorded"] == 2 and report["frames"] == 60
    motions = read_dataset(tmp_path)
    for motion in motions:
        assert len(motion) == 30 and motion.sidecar["object"] == "sponge"
        assert np.allclose(motion.s[0], 1.0) and np.all(np.diff(motion.s) < 0)
        u, v = np.rint(motion.trash_pixels[0]).astype(int)
        # the labelled pixel shows the sponge (saturated yellow and green), not the pale beige table
        pixel = motion.image(0)[v, u].astype(int)
        assert pixel.max() - pixel.min() > 50, pixel
        assert np.allclose(motion.data[0, 10:12], motion.sidecar["trash_start"])
    # rerunning keeps the complete motions and records nothing twice
    assert generate(tmp_path, 2, "sponge", seed=4, config=config, workers=1)["kept"] == 2
    assert json.loads((tmp_path / "motion_000" / "motion.json").read_text())["seed"] == 4


def test_backgrounds_show_the_scene_without_the_trash(tmp_path):
    generate(tmp_path, 1, "marker", seed=1, config=SweepConfig(duration=0.2, video=False), workers=1,
             backgrounds=True)
    motion = read_dataset(tmp_path)[0]
    assert motion.has_backgrounds and motion.sidecar["backgrounds"] is True
    u, v = np.rint(motion.trash_pixels[0]).astype(int)
    frame, background = motion.image(0).astype(int), motion.background(0).astype(int)
    assert np.abs(frame[v - 3:v + 4, u - 3:u + 4] - background[v - 3:v + 4, u - 3:u + 4]).max() > 60  # the marker
    assert np.abs(frame[:, :100] - background[:, :100]).max() == 0   # everything else identical


def test_generation_with_pushes_records_them_and_they_define_the_dataset(tmp_path):
    config = SweepConfig(duration=2.0, video=False)
    generate(tmp_path, 1, "marker", seed=2, config=config, workers=1, disturb_rate=3.0)
    sidecar = read_dataset(tmp_path)[0].sidecar
    pushes = sidecar["disturbances"]
    assert pushes and sidecar["push_style"] == "teleport" and sidecar["pushes_skipped"] == 0
    motion = read_dataset(tmp_path)[0]
    t, dx, dy = pushes[0]
    k = int(np.ceil(t * 30))  # the first frame after the push shows the trash at its new place
    assert np.allclose(motion.data[k + 1, 10:12] - motion.data[k - 1, 10:12], (dx, dy), atol=0.01)
    settings = json.loads((tmp_path / "dataset.json").read_text())
    assert settings["disturb_rate"] == 3.0 and settings["push_style"] == "teleport"
    with pytest.raises(ValueError, match="push_style"):
        generate(tmp_path, 1, "marker", seed=2, config=config, workers=1, disturb_rate=3.0, push_style="hand")
