"""Every input mistake is one line naming the option, file, field or line, and exit 2; --json is strict JSON."""
import json
import os
import sys

import numpy as np
import pytest
import torch

from dmp import TaskParameterizedGMR
from lwr_control import cli
from lwr_control.cli.common import print_json
from lwr_control.config import SweepConfig
from lwr_control.events import after_end
from lwr_control.episode import DEFAULT_TEACHER
from lwr_control.tools.replay import load_joint_path
from perception.dataset import read_motion
from perception.models import ConvRNN, ThesisCNN
from perception.shipped import SHIPPED_CONVRNN, shipped_weights
from perception.weights import load_npz, save_npz

LOG_HEADER = "t," + ",".join(f"q{i}_cmd" for i in range(1, 8)) + ",trash_x,trash_y"


def error_line(capsys, *argv) -> str:
    """Run `lwr ARGV` in this process; it must exit 2 with one error line on stderr."""
    try:
        rc = cli.main(list(argv))
    except SystemExit as exc:  # argparse's errors
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    return err.splitlines()[-1]


@pytest.mark.parametrize("argv, named", [
    (["run", "--seed", "-1"], "argument --seed"),
    (["run", "--seed", "1e3"], "argument --seed"),
    (["run", "--duration", "0"], "argument --duration"),
    (["run", "--duration", "nan"], "argument --duration"),
    (["run", "--duration", "1e9"], "argument --duration"),
    (["run", "--trash-xy", "inf", "0"], "argument --trash-xy"),
    (["run", "--fault", "laser@1"], "argument --fault"),
    (["run", "--fault", "camera-freeze@nan"], "argument --fault"),
    (["run", "--disturb", "1:0"], "argument --disturb"),
    (["run", "--trash-xy", "0", "0"], "--trash-xy: marker at (0.000, 0.000) m overlaps the arm's base"),
    (["run", "--trash-xy", "5", "0"], "--trash-xy: marker at (5.000, 0.000) m is off the table"),
    (["run", "--trash-rel", "-20", "0.5"], "--trash-rel: marker at (-1.900, 0.010) m is off the table"),
    (["perceive", "--trash-xy", "0.05", "0.05"], "--trash-xy: marker at (0.050, 0.050) m overlaps the arm's base"),
    (["ik", "--target", "0", "0", "0", "0", "0", "-inf"], "argument --target"),
    (["teach", "--workers", "0"], "argument --workers"),
    (["teach", "--grid", "-2"], "argument --grid"),
    (["teach", "--grid", "1"], "argument --grid: must be an integer in 2..100"),
    (["teach", "--grid", "1000000"], "argument --grid: must be an integer in 2..100"),
    (["eval", "--episodes", "1000000000000"], "argument --episodes: must be an integer in 1..1000000"),
    (["dataset", "generate", "--motions", "1000000000000"], "argument --motions: must be an integer in 1..100000"),
    (["teach", "--components", "1000"], "argument --components: must be an integer in 1..100"),
    (["teach", "--out", "x.txt"], "--out x.txt: give a name ending in .npz"),
    (["run", "--out", ""], "argument --out: an empty path"),
    (["ik", "--list-robots", "--target", "1", "2", "3", "4", "5", "6"], "--list-robots lists the robots only"),
    (["ik", "--target", "0.5", "0", "0.3", "0", "3.14", "0", "--seed-q", "1", "1", "1", "1", "1", "1", "1e9"],
     "--seed-q: joint 7 at 1e+09 rad lies outside its limits"),
    (["train", "--data", "x", "--out", "y", "--stages", ","], "--stages ',': names no stage"),
    (["gallery", "make", "--out", "g", "--per-object", "1000000000"], "argument --per-object: must be an integer in"),
    (["score", "--data", "x", "--validation-only", "--n-validation", "3"], "--validation-only scores every motion"),
    (["eval", "--out", " "], "argument --out: an empty path"),
    (["run", "--task", "sort", "--objects", "marker,,sponge"], "argument --objects: an empty name in 'marker,,sponge'"),
    (["run", "--policy", "straight", "--teacher", "none.npz"], "teacher file not found: none.npz"),
    (["eval", "--policy", "straight", "--teacher", "none.npz"], "teacher file not found: none.npz"),
    (["sort-detector", "train", "--data", "x.npz", "--out", "x.npz"], "--out x.npz is the --data file"),
    (["sort-detector", "train", "--data", "x.npz", "--out", "y.npz", "--lr", "2"], "argument --lr: must be at most 1"),
    (["eval", "--workers", "0"], "argument --workers"),
    (["eval", "--episodes", "0"], "argument --episodes"),
    (["eval", "--disturb-rate", "-0.5"], "argument --disturb-rate"),
    (["dataset", "generate", "--out", "x", "--motions", "0"], "argument --motions"),
    (["train", "--data", "x", "--out", "y", "--input-size", "0"], "argument --input-size"),
    (["train", "--data", "x", "--out", "y", "--fc-epochs", "-1"], "argument --fc-epochs"),
    (["train", "--data", "x", "--out", "y", "--heatmap-sigma-px", "0"], "argument --heatmap-sigma-px"),
    (["train", "--data", "x", "--out", "y", "--device", "cuda:99"], "argument --device"),
    (["train", "--data", "x", "--out", "y", "--device", "toaster"], "argument --device"),
    (["score", "--data", "x", "--frame-stride", "0"], "argument --frame-stride"),
    (["perceive", "--seed", ""], "argument --seed"),
    (["train", "--data", "x", "--out", "y", "--input-size", "100000"], "argument --input-size"),
    (["sort-detector", "data", "--out", "x.npz", "--input-size", "3"], "argument --input-size"),
    (["sort-detector", "data", "--out", "x.txt"], "--out x.txt: give a name ending in .npz"),
    (["run", "--policy", "teacher", "--weights", "w.npz"], "--weights names the network of --policy cnn or convrnn"),
    (["eval", "--policy", "straight", "--weights", "w.npz"], "--policy straight takes none"),
    (["sort-detector", "train", "--data", "x.npz", "--out", "y"], "--out y: give a name ending in .npz"),
])
def test_a_bad_option_value_is_one_line_naming_the_option(capsys, argv, named):
    assert named in error_line(capsys, *argv)


