"""`lwr dataset export --format lerobot` and `lwr dataset import`: LeRobot's v3.0 layout checked with
pyarrow and a video reader against the format's schema, and the round trip back to the thesis' layout."""
import json
import re
import shutil

import imageio.v2 as imageio
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lwr_control import cli
from lwr_control.config import SweepConfig
from lwr_control.tools import lerobot_format as fmt
from lwr_control.tools.datasets import generate
from lwr_control.tools.lerobot_export import export_lerobot
from lwr_control.tools.lerobot_import import import_lerobot
from perception.dataset import COLUMNS, read_dataset

INFO_KEYS = {"codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks", "chunks_size",
             "data_files_size_in_mb", "video_files_size_in_mb", "fps", "splits", "data_path", "video_path",
             "features"}
EPISODE_COLUMNS = {"episode_index", "tasks", "length", "data/chunk_index", "data/file_index", "dataset_from_index",
                   "dataset_to_index", "meta/episodes/chunk_index", "meta/episodes/file_index"}
STAT_NAMES = {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"}
ARROW = {"float32": pa.float32(), "float64": pa.float64(), "int64": pa.int64()}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Two short generated motions (with backgrounds) and their export."""
    root = tmp_path_factory.mktemp("lerobot")
    generate(root / "ds", 2, "sponge", seed=3, config=SweepConfig(duration=0.2, video=False), workers=1,
             backgrounds=True)
    report = export_lerobot(root / "ds", root / "le")
    return root, report


def test_the_export_follows_lerobots_v3_schema(exported):
    root, report = exported
    le = root / "le"
    info = json.loads((le / fmt.INFO).read_text())
    assert set(info) == INFO_KEYS and info["codebase_version"] == "v3.0" and info["fps"] == 30
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (2, 12, 1)
    feats = info["features"]
    assert feats["observation.state"]["names"] == ["q1", "q2", "q3", "q4", "q5", "q6", "q7", "tool_x", "tool_y"]
    assert feats["action"]["names"] == ["F1", "F2", "F3"] and feats[fmt.ROW]["names"] == COLUMNS
    data = pq.read_table(le / "data/chunk-000/file-000.parquet")
    assert set(data.column_names) == {k for k, f in feats.items() if f["dtype"] != "video"}
    for key in data.column_names:   # shape [1]: a scalar column; [n]: fixed-size lists of n
        ft, kind = feats[key], data.schema.field(key).type
        expected = ARROW[ft["dtype"]] if ft["shape"] == [1] else pa.list_(ARROW[ft["dtype"]], ft["shape"][0])
        assert kind == expected, key
    assert data.column("index").to_pylist() == list(range(12))
    frame_index = np.asarray(data.column("frame_index"))
    assert np.allclose(np.asarray(data.column("timestamp")), frame_index / 30, atol=1e-6)
    episodes = pq.read_table(le / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert EPISODE_COLUMNS <= set(episodes[0]) and [e["length"] for e in episodes] == [6, 6]
    assert episodes[1]["dataset_from_index"] == 6 and episodes[1]["videos/observation.images.camera/from_timestamp"] == 0.2
    tasks = pq.read_table(le / fmt.TASKS)
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]
    assert tasks.to_pylist() == [{"task_index": 0, "task": "sweep the sponge into the dustpan"}]
    stats = json.loads((le / fmt.STATS).read_text())
    assert set(stats) == set(feats) and all(set(s) == STAT_NAMES for s in stats.values())
    assert np.array(stats[fmt.CAMERA]["mean"]).shape == (3, 1, 1) and stats["action"]["count"] == [12]
    files = sorted(str(p.relative_to(le)) for p in le.rglob("*") if p.is_file())
    pattern = re.compile(r"(data|meta/episodes)/chunk-\d{3}/file-\d{3}\.parquet|videos/[\w.]+/chunk-\d{3}/"
                         r"file-\d{3}\.mp4|meta/(info|stats|lwr_dataset)\.json|meta/tasks\.parquet")
    assert all(pattern.fullmatch(f) for f in files), files
    for key in (fmt.CAMERA, fmt.BACKGROUND):
        reader = imageio.get_reader(le / f"videos/{key}/chunk-000/file-000.mp4", format="FFMPEG")
        frames = [f for f in reader]
        reader.close()
        assert len(frames) == 12 and frames[0].shape == (480, 640, 3)


def test_import_of_the_export_gives_the_rows_exactly_and_the_frames_within_2_of_255(exported, tmp_path):
    root, _ = exported
    import_lerobot(root / "le", tmp_path / "back")
    before, after = read_dataset(root / "ds"), read_dataset(tmp_path / "back")
    assert [m.name for m in after] == [m.name for m in before]
    for a, b in zip(before, after):
        assert np.array_equal(a.data, b.data) and a.sidecar == b.sidecar
        assert (a.path / "data.txt").read_bytes() == (b.path / "data.txt").read_bytes()
        for i in range(len(a)):
            assert np.abs(a.image(i).astype(int) - b.image(i)).mean() <= 2.0
            assert np.abs(a.background(i).astype(int) - b.background(i)).mean() <= 2.0
    # the settings travel, with the videos' coding: a generation adds no lossless motions to the copy
    settings = json.loads((root / "ds/dataset.json").read_text())
    assert json.loads((tmp_path / "back/dataset.json").read_text()) == {**settings, "crf": fmt.DEFAULT_CRF}
    with pytest.raises(ValueError, match=r"crf 18, not \(none\)"):
        generate(tmp_path / "back", 2, "sponge", seed=3, config=SweepConfig(duration=0.2, video=False), workers=1,
                 backgrounds=True)
    assert len(read_dataset(tmp_path / "back")) == 2


def test_a_dataset_without_lwr_row_imports_from_the_named_features(exported, tmp_path):
    root, _ = exported
    le = tmp_path / "le"
    shutil.copytree(root / "le", le)
    info = json.loads((le / fmt.INFO).read_text())
    del info["features"][fmt.ROW]
    (le / fmt.INFO).write_text(json.dumps(info))
    path = le / "data/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(path).drop_columns([fmt.ROW]), path)
    import_lerobot(le, tmp_path / "back")
    for a, b in zip(read_dataset(root / "ds"), read_dataset(tmp_path / "back")):
        assert np.allclose(a.data, b.data, rtol=1e-6, atol=1e-6) and not np.array_equal(a.data, b.data)


def error_line(capsys, *argv) -> str:
    rc = cli.main(list(argv))
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    return err


def test_bad_input_is_one_line_and_writes_nothing(exported, tmp_path, capsys):
    root, _ = exported
    (tmp_path / "empty").mkdir()
    assert "no motion folders" in error_line(capsys, "dataset", "export", str(tmp_path / "empty"),
                                             str(tmp_path / "out"))
    assert "exists" in error_line(capsys, "dataset", "export", str(root / "ds"), str(tmp_path / "empty"))
    assert "not a LeRobot dataset" in error_line(capsys, "dataset", "import", str(root / "ds"), str(tmp_path / "out"))
    assert "exists" in error_line(capsys, "dataset", "import", str(root / "le"), str(tmp_path / "empty"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"] and not any((tmp_path / "empty").iterdir())


@pytest.mark.parametrize("edit, message", [
    (lambda info, episodes: info.pop("video_path"), "field 'video_path' must be a path pattern"),
    (lambda info, episodes: info.__setitem__("features", [1, 2]), "field 'features' must map each feature"),
    (lambda info, episodes: info["features"].__setitem__(fmt.CAMERA, "video"), "field 'features' must map"),
    (lambda info, episodes: info.__setitem__("fps", "fast"), "field 'fps' must be a positive number"),
    (lambda info, episodes: episodes.append("dataset_from_index"), "do not read as LeRobot's version 3 format "
                                                                  "(KeyError: 'dataset_from_index')"),
])
def test_a_dataset_whose_info_or_episodes_lack_what_is_read_is_one_line(exported, tmp_path, capsys, edit, message):
    root, _ = exported
    le = tmp_path / "le"
    shutil.copytree(root / "le", le)
    info, dropped = json.loads((le / fmt.INFO).read_text()), []
    edit(info, dropped)
    (le / fmt.INFO).write_text(json.dumps(info))
    for path in (le / "meta" / "episodes").glob("*/*.parquet"):
        pq.write_table(pq.read_table(path).drop_columns(dropped), path)
    assert cli.main(["dataset", "import", str(le), str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err.strip().splitlines()[-1]   # after the progress bar, if it began
    assert sorted(p.name for p in tmp_path.iterdir()) == ["le"]


def test_an_undecodable_video_is_one_line_naming_it(exported, tmp_path, capsys):
    root, _ = exported
    shutil.copytree(root / "le", tmp_path / "le")
    video = next((tmp_path / "le" / "videos").glob("observation.images.camera/*/*.mp4"))
    video.write_bytes(bytes(400) + video.read_bytes()[400:])
    assert cli.main(["dataset", "import", str(tmp_path / "le"), str(tmp_path / "out")]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"{video}: not a video that can be read (" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["le"]


def test_videos_past_the_file_size_go_on_in_a_new_file(exported, tmp_path, monkeypatch):
    root, _ = exported
    monkeypatch.setattr(fmt, "VIDEO_FILE_MB", 0)   # every episode starts a new file
    export_lerobot(root / "ds", tmp_path / "le")
    episodes = pq.read_table(tmp_path / "le/meta/episodes/chunk-000/file-000.parquet").to_pylist()
    key = f"videos/{fmt.CAMERA}/"
    assert [(e[key + "file_index"], e[key + "from_timestamp"]) for e in episodes] == [(0, 0.0), (1, 0.0)]
    import_lerobot(tmp_path / "le", tmp_path / "back")
    for a, b in zip(read_dataset(root / "ds"), read_dataset(tmp_path / "back")):
        assert np.array_equal(a.data, b.data)
        assert np.abs(a.image(5).astype(int) - b.image(5)).mean() <= 2.0


def _set_episode_column(le, column, values):
    for path in (le / "meta" / "episodes").glob("*/*.parquet"):
        table = pq.read_table(path)
        kept = table.drop_columns([column])
        pq.write_table(kept.append_column(column, pa.array(values[:table.num_rows], table.schema.field(column).type)),
                       path)


@pytest.mark.parametrize("column, values, message", [
    (fmt.MOTION_JSON, ["[1, 2]", "[1, 2]"], "episode 0's lwr/motion_json is not a JSON object"),
    (fmt.MOTION_JSON, ['{"a": ', '{"a": '], "episode 0's lwr/motion_json is not valid JSON (Expecting value"),
    (fmt.MOTION_JSON, ['{"camera_fps": -1}'] * 2, "episode 0's lwr/motion_json: field 'camera_fps' must be a "
                                                   "positive number"),
    ("dataset_to_index", [0, 6], "episode 0 holds no frame (dataset_from_index 0, dataset_to_index 0)"),
])
def test_an_episode_that_no_reader_takes_is_one_line_naming_it(exported, tmp_path, capsys, column, values, message):
    root, _ = exported
    le = tmp_path / "le"
    shutil.copytree(root / "le", le)
    _set_episode_column(le, column, values)
    assert cli.main(["dataset", "import", str(le), str(tmp_path / "out")]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"{le / 'meta/episodes'}: " in line and message in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["le"]


def test_a_copy_into_its_own_source_is_refused(exported, tmp_path, capsys):
    root, _ = exported
    shutil.copytree(root / "ds", tmp_path / "ds")
    for command in (["dataset", "convert", str(tmp_path / "ds"), str(tmp_path / "ds" / "conv"), "--format", "compact"],
                    ["dataset", "export", str(tmp_path / "ds"), str(tmp_path / "ds" / "le")],
                    ["train", "--data", str(tmp_path / "ds"), "--out", str(tmp_path / "ds" / "tr")],
                    ["score", "--data", str(tmp_path / "ds"), "--out", str(tmp_path / "ds" / "sc")]):
        assert cli.main(command) == 2
        assert "lies inside" in capsys.readouterr().err
    assert cli.main(["train", "--data", str(tmp_path / "ds"), "--out", str(tmp_path)]) == 2
    assert "lies around" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "ds").iterdir()) == sorted(p.name for p in (root / "ds").iterdir())
