"""The `lwr` command line as a user meets it: JSON output, clear errors, no tracebacks."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import PANDA_URDF


def lwr(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "lwr_control.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(autouse=True)
def private_stop_button(tmp_path, monkeypatch):
    """Each test's `lwr run` and `lwr stop` meet in a folder of their own, never at the user's real stop button."""
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))


def test_ik_prints_one_json_object_for_the_lwr():
    r = lwr("ik", "--target", "0.6", "0.1", "0.006", str(np.pi), "0", "-1.2", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["info"]["converged"] and len(out["q"]) == 7


def test_ik_works_on_the_panda():
    r = lwr("ik", "--urdf", str(PANDA_URDF), "--frame", "panda_hand_tcp",
            "--target", "0.5", "0.0", "0.4", str(np.pi), "0", "0", "--json")
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["info"]["converged"], r.stdout + r.stderr


def test_ik_reports_an_unreachable_target_without_failing_loudly():
    r = lwr("ik", "--target", "3", "0", "0", "0", "0", "0", "--json")
    assert r.returncode == 1
    out = json.loads(r.stdout)
    assert not out["info"]["converged"] and all(np.isfinite(out["q"]))


@pytest.mark.parametrize("args, message", [
    (["ik", "--urdf", "/nonexistent.urdf", "--target", "0", "0", "0", "0", "0", "0"], "URDF not found"),
    (["ik", "--target", "nan", "0", "0.1", "0", "0", "0"], "argument --target: must be finite"),
    (["ik", "--frame", "hand", "--target", "0.5", "0", "0.1", "0", "0", "0"], "frame 'hand'"),
    (["run", "--object", "banana", "--no-video"], "unknown object 'banana'"),
    (["run", "--trash-xy", "3", "0", "--no-video"], "off the table"),
    (["run", "--duration", "-1", "--no-video"], "duration"),
    (["eval", "--shard", "3/2"], "lwr eval: error: argument --shard: '3/2'"),
    (["dataset", "generate", "--motions", "1", "--out", "unused", "--resume"], "lwr dataset generate: error: unrecognized arguments: --resume"),
    (["gallery", "make", "--objects", "spoon"], "lwr gallery make: error: argument --objects: unknown object 'spoon'"),
    (["eval", "--push-style", "flying"], "argument --push-style: invalid choice: 'flying'"),
])
def test_user_mistakes_get_one_clear_line(args, message):
    r = lwr(*args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "usage:" not in r.stderr, r.stderr   # argparse's usage block left out


def test_run_writes_video_log_and_summary(tmp_path):
    out = tmp_path / "run"
    r = lwr("run", "--duration", "1", "--trash-rel", "0.5", "0.5", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["success"] is False and summary["object"] == "marker"
    assert json.loads((out / "summary.json").read_text()) == summary
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    assert header[:15] == ["s"] + [f"q{i}" for i in range(1, 8)] + ["tool_x", "tool_y", "trash_x", "trash_y",
                                                                   "F1", "F2", "F3"]
    assert len((out / "log.csv").read_text().splitlines()) == 1 + 500
    assert (out / "episode.mp4").stat().st_size > 10_000
    assert (out / "forcing.png").stat().st_size > 10_000
    assert not list(out.glob("*.partial*"))
    # the cnn saw every frame but the last, still being rendered at the end: its pixel error against
    # the true image position, and timings
    assert summary["policy"] == "cnn" and 0 <= summary["pixel_error"]["vertical"] < 3.0
    assert len(summary["forcing_error"]) == 3
    assert summary["timing"]["perception_ms"]["n"] == 29 and summary["timing"]["tick_us"]["n"] == 500


def test_help_explains_every_command():
    r = lwr("--help")
    assert r.returncode == 0 and all(c in r.stdout for c in ("run", "ik", "bench"))
    assert "--trash-rel" in lwr("run", "--help").stdout


def start_run(tmp_path, *extra):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", "run", "--policy", "teacher", "--realtime",
                             "--no-video", "--duration", "8", "--out", str(out), "--json", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, out


def wait_for_log(out, timeout=60.0):
    import time

    t0 = time.time()
    while not (out / "log.csv.partial").exists():
        assert time.time() - t0 < timeout, "the run did not start"
        time.sleep(0.1)
    time.sleep(1.0)


def test_lwr_stop_presses_the_button_of_a_running_controller(tmp_path):
    proc, out = start_run(tmp_path)
    wait_for_log(out)
    r = lwr("stop", "--reason", "operator")
    stdout, stderr = proc.communicate(timeout=60)
    assert r.returncode == 0 and "acknowledged" in r.stdout
    summary = json.loads(stdout)
    assert summary["stop_reason"] == "operator" and summary["violations"] == 0
    stop = summary["stop"]
    assert stop["predicted_duration_s"] <= stop["duration_s"] <= stop["predicted_duration_s"] + 0.002 + 1e-9
    assert (out / "log.csv").exists() and not list(out.glob("*.partial*"))
    assert summary["sim_time_s"] < 6.0


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_a_signal_stops_under_control_and_completes_the_log(tmp_path, signame):
    import signal

    proc, out = start_run(tmp_path)
    wait_for_log(out)
    proc.send_signal(getattr(signal, signame))
    stdout, _ = proc.communicate(timeout=60)
    summary = json.loads(stdout)
    assert proc.returncode == 0 and summary["stop_reason"] == f"signal {signame}"
    assert summary["stop"]["duration_s"] <= summary["stop"]["predicted_duration_s"] + 0.002 + 1e-9
    header, *_, last = (out / "log.csv").read_text().splitlines()
    assert last.split(",")[header.split(",").index("status")] == "stopped"


def test_lwr_stop_without_a_controller_says_so():
    r = lwr("stop")
    assert r.returncode == 1 and "no running controller" in r.stderr


def test_a_fault_from_the_command_line_ends_in_a_controlled_stop(tmp_path):
    r = lwr("run", "--policy", "teacher", "--no-video", "--fault", "perception-crash@1.0", "--out",
            str(tmp_path / "f"), "--json")
    summary = json.loads(r.stdout)
    assert r.returncode == 0 and summary["stop_reason"].startswith("perception failed")
    assert summary["faults"] == ["perception-crash@1"] and summary["violations"] == 0


def test_eval_prints_one_json_object_with_the_contract_keys():
    r = lwr("eval", "--policy", "teacher", "--episodes", "2", "--seed", "3", "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert {"success_rate", "episodes", "safety"} <= set(result) and isinstance(result["safety"]["violations"], int)
    assert len(result["episodes"]) == 2


def test_dataset_generate_and_replay_from_the_command_line(tmp_path):
    r = lwr("dataset", "generate", "--motions", "1", "--object", "marker", "--out", str(tmp_path / "ds"),
            "--seed", "2", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frames"] == 300
    r = lwr("replay", str(tmp_path / "ds" / "motion_000"), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["tool_error_m"]["max"] < 0.02


def test_train_runs_the_stages_from_the_command_line_and_resumes(tmp_path):
    from lwr_control.config import SweepConfig
    from lwr_control.tools.datasets import generate

    generate(tmp_path / "ds", 3, "marker", seed=1, config=SweepConfig(duration=0.3, video=False), workers=1)
    args = ["train", "--data", str(tmp_path / "ds"), "--out", str(tmp_path / "tr"), "--input-size", "16",
            "--fc-epochs", "1", "--conv-epochs", "1", "--end-to-end-epochs", "1", "--n-validation", "1", "--json"]
    r = lwr(*args)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert (tmp_path / "tr" / "weights.npz").is_file() and (tmp_path / "tr" / "curves.png").is_file()
    assert {"position_px_u", "position_px_v"} <= set(report["metrics"])
    again = json.loads(lwr(*args).stdout)  # everything is done: nothing runs twice
    assert all(stage["epochs_run"] == 0 for stage in again["stages"].values()), again["stages"]
    bad = lwr("train", "--data", str(tmp_path / "ds"), "--out", str(tmp_path / "x"), "--stages", "warmup")
    assert bad.returncode == 2 and "unknown stage" in bad.stderr


def test_help_shows_every_default_once():
    r = lwr("eval", "--help")
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    assert "number of episodes, 1-1000000 (default: 20)" in text and "(default: 0)" in text
    assert "processes (default 2)" in text and "(default 2) (default" not in text
    assert "{cnn,convrnn,teacher,demo,straight}" in text  # the choices are the policies the stack knows


def test_teach_records_its_demonstrations_in_the_region_of_config(tmp_path, monkeypatch):
    from lwr_control import cli
    from lwr_control.tools import teaching

    class Asked(Exception):
        """Raised in place of the demonstrations, carrying what they would have been given."""

    def demonstrations(func, starts, config, **kwargs):   # what would run: the starts and the layout
        raise Asked(np.array(starts), config.scene)

    monkeypatch.setattr(teaching, "map_on_stacks", demonstrations)
    (tmp_path / "near.toml").write_text("[scene]\nregion_min = [0.46, -0.10]\nregion_max = [0.58, 0.12]\n")
    with pytest.raises(Asked) as asked:
        cli.main(["teach", "--config", str(tmp_path / "near.toml"), "--grid", "2", "--out", str(tmp_path / "t.npz")])
    starts, layout = asked.value.args
    assert layout.region_min == (0.46, -0.10) and layout.region_max == (0.58, 0.12)
    # a 2 x 2 grid over the region widened by a tenth of its size on every side
    assert np.allclose(sorted(set(np.round(starts[:, 0], 4))), [0.448, 0.592])
    assert np.allclose(sorted(set(np.round(starts[:, 1], 4))), [-0.122, 0.142])


def test_perceive_places_the_trash_in_the_region_of_config(tmp_path):
    (tmp_path / "near.toml").write_text("[scene]\nregion_min = [0.46, -0.10]\nregion_max = [0.58, 0.12]\n")
    frames = [json.loads(lwr("perceive", "--trash-rel", "0.5", "0.5", "--json", *extra).stdout)
              for extra in ([], ["--config", str(tmp_path / "near.toml")])]
    assert np.allclose(frames[0]["trash_xy"], [0.56, 0.01]) and np.allclose(frames[1]["trash_xy"], [0.52, 0.01])
    # the trash 4 cm nearer the base appears elsewhere in the frame, and the network finds it there
    assert np.hypot(*np.subtract(frames[0]["true_px"], frames[1]["true_px"])) > 3.0
    for frame in frames:
        assert np.hypot(*np.subtract(frame["pred_px"], frame["true_px"])) < 3.0 and frame["confidence"] > 0.5


@pytest.mark.parametrize("task", [["--policy", "straight", "--duration", "0.1", "--skip-camera-check"],
                                  ["--task", "sort", "--policy", "teacher", "--objects", "paper_ball,bottle_cap"]])
def test_a_stop_button_held_by_another_controller_leaves_the_earlier_run_as_it_was(tmp_path, task):
    from safety import StopServer

    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "log.csv").write_text("t\n0\n")
    (earlier / "summary.json").write_text("{}")
    with StopServer(on_stop=lambda reason: None):   # another controller of this user, listening
        r = lwr("run", *task, "--no-video", "--overwrite", "--out", str(earlier))
        fresh = lwr("run", *task, "--no-video", "--out", str(tmp_path / "new"))
    for result in (r, fresh):
        assert result.returncode == 2 and "another controller is listening" in result.stderr, result.stderr
        assert result.stderr.count("\n") == 1, result.stderr
    assert sorted(p.name for p in earlier.iterdir()) == ["log.csv", "summary.json"]
    assert not (tmp_path / "new").exists()
