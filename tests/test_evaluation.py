"""`lwr eval` and `lwr replay` as functions: seeded episodes, the JSON shape, tracking of a replay."""
import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import DEFAULT_TEACHER, Stack
from lwr_control.tools.evaluation import draw_episodes, draw_pushes, eval_settings, evaluate
from lwr_control.tools.replay import replay
from lwr_control.world import Layout
from lwr_control.world.scenery import SceneOptions


def test_the_seed_alone_fixes_the_episodes():
    a = draw_episodes(10, 3, ["marker", "sponge"], "outside", Layout())
    assert a == draw_episodes(10, 3, ["marker", "sponge"], "outside", Layout())
    assert a != draw_episodes(10, 4, ["marker", "sponge"], "outside", Layout())
    assert all(not Layout().in_region(*e.trash_xy) for e in a)
    assert {e.object_name for e in a} <= {"marker", "sponge"}


def test_evaluation_reports_success_safety_and_timing():
    result = evaluate("teacher", 2, seed=1, objects=["marker"], config=SweepConfig(video=False), workers=1)
    assert result["success_rate"] == 1.0 and len(result["episodes"]) == 2
    safety = result["safety"]
    assert {k: safety[k] for k in ("violations", "stops", "limit_interventions", "following_error_stops")} == {
        "violations": 0, "stops": 0, "limit_interventions": 0, "following_error_stops": 0}
    assert 0 < safety["max_following_error_rad"] < 0.005  # nominal tracking: ~1e-3 rad
    episode = result["episodes"][0]
    assert episode["inside_region"] and episode["final_distance_m"] < 0.08 and episode["stop_reason"] is None
    assert result["timing"]["wall_time_s"] > 0


def test_pushes_are_drawn_from_the_seed_without_changing_the_starts():
    calm = draw_episodes(20, 5, ["marker"], "inside", Layout())
    pushed = draw_episodes(20, 5, ["marker"], "inside", Layout(), disturb_rate=0.8)
    assert [e.trash_xy for e in calm] == [e.trash_xy for e in pushed]
    assert pushed == draw_episodes(20, 5, ["marker"], "inside", Layout(), disturb_rate=0.8)
    pushes = [d for e in pushed for d in e.disturbances]
    assert 10 < len(pushes) < 70  # 0.8 per second over 2.5 s: 2 per episode on average
    for d in pushes:
        assert 0.5 <= d.t <= 3.0 and 0.03 <= (d.dx ** 2 + d.dy ** 2) ** 0.5 <= 0.06
    with pytest.raises(ValueError, match="--disturb-rate"):
        draw_episodes(1, 0, ["marker"], "inside", Layout(), disturb_rate=-1.0)


def test_a_start_beyond_the_pushes_bounds_is_pushed_and_a_region_too_small_for_a_push_is_named():
    # seed 588's first outside start lies near a corner of the ring, where no push reaches the
    # bounds; the drawing used to loop for ever on it
    rel = np.array(draw_episodes(1, 588, ["marker"], "outside", Layout())[0].trash_rel)
    assert np.all(rel > 1.25)
    pushes = draw_pushes(np.random.default_rng(0), 5.0, rel, Layout())
    size = np.subtract(Layout().region_max, Layout().region_min)
    ends = rel + np.cumsum([np.array([d.dx, d.dy]) / size for d in pushes], axis=0)
    assert len(pushes) > 5 and np.all(ends >= -0.25) and np.all(ends <= rel)   # never carried farther off
    # a folder of the pushes drawn before the bounds grew is not resumed with these
    def settings(region, rate):
        return eval_settings("straight", 1, 0, ["marker"], region, SweepConfig(video=False), DEFAULT_TEACHER, None,
                             rate, SceneOptions(), "teleport")
    assert settings("outside", 0.5)["push_bounds"] == "grown to hold the start"
    assert "push_bounds" not in settings("inside", 0.5) and "push_bounds" not in settings("outside", 0.0)
    tiny = Layout(region_min=(0.5, 0.0), region_max=(0.501, 0.001))
    with pytest.raises(ValueError, match="--disturb-rate: a start region of 0.001 x 0.001 m is too small"):
        draw_episodes(20, 0, ["marker"], "inside", tiny, disturb_rate=2.0)


def test_a_pushed_episode_reports_its_pushes_and_the_teacher_follows():
    result = evaluate("teacher", 1, seed=2, objects=["marker"], config=SweepConfig(video=False), workers=1,
                      disturb_rate=0.8)
    episode = result["episodes"][0]
    assert result["disturbed_episodes"] == 1 and episode["disturbances"], episode
    assert episode["success"] and episode["violations"] == 0
    assert episode["pixel_error"] is None and len(episode["forcing_error"]) == 3


def test_straight_fails_where_the_teacher_succeeds():
    result = evaluate("straight", 2, seed=1, objects=["marker"], config=SweepConfig(video=False), workers=1)
    assert result["success_rate"] == 0.0


def test_unknown_policy_and_missing_teacher_are_reported(tmp_path):
    with pytest.raises(ValueError, match="unknown policy"):
        evaluate("oracle", 1, 0, ["marker"])
    with pytest.raises(ValueError, match="teacher file not found"):
        evaluate("teacher", 1, 0, ["marker"], teacher_path=tmp_path / "none.npz")


def test_a_run_log_replays_through_the_gate_within_millimetres(tmp_path):
    stack = Stack(SweepConfig(duration=4.0, video=False))
    stack.run("teacher", "marker", stack.layout.region_point(0.33, 0.55), out_dir=tmp_path / "run")
    report = replay(stack, tmp_path / "run" / "log.csv")
    assert report["tool_error_m"]["max"] < 0.005 and report["stop_reason"] is None
    with pytest.raises(ValueError, match="neither a recorded motion folder nor a log"):
        replay(stack, tmp_path / "nothing.csv")
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a run log"):
        replay(stack, tmp_path / "bad.csv")
