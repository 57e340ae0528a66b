"""The compact dataset format (perception/dataset.py, perception/motion_video.py) and `lwr dataset
convert`: the round trip to and from the PNG layout, its reader's errors, the CLI's bad inputs."""
import json
import shutil

import numpy as np
import pytest

from lwr_control import cli
from lwr_control.config import SweepConfig
from lwr_control.tools.dataset_convert import convert_dataset
from lwr_control.tools.datasets import generate
from perception.dataset import DatasetError, MotionWriter, read_dataset, read_motion
from perception.training.data import data_identity
from test_input_errors import error_line

N_MOTIONS, N_FRAMES = 3, 5


def write_dataset(root, backgrounds=True, n_motions=N_MOTIONS, n_frames=N_FRAMES, format="png"):
    """Motions of a bright square moving over a shaded table with a patch of noise (the hardest case
    for a lossless coding), with their frames without the square."""
    rng = np.random.default_rng(0)
    shade = np.broadcast_to(np.linspace(40, 90, 640).astype(np.uint8)[None, :, None], (480, 640, 3))
    for k in range(n_motions):
        writer = MotionWriter(root, f"motion_{k:02d}", format=format)
        pixels = []
        for i in range(n_frames):
            s = 1.0 - i / (n_frames - 1)
            u, v = 260 + 50 * k + 6 * i, 150 + 25 * k
            table = shade.copy()
            table[300:364, 100:164] += rng.integers(0, 30, size=(64, 64, 3), dtype=np.uint8)
            image = table.copy()
            image[v - 10:v + 11, u - 10:u + 11] = (240, 200, 30)
            pixels.append((u, v))
            forcing = [np.sin(3 * s) + 0.1 * k, s - 0.2 * k, 2.0 * np.cos(s)]
            writer.add(image, np.concatenate([[s], rng.normal(size=7), [0.5, 0.1, 0.4, 0.2], forcing]),
                       background=table if backgrounds else None)
        writer.close({"trash_pixels": pixels, "object": "marker", "camera_fps": 30.0})
    (root / "dataset.json").write_text('{"motions": %d}\n' % n_motions)
    return root


@pytest.fixture(scope="module")
def png_set(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("compact") / "png")


@pytest.fixture(scope="module")
def compact_set(png_set):
    convert_dataset(png_set, png_set.parent / "compact", "compact")
    return png_set.parent / "compact"


def _same_dataset(a, b):
    ma, mb = read_dataset(a), read_dataset(b)
    assert [m.name for m in ma] == [m.name for m in mb]
    assert (a / "dataset.json").read_bytes() == (b / "dataset.json").read_bytes()
    for x, y in zip(ma, mb):
        for name in ("data.txt", "motion.json"):
            assert (x.path / name).read_bytes() == (y.path / name).read_bytes()
        assert x.has_backgrounds == y.has_backgrounds
        for i in range(len(x)):
            assert np.array_equal(x.image(i), y.image(i)), (x.name, i)
            if x.has_backgrounds:
                assert np.array_equal(x.background(i), y.background(i)), (x.name, i)


def test_png_to_compact_and_back_is_exact_frames_and_labels(png_set, compact_set, tmp_path):
    motion = read_motion(compact_set / "motion_00")
    assert motion.format == "compact" and not (motion.path / "imgs").exists()
    assert motion.video == {"frames": N_FRAMES, "width": 640, "height": 480, "fps": 30.0, "codec": "libx264rgb",
                            "crf": 0, "backgrounds": True}
    _same_dataset(png_set, compact_set)
    report = convert_dataset(compact_set, tmp_path / "back", "png")
    assert report["motions"] == N_MOTIONS and report["frames"] == N_MOTIONS * N_FRAMES
    assert read_motion(tmp_path / "back" / "motion_00").format == "png"
    _same_dataset(png_set, tmp_path / "back")


def test_frames_read_in_any_order_from_a_video(png_set, compact_set):
    png, compact = read_dataset(png_set)[1], read_dataset(compact_set)[1]
    for i in (3, 3, 1, 4, 0):   # backwards starts the decoder over
        assert np.array_equal(png.image(i), compact.image(i))
    with pytest.raises(IndexError, match="frame 5 of 5"):
        compact.image(5)
    compact.close()


def test_a_lossy_crf_stays_near_the_frames(png_set, tmp_path):
    convert_dataset(png_set, tmp_path / "lossy", "compact", crf=12)
    png, lossy = read_dataset(png_set)[0], read_dataset(tmp_path / "lossy")[0]
    error = np.abs(png.image(2).astype(int) - lossy.image(2).astype(int))
    assert lossy.video["crf"] == 12 and 0 < error.mean() < 8


