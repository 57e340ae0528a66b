"""Before the arm moves: the camera check (its pose estimate, `lwr camera-check`, `lwr run`'s refusal)
and the activation check (the perception must hold the trash before the motion)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.episode import Stack
from lwr_control.episode.activation import held_position
from lwr_control.policies import Percept
from lwr_control.world import SweepWorld
from lwr_control.world.camera import Camera
from lwr_control.world.camera_check import CheckLimits, check_camera, pose_features
from perception import to_normalized
from perception.camera_pose import estimate_offset


@pytest.fixture(scope="module")
def stack():
    s = Stack()
    yield s
    s.close()


def test_the_estimate_recovers_known_offsets_well_within_the_limits(stack):
    rng = np.random.default_rng(7)
    for _ in range(3):
        offset = np.r_[rng.uniform(-0.03, 0.03, 3), rng.uniform(-3.0, 3.0, 3)]
        world = SweepWorld("marker", layout=stack.layout, camera=Camera(offset=tuple(offset)))
        try:
            world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
            estimate = estimate_offset(world.render(), *pose_features(world))
        finally:
            world.close()
        error = np.abs(estimate.offset - offset)
        assert np.all(error[:3] < 0.005) and np.all(error[3:] < 0.3), (offset, estimate.offset)
        assert estimate.residuals_px["marker"] < 0.5 and len(estimate.points) == 3, estimate


def test_no_marker_in_view_is_a_failed_check(stack, monkeypatch):
    world = stack.world("marker")
    monkeypatch.setattr(world, "render", lambda: np.full((480, 640, 3), 128, np.uint8))
    result = check_camera(world, stack.q_home, stack.layout.region_point(0.5, 0.5))
    assert not result["within"] and result["offset"] is None and "base marker is not found" in result["reason"]


@pytest.mark.parametrize("limits", [(0.0, 1.0), (0.06, 1.0), (0.01, 0.0), (0.01, 6.0), (float("nan"), 1.0)])
def test_the_limits_cannot_be_switched_off(limits):
    with pytest.raises(ValueError, match="limit must lie in"):
        CheckLimits(*limits)


@pytest.mark.parametrize("offset, status", [
    (None, 0),
    (["0.01", "0.01", "0.01", "1", "1", "1"], 0),
    (["0.03", "0", "0", "0", "0", "0"], 3),      # sideways
    (["0", "0.03", "0", "0", "0", "0"], 3),      # up/down in the image
    (["0", "0", "0", "0", "3", "0"], 3),         # a 3 degree turn
])
def test_camera_check_passes_the_calibrated_camera_and_refuses_a_moved_one(offset, status, capsys):
    args = ["camera-check", "--json"] + (["--camera-offset", *offset] if offset else [])
    assert main(args) == status
    out, err = capsys.readouterr()
    result = json.loads(out)
    assert result["within"] == (status == 0) and set(result["limits"]) >= {"shift_m", "turn_deg"}
    assert all(rms < 1.0 for rms in result["residuals_px"].values()), result
    if offset:
        assert np.allclose(result["offset"], np.array(offset, dtype=float), atol=[0.005] * 3 + [0.3] * 3)
    if status:
        assert err.count("\n") == 1 and "camera check: the camera is off its calibrated pose" in err


def test_camera_check_limits_are_bounded_options(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["camera-check", "--max-shift", "0.2"])
    assert exc.value.code == 2 and "--max-shift: must be at most 0.05" in capsys.readouterr().err


def test_camera_check_looks_for_the_table_edges_of_config(tmp_path, capsys):
    (tmp_path / "table.toml").write_text("[scene]\ntable_max = [0.95, 0.75]\n")   # the far edge 10 cm shorter
    results = []
    for extra in ([], ["--config", str(tmp_path / "table.toml")]):
        assert main(["camera-check", "--json", *extra]) == 0
        results.append(json.loads(capsys.readouterr().out))
    shipped, configured = results
    assert configured["within"] and configured["residuals_px"]["table far edge"] < 1.0, configured
    assert configured["points"]["table far edge"] < shipped["points"]["table far edge"]


def lwr(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "lwr_control.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(autouse=True)
def private_stop_button(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))


def test_run_refuses_to_move_with_a_moved_camera_and_moves_when_told_to_skip(tmp_path):
    out = tmp_path / "refused"
    r = lwr("run", "--camera-offset", "0.03", "0", "0", "0", "0", "0", "--json", "--no-video", "--out", str(out))
    assert r.returncode == 3, r.stderr
    summary = json.loads(r.stdout)
    assert summary["refused"] and "dx +0.03" in summary["reason"] and not summary["camera_check"]["within"]
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert json.loads((out / "summary.json").read_text()) == summary
    moved = tmp_path / "moved"
    r = lwr("run", "--camera-offset", "0.03", "0", "0", "0", "0", "0", "--skip-camera-check", "--policy", "straight",
            "--duration", "1", "--json", "--no-video", "--out", str(moved))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert not summary["refused"] and (moved / "log.csv").is_file() and summary["sim_time_s"] == pytest.approx(1.0)


def test_held_position_needs_consecutive_confident_frames_that_stay_put():
    def percepts(uvs):
        answers = iter(None if uv is None else Percept(to_normalized(np.array(uv, dtype=float)), 0.9) for uv in uvs)
        return lambda frame: next(answers)

    held = [(300.0, 200.0)] * 5
    assert held_position(percepts(held), range(5)) is None
    assert held_position(percepts([None, *held]), range(6)) is None
    broken = [(300.0, 200.0)] * 4 + [None] + [(300.0, 200.0)] * 4
    assert "confident in 8 of 9 frames" in held_position(percepts(broken), range(9))
    wandering = [(300.0 + 3 * k, 200.0) for k in range(10)]
    assert held_position(percepts(wandering), range(10)) is not None


def test_a_perception_that_is_never_confident_refuses_the_motion(tmp_path):
    """An untrained network is never confident: the run is refused, the arm never leaves home."""
    from perception.models import ThesisCNN
    from perception.weights import save_npz

    weights = tmp_path / "untrained.npz"
    save_npz(ThesisCNN(input_size=48, seed=2), weights)
    r = lwr("run", "--weights", str(weights), "--skip-camera-check", "--json", "--no-video",
            "--out", str(tmp_path / "run"))
    assert r.returncode == 3, r.stderr
    summary = json.loads(r.stdout)
    assert summary["refused"] and summary["reason"].startswith("activation: the perception did not hold")
    assert summary["stop_reason"] == summary["reason"] and summary["sim_time_s"] < 0.05
    home = Stack().layout.home[:2]
    assert np.hypot(*(np.array(summary["tool_final"][:2]) - home)) < 1e-3 and summary["following_error"]["max_rad"] < 1e-3


@pytest.mark.slow
def test_the_estimate_holds_over_thirty_random_scenes(stack):
    """Random tables, lights, image effects and distractors (world/scenery.py), the camera moved by up
    to 3 cm and 3 deg per axis at the nominal focal length: the estimate stays within a third of the
    default limits."""
    from dataclasses import replace

    from lwr_control.world.scenery import draw_scenery

    rng = np.random.default_rng(11)
    errors = []
    for k in range(30):
        offset = np.r_[rng.uniform(-0.03, 0.03, 3), rng.uniform(-3.0, 3.0, 3)]
        scenery = replace(draw_scenery(100 + k, stack.layout, distractors=k % 3), camera_offset=tuple(offset),
                          focal_scale=1.0)
        world = stack.world("marker", scenery)
        world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
        estimate = estimate_offset(world.render(), *pose_features(world))
        errors.append(np.abs(estimate.offset - offset))
    worst = np.max(errors, axis=0)
    print(f"\nlargest error over 30 random scenes: {np.round(worst, 4)} (dx dy dz m, droll dpitch dyaw deg)")
    assert np.all(worst[:3] < 0.005) and np.all(worst[3:] < 0.5), worst
