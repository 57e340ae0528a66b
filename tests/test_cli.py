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
    (["ik", "--target", "nan", "0", "0.1", "0", "0", "0"], "non-finite"),
    (["ik", "--frame", "hand", "--target", "0.5", "0", "0.1", "0", "0", "0"], "frame 'hand'"),
    (["run", "--object", "banana", "--no-video"], "unknown object 'banana'"),
    (["run", "--trash-xy", "3", "0", "--no-video"], "off the table"),
    (["run", "--duration", "-1", "--no-video"], "duration"),
])
def test_user_mistakes_get_one_clear_line(args, message):
    r = lwr(*args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr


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
    assert not list(out.glob("*.partial*"))


def test_help_explains_every_command():
    r = lwr("--help")
    assert r.returncode == 0 and all(c in r.stdout for c in ("run", "ik", "bench"))
    assert "--trash-rel" in lwr("run", "--help").stdout
