"""`lwr run --rerun FILE.rrd`: a recording that rerun's own reader opens, holding the arm, the camera,
the forcing and the gate; and the mistakes around it, each one line."""
import csv
import json
import sys
from collections import Counter

import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.ik import IK
from lwr_control.robot import JOINT_NAMES, LWR_URDF

DURATION, STOP_AT = 0.6, 0.2


@pytest.fixture(autouse=True)
def private_stop_button(tmp_path, monkeypatch):
    """The run's stop button in a folder of its own (as test_cli.py does)."""
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))


def run(tmp_path, *extra):
    """A short `lwr run` of the CNN (the stop button pressed at STOP_AT ends it at standstill)."""
    return main(["run", "--duration", str(DURATION), "--fault", f"stop-button@{STOP_AT}", "--skip-camera-check",
                 "--no-video", "--json", "--out", str(tmp_path / "run"), *extra])


def read(path):
    """Rows per entity path, the timelines used, and the record batches of the transforms and the gate."""
    rr = pytest.importorskip("rerun")
    rows, timelines, batches = Counter(), set(), {}
    for chunk in rr.chunk.RrdReader(path).stream():
        rows[chunk.entity_path] += chunk.num_rows
        timelines.update(chunk.timeline_names)
        if chunk.entity_path in ("/arm/joints", "/tf_static", "/gate/status", "/gate/stops"):
            batches.setdefault(chunk.entity_path, []).extend(chunk.to_record_batch().to_pylist())
    return rows, timelines, batches


def transform(row):
    """The 4x4 pose of a Transform3D row (its quaternion is x, y, z, w)."""
    x, y, z, w = np.asarray(row["Transform3D:quaternion"][0]) / np.linalg.norm(row["Transform3D:quaternion"][0])
    pose = np.eye(4)
    pose[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    pose[:3, 3] = row["Transform3D:translation"][0]
    return pose


def tool_positions(batches):
    """The tool's position at each logged tick, composed from the recording's transforms as the viewer
    does: the logged joint transforms over the URDF's static ones (tf_static), base to tool."""
    static = {r["Transform3D:child_frame"][0]: transform(r) for r in batches["/tf_static"]}
    by_tick = {}
    for r in batches["/arm/joints"]:
        by_tick.setdefault(r["tick"], dict(static))[r["Transform3D:child_frame"][0]] = transform(r)
    chain = [f"lwr_link_{i}" for i in range(1, 8)] + ["flange", "sweeper", "tool"]
    return {tick: np.linalg.multi_dot([poses[link] for link in chain])[:3, 3] for tick, poses in by_tick.items()}


def test_run_writes_a_recording_that_rerun_reads(tmp_path, capsys):
    pytest.importorskip("rerun")
    rrd = tmp_path / "rec" / "episode.rrd"
    assert run(tmp_path, "--rerun", str(rrd)) == 0
    n_ticks = round(json.loads(capsys.readouterr().out)["sim_time_s"] / 0.002)   # to the stop's standstill
    assert [p.name for p in rrd.parent.iterdir()] == ["episode.rrd"]   # no partial file left
    rows, timelines, batches = read(rrd)
    assert {"sim_time", "tick"} <= timelines and not {"log_time", "log_tick"} & timelines

    links = {p.split("/")[4] for p in rows if p.startswith("/arm/lwr4plus/visual_geometries/")}
    assert {"lwr_base_link", *(f"lwr_link_{i}" for i in range(1, 8)), "sweeper"} <= links
    assert rows["/arm/joints"] == len(JOINT_NAMES) * -(-n_ticks // 10) and rows["/trash"] == -(-n_ticks // 10)
    frames = n_ticks * 0.002 * 30
    assert frames - 1 <= rows["/camera/image"] == rows["/camera/image/true"] <= frames + 1
    before_stop = STOP_AT * 30 + 1   # the camera ticks up to the stop's
    assert before_stop - 2 <= rows["/camera/image/predicted"] <= before_stop
    for term in ("x", "y", "yaw"):
        assert rows[f"/forcing/{term}/policy"] == rows[f"/forcing/{term}/teacher"] == before_stop

    assert [r["TextLog:text"][0] for r in batches["/gate/status"]] == ["ok", "stopping (stop)", "stopped (stop)"]
    taken, standstill = (r["TextLog:text"][0] for r in batches["/gate/stops"])
    assert taken == "controlled stop taken (stop)" and standstill.endswith("stop button (injected fault)")

    # the recorded arm is the simulated one: the tool where Pinocchio puts it for the logged joint angles
    with open(tmp_path / "run" / "log.csv") as f:
        q = [[float(r[f"q{i}"]) for i in range(1, 8)] for r in csv.DictReader(f)]
    ik = IK.from_urdf(LWR_URDF)
    recorded = tool_positions(batches)
    moved = [np.linalg.norm(recorded[k] - recorded[0]) for k in recorded]
    assert max(moved) > 0.005
    for tick, position in recorded.items():   # log row k + 1 holds the angles measured after tick k
        assert np.allclose(position, ik.position(q[tick + 1]), atol=1e-5), tick


def test_an_existing_recording_is_refused_unless_overwritten(tmp_path, capsys):
    pytest.importorskip("rerun")
    rrd = tmp_path / "episode.rrd"
    rrd.write_text("old")
    assert run(tmp_path, "--rerun", str(rrd)) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"lwr run: error: --rerun {rrd} exists; use --overwrite to replace it"
    assert rrd.read_text() == "old" and not (tmp_path / "run").exists()


@pytest.mark.parametrize("name", ["episode.txt", "episode"])
def test_a_recording_needs_the_rrd_suffix(tmp_path, capsys, name):
    assert run(tmp_path, "--rerun", str(tmp_path / name)) == 2
    assert "--rerun" in capsys.readouterr().err and not (tmp_path / "run").exists()


def test_without_rerun_installed_the_extra_is_named(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)   # what `import rerun` meets without the extra
    assert run(tmp_path, "--rerun", str(tmp_path / "episode.rrd")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'viewer'" in err[0] and "rerun-sdk" in err[0]
    assert not (tmp_path / "run").exists() and not (tmp_path / "episode.rrd").exists()
