"""Output folders are never mixed or overwritten silently (perception.outputs and every `--out`)."""
import json
from functools import partial

import numpy as np
import pytest

from lwr_control.cli import main
from perception import ThesisCNN, save_npz
from perception.dataset import MotionWriter
from perception.outputs import prepare_file, prepare_folder
from perception.training.cnn import train
from perception.training.cnn_config import TrainConfig
from perception.training.convrnn import train as train_convrnn
from perception.training.convrnn_config import ConvRNNTrainConfig

OWNED = ("state.json", "part_*")


def snapshot(folder):
    """Every file under `folder` with its bytes, to show a refusal changed nothing."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_error_line(capsys, command):
    """The one line a terminal shows on stderr (a progress bar is drawn over with carriage returns)."""
    err = [line.rsplit("\r", 1)[-1] for line in capsys.readouterr().err.split("\n")]
    err = [line for line in err if line.strip()]
    assert len(err) == 1 and err[0].startswith(f"lwr {command}: error: "), err
    return err[0]


# ---------------------------------------------------------------------------------------------
# the helper

def test_an_empty_or_foreign_folder_is_new_and_records_the_settings(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    assert prepare_folder(tmp_path, OWNED, False, "dataset", "state.json", {"seed": 3, "sub": {"n": (1, 2)}}) is False
    assert json.loads((tmp_path / "state.json").read_text()) == {"seed": 3, "sub": {"n": [1, 2]}}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "state.json"]   # no temporary left
    assert prepare_folder(tmp_path / "new" / "deeper", OWNED, False, "run") is False
    assert (tmp_path / "new" / "deeper").is_dir()


def test_the_same_settings_continue_and_other_ones_are_refused_by_name(tmp_path):
    settings = {"seed": 3, "region": "inside", "episode": {"duration": 10.0}}
    prepare_folder(tmp_path, OWNED, False, "dataset", "state.json", settings)
    (tmp_path / "part_0").write_text("done")
    before = snapshot(tmp_path)
    assert prepare_folder(tmp_path, OWNED, False, "dataset", "state.json", settings) is True
    with pytest.raises(ValueError, match=r"holds a dataset with other settings \(episode.duration 10.0, not 0.5; "
                                         r"seed 3, not 4\); use --overwrite"):
        prepare_folder(tmp_path, OWNED, False, "dataset", "state.json",
                       {**settings, "seed": 4, "episode": {"duration": 0.5}})
    assert snapshot(tmp_path) == before


def test_overwrite_removes_only_the_commands_own_output(tmp_path):
    prepare_folder(tmp_path, OWNED, False, "dataset", "state.json", {"seed": 3})
    (tmp_path / "part_0").mkdir()
    (tmp_path / "part_0" / "x").write_text("old")
    (tmp_path / "notes.txt").write_text("mine")
    assert prepare_folder(tmp_path, OWNED, True, "dataset", "state.json", {"seed": 4}) is False
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "state.json"]
    assert json.loads((tmp_path / "state.json").read_text()) == {"seed": 4}


def test_an_output_that_cannot_continue_or_has_no_manifest_is_refused(tmp_path):
    (tmp_path / "part_0").write_text("old")
    with pytest.raises(ValueError, match=r"holds an earlier run \(part_0\); use --overwrite"):
        prepare_folder(tmp_path, OWNED, False, "run")
    with pytest.raises(ValueError, match=r"holds a dataset of unknown settings \(no state.json\)"):
        prepare_folder(tmp_path, OWNED, False, "dataset", "state.json", {"seed": 3})
    (tmp_path / "state.json").write_text("{not json")
    with pytest.raises(ValueError, match="state.json is not valid JSON"):
        prepare_folder(tmp_path, OWNED, False, "dataset", "state.json", {"seed": 3})


def test_an_out_that_is_a_file_or_cannot_be_made_is_named(tmp_path):
    a_file = tmp_path / "f"
    a_file.write_text("x")
    with pytest.raises(ValueError, match=r"--out .*f is a file, not a folder"):
        prepare_folder(a_file, OWNED, True, "run")
    with pytest.raises(ValueError, match=r"--out .*f/sub cannot be created: .*f is a file"):
        prepare_folder(a_file / "sub", OWNED, True, "run")
    assert a_file.read_text() == "x"


def test_an_output_file_is_refused_unless_overwrite(tmp_path):
    path = tmp_path / "a" / "teacher.npz"
    assert prepare_file(path, False) == path and path.parent.is_dir()
    path.write_text("old")
    with pytest.raises(ValueError, match=r"teacher.npz exists; use --overwrite"):
        prepare_file(path, False)
    assert prepare_file(path, True) == path and path.read_text() == "old"   # replaced by the caller, atomically
    with pytest.raises(ValueError, match="is a folder, not a file"):
        prepare_file(tmp_path / "a", True)
    with pytest.raises(ValueError, match="x.npz cannot be created: .*teacher.npz is a file"):
        prepare_file(path / "x.npz", True)


# ---------------------------------------------------------------------------------------------
# the commands

RUN = ["run", "--policy", "straight", "--duration", "0.2", "--no-video", "--json"]


def test_lwr_run_refuses_an_earlier_run_and_overwrite_replaces_it(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(RUN + ["--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    before = snapshot(out)
    capsys.readouterr()
    assert main(RUN + ["--out", str(out), "--seed", "1"]) == 2
    assert "holds an earlier run (forcing.png, log.csv, summary.json); use --overwrite" in one_error_line(capsys, "run")
    assert snapshot(out) == before
    (out / "episode.mp4").write_bytes(b"an earlier run's video")
    assert main(RUN + ["--out", str(out), "--seed", "1", "--overwrite"]) == 0
    assert json.loads((out / "summary.json").read_text())["seed"] == 1
    assert sorted(p.name for p in out.iterdir()) == ["forcing.png", "log.csv", "notes.txt", "summary.json"]
    (tmp_path / "f").write_text("x")
    capsys.readouterr()
    assert main(RUN + ["--out", str(tmp_path / "f")]) == 2
    assert "is a file, not a folder" in one_error_line(capsys, "run")


@pytest.fixture
def short_episodes(monkeypatch):
    """`lwr dataset generate` with 0.2 s motions (the command has no duration option)."""
    from lwr_control import config

    monkeypatch.setattr(config, "SweepConfig", partial(config.SweepConfig, duration=0.2))


def test_lwr_dataset_generate_continues_refuses_and_overwrites(tmp_path, capsys, short_episodes):
    out = tmp_path / "ds"
    generate = ["dataset", "generate", "--motions", "1", "--workers", "1", "--out", str(out), "--json"]
    assert main(generate + ["--seed", "3"]) == 0
    assert json.loads(capsys.readouterr().out)["recorded"] == 1
    assert json.loads((out / "dataset.json").read_text())["seed"] == 3
    before = snapshot(out)
    for extra, named in ((["--seed", "4"], "seed 3, not 4"), (["--seed", "3", "--object", "sponge"],
                                                              'objects ["marker"], not ["sponge"]'),
                         (["--seed", "3", "--motions", "2"], "motions 1, not 2")):
        assert main(generate + extra) == 2
        line = one_error_line(capsys, "dataset generate")
        assert f"--out {out} holds a dataset with other settings ({named}); use --overwrite" in line, line
    assert snapshot(out) == before
    assert main(generate + ["--seed", "3"]) == 0    # the same settings: kept, nothing recorded again
    assert json.loads(capsys.readouterr().out)["kept"] == 1 and snapshot(out) == before
    assert main(generate + ["--seed", "4", "--overwrite"]) == 0
    assert json.loads(capsys.readouterr().out)["recorded"] == 1
    assert json.loads((out / "motion_000" / "motion.json").read_text())["seed"] == 4
    assert json.loads((out / "dataset.json").read_text())["seed"] == 4


def _tiny_dataset(root, seed):
    rng = np.random.default_rng(seed)
    for k in range(3):
        writer = MotionWriter(root, f"motion_{k:02d}")
        pixels = []
        for i in range(4):
            u, v = 250 + 60 * k + 5 * i, 150 + 30 * k
            image = np.full((480, 640, 3), 60, np.uint8)
            image[v - 10:v + 10, u - 10:u + 10] = 250
            pixels.append((u + 0.5, v + 0.5))
            s = 1.0 - i / 3
            writer.add(image, np.concatenate([[s], np.zeros(7), [0.5, 0.1, 0.4, 0.2], rng.normal(size=3)]))
        writer.close({"trash_pixels": pixels})
    return root


TINY = {"input_size": 16, "batch_size": 8, "fc_epochs": 1, "conv_epochs": 1, "end_to_end_epochs": 1,
        "frame_stride": 1, "n_validation": 1, "seed": 3, "threads": 1}


def test_training_on_other_data_or_settings_is_refused_and_overwrite_replaces_it(tmp_path):
    data_a, data_b = _tiny_dataset(tmp_path / "a", 0), _tiny_dataset(tmp_path / "b", 1)
    out = tmp_path / "tr"
    train(data_a, out, TrainConfig(**TINY), progress=False)
    before = snapshot(out)
    with pytest.raises(ValueError, match=r"holds a training with other settings \(data.sha256 \w+, not \w+\)"):
        train(data_b, out, TrainConfig(**TINY), progress=False)
    with pytest.raises(ValueError, match=r"other settings \(config.batch_size 8, not 4\)"):
        train(data_a, out, TrainConfig(**{**TINY, "batch_size": 4}), progress=False)
    with pytest.raises(ValueError, match=r"other settings \(.*model ThesisCNN, not ConvRNN\)"):
        convrnn = {**{k: v for k, v in TINY.items() if k != "conv_epochs"}, "input_size": 24}
        train_convrnn(data_a, out, ConvRNNTrainConfig(**convrnn), progress=False)
    assert snapshot(out) == before   # the same settings continue: test_perception_training's resume tests
    fresh = train(data_b, out, TrainConfig(**TINY), progress=False, overwrite=True)
    assert all(s["epochs_run"] == 1 for s in fresh["stages"].values())   # trained afresh, not resumed
    old_data = json.loads(before["training.json"])["data"]
    assert json.loads((out / "training.json").read_text())["data"]["sha256"] != old_data["sha256"]


def test_lwr_train_score_and_teach_name_an_unusable_out_in_one_line(tmp_path, capsys):
    data = _tiny_dataset(tmp_path / "a", 0)
    (tmp_path / "f").write_text("x")
    assert main(["train", "--data", str(data), "--out", str(tmp_path / "f" / "tr"), "--n-validation", "1"]) == 2
    line = one_error_line(capsys, "train")
    assert f"--out {tmp_path / 'f' / 'tr'} cannot be created: {tmp_path / 'f'} is a file" in line
    weights = tmp_path / "cnn.npz"
    save_npz(ThesisCNN(input_size=48, seed=2), weights)
    score = ["score", "--data", str(data), "--weights", str(weights), "--n-validation", "1", "--json"]
    assert main(score + ["--out", str(tmp_path / "f")]) == 2
    assert "is a file, not a folder" in one_error_line(capsys, "score")
    teacher = tmp_path / "teacher.npz"
    teacher.write_bytes(b"an earlier teacher")
    assert main(["teach", "--out", str(teacher), "--json"]) == 2
    assert f"--out {teacher} exists; use --overwrite" in one_error_line(capsys, "teach")
    assert main(["teach", "--out", str(tmp_path), "--json"]) == 2
    assert "is a folder, not a file" in one_error_line(capsys, "teach")
    assert teacher.read_bytes() == b"an earlier teacher"


def test_lwr_score_refuses_earlier_plots_and_overwrite_replaces_them(tmp_path, capsys):
    data = _tiny_dataset(tmp_path / "a", 0)
    weights = tmp_path / "cnn.npz"
    save_npz(ThesisCNN(input_size=48, seed=2), weights)
    out = tmp_path / "plots"
    out.mkdir()
    (out / "feature_maps.png").write_bytes(b"an earlier score's plot")
    score = ["score", "--data", str(data), "--weights", str(weights), "--n-validation", "1", "--json",
             "--out", str(out)]
    assert main(score) == 2
    assert "holds an earlier score (feature_maps.png); use --overwrite" in one_error_line(capsys, "score")
    assert snapshot(out) == {"feature_maps.png": b"an earlier score's plot"}
    assert main(score + ["--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["feature_maps.png", "forcing_fit_training.png",
                                                     "forcing_fit_validation.png"]
    assert (out / "feature_maps.png").read_bytes().startswith(b"\x89PNG")