def test_a_lossy_copy_is_other_training_data_and_a_lossy_resume_is_refused(png_set, compact_set, tmp_path, capsys):
    convert_dataset(png_set, tmp_path / "lossy", "compact", crf=12)
    identity = {name: data_identity(read_dataset(path)) for name, path in
                (("png", png_set), ("compact", compact_set), ("lossy", tmp_path / "lossy"))}
    assert identity["png"] == identity["compact"] != identity["lossy"]   # a training resumes on its own frames
    (tmp_path / "short.toml").write_text("[episode]\nduration = 0.2\n")
    argv = ["dataset", "generate", "--motions", "1", "--seed", "3", "--workers", "1", "--out", str(tmp_path / "ds"),
            "--format", "compact", "--config", str(tmp_path / "short.toml")]
    assert cli.main(argv) == 0
    capsys.readouterr()
    assert cli.main([*argv, "--crf", "20"]) == 2   # lossy motions into a lossless dataset
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "crf" in err
    # a lossy copy, and a lossless copy of it, take no lossless motions either
    convert_dataset(tmp_path / "ds", tmp_path / "ds20", "compact", crf=20)
    convert_dataset(tmp_path / "ds20", tmp_path / "back", "png")
    copies = {name: data_identity(read_dataset(tmp_path / name)) for name in ("ds", "ds20", "back")}
    assert copies["ds20"] == copies["back"] != copies["ds"]   # the same lossy frames, in PNG or in a video
    for copy in ("ds20", "back"):
        more = ["dataset", "generate", "--motions", "2", "--seed", "3", "--workers", "1", "--out", str(tmp_path / copy),
                "--config", str(tmp_path / "short.toml")]
        assert cli.main(more) == 2, copy
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "crf 20, not (none)" in err, err
        assert len(read_dataset(tmp_path / copy)) == 1


def test_generate_writes_the_compact_format(tmp_path):
    report = generate(tmp_path / "ds", 2, "marker", seed=3, config=SweepConfig(duration=0.2, video=False),
                      workers=1, backgrounds=True, format="compact")
    motions = read_dataset(tmp_path / "ds")
    assert report["recorded"] == 2 and all(m.format == "compact" and m.has_backgrounds for m in motions)
    assert motions[0].image(len(motions[0]) - 1).shape == (480, 640, 3)
    assert not (motions[0].background(0) == motions[0].image(0)).all()   # the marker is in the frame only


def test_a_compact_motion_that_does_not_match_its_rows_is_named(compact_set, tmp_path):
    shutil.copytree(compact_set, tmp_path / "c")
    info = tmp_path / "c" / "motion_01" / "frames.json"
    info.write_text(json.dumps({**json.loads(info.read_text()), "frames": 9}))
    with pytest.raises(DatasetError, match=r"frames.json: 9 frames, but data.txt has 5 rows"):
        read_dataset(tmp_path / "c")
    (tmp_path / "c" / "motion_02" / "backgrounds.mkv").unlink()
    with pytest.raises(DatasetError, match=r"motion_02/backgrounds.mkv: missing"):
        read_motion(tmp_path / "c" / "motion_02")
    info = tmp_path / "c" / "motion_00" / "frames.json"   # a width the video does not have
    info.write_text(json.dumps({**json.loads(info.read_text()), "width": 12}))
    with pytest.raises(ValueError, match=r"motion_00/frames.mkv: frames of 640x480, not the 12x480 of its frames.json"):
        read_motion(tmp_path / "c" / "motion_00").image(0)


@pytest.mark.parametrize("damage", [lambda b: bytes(200) + b[200:], lambda b: b"not a video"])
def test_a_video_that_cannot_be_decoded_is_one_line_naming_it(compact_set, tmp_path, capsys, damage):
    shutil.copytree(compact_set, tmp_path / "c")
    video = tmp_path / "c" / "motion_01" / "frames.mkv"
    video.write_bytes(damage(video.read_bytes()))
    rc = cli.main(["dataset", "convert", str(tmp_path / "c"), str(tmp_path / "png"), "--format", "png"])
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert rc == 2 and f"{video}: not a video that can be read (" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]   # no partial output


def test_convert_bad_inputs_are_one_line_and_write_nothing(png_set, tmp_path, capsys):
    out = tmp_path / "out"
    assert "--format" in error_line(capsys, "dataset", "convert", str(png_set), str(out))
    assert "--format" in error_line(capsys, "dataset", "convert", str(png_set), str(out), "--format", "zarr")
    assert "--crf" in error_line(capsys, "dataset", "convert", str(png_set), str(out), "--format", "png",
                                 "--crf", "10")
    assert "nowhere: not a folder" in error_line(capsys, "dataset", "convert", str(tmp_path / "nowhere"), str(out),
                                                 "--format", "compact")
    out.mkdir()
    assert "exists" in error_line(capsys, "dataset", "convert", str(png_set), str(out), "--format", "compact")
    assert list(tmp_path.iterdir()) == [out] and not list(out.iterdir())


def test_convert_prints_its_sizes(compact_set, tmp_path, capsys):
    assert cli.main(["dataset", "convert", str(compact_set), str(tmp_path / "c"), "--format", "png", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["motions"] == N_MOTIONS and report["bytes_out"] > 0 and report["mb_per_motion"] > 0