def test_training_on_cuda_without_cuda_is_refused(capsys, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    line = error_line(capsys, "train", "--data", "x", "--out", "y", "--device", "cuda")
    assert "argument --device" in line and "CUDA is not available" in line


@pytest.mark.parametrize("option, spec", [("--fault", "camera-freeze@2"), ("--disturb", "2.5:0.01:0")])
def test_an_event_after_the_episode_is_refused_naming_its_option(capsys, option, spec):
    line = error_line(capsys, "run", "--duration", "2", "--no-video", option, spec)
    assert option in line and "after the episode's last control tick" in line


def test_an_event_counts_as_in_the_episode_up_to_its_last_tick():
    config = SweepConfig(duration=2.0)  # ticks at 0, 0.002, ..., 1.998 s
    assert not after_end(1.998, config) and after_end(1.9985, config) and after_end(2.0, config)


def test_a_config_file_is_named_with_its_field(tmp_path, capsys):
    cases = {"[episode]\nduration = true\n": "'duration' must be a positive number",
             "[episode]\nvideo = 1\n": "'video' must be true or false",
             "episode = 3\n": "must be a table",
             "[episode]\ncamera_fps = 0\n": "'camera_fps' must be a positive number"}
    for k, (text, message) in enumerate(cases.items()):
        path = tmp_path / f"c{k}.toml"
        path.write_text(text)
        with pytest.raises(ValueError, match=message) as info:
            SweepConfig.from_toml(path)
        assert str(path) in str(info.value)
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00[")
    with pytest.raises(ValueError, match="not a UTF-8 text file"):
        SweepConfig.from_toml(path)
    long = tmp_path / "long.toml"
    long.write_text("[episode]\nduration = 1e9\n")
    assert "'duration' must be at most" in error_line(capsys, "run", "--config", str(long))


@pytest.mark.parametrize("text, message", [
    ("[scene]\ntable_min = [0.1]\n", "field 'scene.table_min' must be a list of 2 finite numbers"),
    ("[scene]\nhome = [0.37, 0.40]\n", "field 'scene.home' must be a list of 3 finite numbers"),
    ("[scene]\ndustpan_inner = [0.26]\n", "field 'scene.dustpan_inner' must be a list of 2"),
    ("[ik]\nmax_iterations = inf\n", "field 'ik.max_iterations' must be an integer"),
    ("[ik]\nposture_gain = \"x\"\n", "field 'ik.posture_gain' must be a finite number"),
    ("[filter]\nalpha = \"x\"\n", "field 'filter.alpha' must be a finite number"),
    ("[gate]\nmargin = [0.02]\n", "field 'gate.margin' must be a finite number"),
    ("[sort]\ntime_per_object = 1e6\n", "'sort.time_per_object' .* exceeds an episode's 3600 s"),
    ("[[sort.classes]]\nname = \"paper\"\nmembers = [[1]]\ncenter = [0.3, -0.4]\nheading = 0.0\n",
     "'members' must be a list of object names, got \\[1\\] among them"),
    ("[gate]\nfoo = 1\n", r"^config file \S+c.toml: unknown field\(s\) \['foo'\] in \[gate\]"),   # the file named once
])
def test_a_config_value_of_the_wrong_type_or_shape_is_named_with_its_field(tmp_path, capsys, text, message):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        SweepConfig.from_toml(path)
    assert str(path) in error_line(capsys, "run", "--config", str(path), "--no-video")


def test_a_config_that_is_no_settings_file_is_one_line_and_never_read_to_its_end(tmp_path, capsys):
    os.mkfifo(tmp_path / "pipe.toml")   # opening it for reading would wait for a writer
    (tmp_path / "big.toml").write_text("#" * (2 << 20))
    for path, message in (("/dev/zero", "not a regular file"), (tmp_path, "not a regular file"),
                          (tmp_path / "pipe.toml", "not a regular file"), (tmp_path / "big.toml", "larger than 1 MB")):
        assert f"config file {path}: {message}" in error_line(capsys, "run", "--config", str(path), "--no-video")


def test_an_empty_shard_a_flood_of_pushes_and_a_push_off_the_table_are_refused(tmp_path, capsys):
    assert "--shard 5/10: holds none of the 3 episodes" in error_line(capsys, "eval", "--shard", "5/10",
                                                                     "--episodes", "3")
    assert "--shard 5/10: holds none" in error_line(capsys, "eval", "--task", "sort", "--policy", "teacher",
                                                    "--shard", "5/10", "--episodes", "3")
    out = tmp_path / "ds"
    assert "--shard 4/5: holds none of the 2 motions" in error_line(
        capsys, "dataset", "generate", "--out", str(out), "--motions", "2", "--shard", "4/5")
    assert "argument --disturb-rate: must be at most 10" in error_line(capsys, "eval", "--disturb-rate", "1e9")
    assert "DX and DY must lie within 0.5 m" in error_line(capsys, "run", "--disturb", "1:5:5")
    assert "--plot" in error_line(capsys, "eval", "--episodes", "1", "--plot", str(tmp_path / "map.txt"))
    assert "--trash-xy: paper_ball and sponge are at the same place" in error_line(
        capsys, "run", "--task", "sort", "--objects", "paper_ball,sponge", "--no-video",
        "--trash-xy", "0.5", "0", "--trash-xy", "0.5", "0")
    junk = tmp_path / "teacher.npz"
    junk.write_bytes(b"PK not a zip")
    assert f"teacher file {junk}" in error_line(capsys, "dataset", "generate", "--out", str(out / "sub"),
                                                "--motions", "1", "--teacher", str(junk))
    assert not out.exists()


def test_a_folder_of_another_command_is_never_written_into(tmp_path, capsys):
    from perception.outputs import prepare_folder

    for marker, command in (("dataset.json", "lwr dataset generate"), ("run.json", "lwr eval"),
                            ("training.json", "lwr train"), ("log.csv", "lwr run")):
        folder = tmp_path / marker.replace(".", "_")
        folder.mkdir()
        (folder / marker).write_text("{}")
        for overwrite in (False, True):
            with pytest.raises(ValueError, match=f"holds the output of {command}"):
                prepare_folder(folder, ["*.png"], overwrite, "score")
        assert [p.name for p in folder.iterdir()] == [marker]
    line = error_line(capsys, "run", "--policy", "straight", "--no-video", "--skip-camera-check",
                      "--out", str(tmp_path / "dataset_json"))
    assert "holds the output of lwr dataset generate" in line
    assert [p.name for p in (tmp_path / "dataset_json").iterdir()] == ["dataset.json"]
    (tmp_path / "score").mkdir()   # a score's plots: no other command writes beside them
    (tmp_path / "score" / "forcing_fit_validation.png").write_bytes(b"")
    line = error_line(capsys, "eval", "--policy", "straight", "--episodes", "1", "--out", str(tmp_path / "score"))
    assert "holds the output of lwr score" in line
    assert [p.name for p in (tmp_path / "score").iterdir()] == ["forcing_fit_validation.png"]


def test_a_checkpoint_cut_short_or_of_something_else_is_named(tmp_path):
    from perception.training.checkpoints import read_checkpoint

    garbage, cut, other = tmp_path / "g.pt", tmp_path / "c.pt", tmp_path / "o.pt"
    garbage.write_bytes(b"garbage" * 10)
    torch.save({"weights": torch.zeros(100)}, other)
    cut.write_bytes(other.read_bytes()[:200])
    for path, message in ((garbage, "not a readable checkpoint"), (cut, "not a readable checkpoint"),
                          (other, "not a checkpoint of this training")):
        with pytest.raises(ValueError, match=message) as info:
            read_checkpoint(path)
        assert str(info.value).startswith(str(path))


def test_a_bad_teacher_file_is_named(tmp_path, capsys):
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    weights = shipped_weights("marker")
    array = tmp_path / "array.npy"
    np.save(array, np.zeros(3))
    with np.load(DEFAULT_TEACHER) as f:
        arrays = dict(f)
    broken = tmp_path / "nan.npz"
    np.savez(broken, **dict(arrays, covariances=np.full_like(arrays["covariances"], np.nan)))
    for path, message in ((empty, "No data left"), (weights, "not a dmp.TaskParameterizedGMR/1 file"),
                          (tmp_path, "Is a directory"), (array, "not an .npz archive"),
                          (broken, "covariances must be finite")):
        with pytest.raises(ValueError, match=message) as info:
            TaskParameterizedGMR.load(path)
        assert str(info.value).startswith(f"teacher file {path}:")
    line = error_line(capsys, "run", "--policy", "teacher", "--teacher", str(empty), "--no-video")
    assert f"teacher file {empty}" in line


@pytest.mark.parametrize("model, message", [
    (ThesisCNN(input_size=0), "recorded input size 0 is not an integer"),
    (ThesisCNN(input_size=-3), "recorded input size -3 is not an integer"),
    (ConvRNN(input_size=0), "recorded input size 0 is not an integer"),
])
def test_weights_with_no_input_size_are_refused(tmp_path, model, message):
    path = tmp_path / "w.npz"
    save_npz(model, path)
    with pytest.raises(ValueError, match=message):
        load_npz(path)


def test_weights_with_non_finite_values_or_a_too_small_convrnn_are_refused(tmp_path):
    with np.load(shipped_weights("marker")) as f:
        arrays = dict(f)
    path = tmp_path / "nan.npz"
    np.savez(path, **dict(arrays, **{"fc1.weight": np.full_like(arrays["fc1.weight"], np.nan)}))
    with pytest.raises(ValueError, match="non-finite values in fc1.weight"):
        load_npz(path)
    from lwr_control.policies.convrnn import ConvRNNForcing

    small = tmp_path / "small.npz"
    save_npz(ConvRNN(input_size=10), small)
    (tmp_path / "small.probe.npz").write_bytes(SHIPPED_CONVRNN.with_suffix(".probe.npz").read_bytes())
    with pytest.raises(ValueError, match="input size 10 is too small"):
        ConvRNNForcing(small)


def write_motion(folder, sidecar=None, rows=5):
    folder.mkdir()
    data = np.zeros((rows, 15))
    data[:, 0] = np.linspace(1.0, 0.9, rows)
    np.savetxt(folder / "data.txt", data, delimiter=",")
    if sidecar is not None:
        (folder / "motion.json").write_text(sidecar)
    return folder


@pytest.mark.parametrize("sidecar, message", [
    ('{"camera_fps": 0}', "field 'camera_fps' must be a positive number"),
    ('{"camera_fps": "fast"}', "field 'camera_fps' must be a positive number"),
    ('{"trash_pixels": [[1, 2], [3, 4]]}', "field 'trash_pixels' must hold one finite"),
    ('{"trash_pixels": [[1, 2, 3]]}', "field 'trash_pixels' must hold one finite"),
    ('{"trash_pixels": "none"}', "field 'trash_pixels' must hold one finite"),
    ('{"object": 3}', "field 'object' must be a string"),
    ('{"scenery": {"lights": []}}', "field 'scenery' is not a recorded scenery"),
    ('{"scenery": 5}', "field 'scenery' is not a recorded scenery"),
    ('[1, 2]', "not a JSON object"),
    ('{"camera_fps": 30', "not valid JSON"),
])
def test_a_bad_motion_json_is_named_with_its_field(tmp_path, sidecar, message):
    motion = write_motion(tmp_path / "m", sidecar)
    with pytest.raises(ValueError, match=message) as info:
        read_motion(motion, check_images=False)
    assert str(motion / "motion.json") in str(info.value)


def test_a_data_txt_that_is_not_text_is_named(tmp_path):
    motion = write_motion(tmp_path / "m")
    (motion / "data.txt").write_bytes(b"\x80\x81\xff")
    with pytest.raises(ValueError, match="data.txt: not a text file"):
        read_motion(motion, check_images=False)


@pytest.mark.parametrize("times, message", [
    ([0.0, 0.0, 0.0], "line 3: time 0 s does not follow 0 s"),
    ([0.0, 0.1, 0.05], "line 4: time 0.05 s does not follow 0.1 s"),
    ([-1.0, 0.0, 0.1], "line 2: time -1 s outside"),
    ([0.0, 0.1, 1e12], "line 4: time 1e\\+12 s outside"),
    ([0.0, float("nan"), 0.2], "line 3: non-finite value"),
])
def test_a_log_with_a_bad_time_column_is_named_by_its_line(tmp_path, times, message):
    path = tmp_path / "log.csv"
    path.write_text(LOG_HEADER + "\n" + "".join(f"{t},0,0,0,0,0,0,0,0.6,0\n" for t in times))
    with pytest.raises(ValueError, match=message):
        load_joint_path(path)


def test_the_log_of_a_crashed_run_replays_without_the_row_it_was_cut_in(tmp_path):
    rows = "".join(f"{t},0,0,0,0,0,0,0,0.6,0\r\n" for t in (0.0, 0.002, 0.004))
    path = tmp_path / "log.csv.partial"
    path.write_text(LOG_HEADER + "\r\n" + rows + "0.006,0,0,0.1", newline="")
    times, q, trash, rate = load_joint_path(path)
    assert list(times) == [0.0, 0.002, 0.004] and trash.tolist() == [0.6, 0.0]
    (tmp_path / "log.csv").write_text(LOG_HEADER + "\n" + rows + "0.006,0,0,0.1")
    with pytest.raises(ValueError, match="line 5: malformed row"):   # a finished log is not cut
        load_joint_path(tmp_path / "log.csv")


def test_replay_of_a_motion_with_a_zero_frame_rate_is_one_line(tmp_path, capsys):
    motion = write_motion(tmp_path / "m", '{"camera_fps": 0}')
    assert "field 'camera_fps'" in error_line(capsys, "replay", str(motion))


def test_json_output_turns_non_finite_numbers_into_null(capsys):
    print_json({"a": float("nan"), "b": [1.5, float("inf"), (float("-inf"),)], "c": "nan"})

    def refuse(constant):
        raise AssertionError(f"{constant} is not JSON")

    assert json.loads(capsys.readouterr().out, parse_constant=refuse) == {"a": None, "b": [1.5, None, [None]],
                                                                          "c": "nan"}


def test_a_refused_file_operation_is_one_line(capsys, monkeypatch):
    def refuse(args):
        raise PermissionError(13, "Permission denied", "/somewhere/log.csv")

    monkeypatch.setattr(cli.command_module("stop"), "run", refuse)
    assert cli.main(["stop"]) == 1
    assert capsys.readouterr().err.strip() == "lwr stop: error: [Errno 13] Permission denied: '/somewhere/log.csv'"


def test_a_reader_that_leaves_is_no_error(capsys, monkeypatch):
    def closed(args):  # what print raises when stdout's reader left, e.g. `lwr ik --list-robots | head -1`
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli.command_module("stop"), "run", closed)
    monkeypatch.setattr(sys, "stdout", sys.stdout)   # main drops the closed stdout; this puts it back
    assert cli.main(["stop"]) == 0
    assert capsys.readouterr().err == ""


def test_a_file_of_another_kind_as_teacher_or_weights_is_named_as_not_an_npz(tmp_path, capsys):
    png = tmp_path / "photo.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    line = error_line(capsys, "run", "--policy", "teacher", "--teacher", str(png), "--no-video")
    assert line.endswith(f"teacher file {png}: not an .npz archive (a teacher file is written by 'lwr teach')")
    line = error_line(capsys, "run", "--weights", str(png), "--no-video", "--out", str(tmp_path / "r"))
    assert f"{png}: not an .npz archive (weights are written by 'lwr train')" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photo.png"]


def test_an_arm_of_fewer_than_two_joints_is_one_line(tmp_path, capsys):
    one = tmp_path / "one.urdf"
    one.write_text('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
                   '<child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                   '</joint></robot>')
    none = tmp_path / "none.urdf"
    none.write_text('<robot name="r"><link name="a"/></robot>')
    for path, frame, joints in ((one, "b", 1), (none, "a", 0)):
        line = error_line(capsys, "ik", "--urdf", str(path), "--frame", frame, "--target", "0.3", "0", "0.3", "0", "0", "0")
        assert f"URDF {path}: {joints} moving joint(s); an arm needs at least 2" in line


def test_a_replay_whose_trash_starts_on_the_base_is_one_line(tmp_path, capsys):
    path = tmp_path / "log.csv"
    path.write_text(LOG_HEADER + "\n" + "".join(f"{t},0,0,0,0,0,0,0,0.01,0\n" for t in (0.0, 0.1, 0.2)))
    assert "its trash start (0.010, 0.000) m overlaps the arm's base" in error_line(capsys, "replay", str(path))


def test_a_replay_too_long_or_starting_outside_the_joint_limits_is_one_line_naming_the_file(tmp_path, capsys):
    long = tmp_path / "long.csv"
    long.write_text(LOG_HEADER + "\n" + "".join(f"{t},0,0,0,0,0,0,0,0.55,0\n" for t in (0.0, 3600.0)))
    assert f"{long}: the recording spans 3600 s; a replay lasts at most 3599.998 s" in error_line(capsys, "replay",
                                                                                              str(long))
    bent = tmp_path / "bent.csv"
    bent.write_text(LOG_HEADER + "\n" + "".join(f"{t},5,0,0,0,0,0,0,0.55,0\n" for t in (0.0, 0.1, 0.2)))
    line = error_line(capsys, "replay", str(bent))
    assert line.startswith(f"lwr replay: error: {bent}: its first joint angles: ") and "joints [0]" in line, line
    wild = tmp_path / "wild.csv"   # a later sample no arm reaches (it overflowed the interpolation)
    wild.write_text(LOG_HEADER + "\n" + "".join(f"{t},0,{q},0,0,0,0,0,0.55,0\n" for t, q in ((0.0, 0), (0.1, 1e308))))
    assert f"{wild}: its sample at 0.1 s puts joints [1] outside the arm's limits" in error_line(capsys, "replay",
                                                                                               str(wild))
