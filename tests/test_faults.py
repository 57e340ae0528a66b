"""Injected faults and disturbances in the closed loop: each fault ends in a controlled stop."""
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.events import Disturbance, Fault
from safety.checks import SLOWDOWN_S


@pytest.fixture(scope="module")
def stack():
    s = Stack(SweepConfig(video=False))
    yield s
    s.close()


@pytest.mark.parametrize("kind, reason", [
    ("camera-freeze", "watchdog: perception is"),
    ("perception-nan", "perception failed: non-finite"),
    ("perception-crash", "perception failed: perception crashed"),
    ("target-jump", "rate: target jumped"),
    ("stop-button", "stop button"),
    ("arm-blocked", "following-error: measured joints [0] lag"),
])
@pytest.mark.parametrize("policy", ["teacher", "cnn"])
def test_every_fault_ends_in_a_controlled_stop_without_violations(stack, kind, reason, policy):
    summary = stack.run(policy, "marker", stack.layout.region_point(0.33, 0.55), faults=[Fault(kind, 2.0)])
    assert summary["stop_reason"].startswith(reason), summary["stop_reason"]
    assert summary["violations"] == 0
    # an old perception first holds the arm still (the DMP's clock stops), then the stop latches
    hold = stack.config.gate.max_hold if kind == "camera-freeze" else 0.0
    assert 2.0 <= summary["stop"]["t_request_s"] <= 2.0 + stack.config.perception_timeout + hold + 0.04
    stop = summary["stop"]
    if kind == "camera-freeze":
        # at rest within the watchdog's slow-down window past its limit, held until the stop
        assert summary["held_s"] >= hold - SLOWDOWN_S and stop["max_distance_rad"] < 1e-9
    # as predicted from the limits and the state the stop was taken in (the first tick at or after it)
    assert stop["predicted_duration_s"] <= stop["duration_s"] <= stop["predicted_duration_s"] + 0.002 + 1e-9
    assert abs(stop["max_distance_rad"] - stop["predicted_max_distance_rad"]) < 1e-9
    assert summary["sim_time_s"] < 3.0 + hold           # the episode ends at standstill


@pytest.mark.parametrize("policy", ["teacher", "cnn"])
def test_a_disturbance_moves_the_trash_and_the_policy_follows_it(stack, policy):
    start = stack.layout.region_point(0.2, 0.2)
    summary = stack.run(policy, "marker", start, disturbances=[Disturbance(1.5, 0.06, 0.08)])
    assert summary["success"] and summary["violations"] == 0, summary


@pytest.mark.parametrize("policy", ["straight", "demo", "teacher", "cnn", "convrnn"])
def test_a_short_episode_of_every_policy_runs_clean(policy):
    duration = 8.0 if policy == "demo" else 1.5   # the scripted demonstration needs its whole motion
    short = Stack(SweepConfig(duration=duration, video=False))
    summary = short.run(policy, "marker", short.layout.region_point(0.5, 0.5))
    assert summary["stop_reason"] is None and summary["violations"] == 0 and summary["sim_time_s"] == duration
    assert summary["policy"] == policy
    short.close()


def test_the_stop_method_of_the_stack_presses_the_running_gate(stack):
    def press(k, n):
        if k == 1000:
            stack.stop("test button")
    summary = stack.run("teacher", "marker", stack.layout.region_point(0.33, 0.55), progress=press)
    assert summary["stop_reason"] == "test button" and summary["violations"] == 0


@pytest.mark.parametrize("spec, message", [("3:0.1", "T:DX:DY"), ("x:0:0", "not a number"), ("-1:0:0", ">= 0")])
def test_bad_disturbances_are_named(spec, message):
    with pytest.raises(ValueError, match=message):
        Disturbance.parse(spec)


@pytest.mark.parametrize("spec, message", [("camera-freeze", "KIND@T"), ("laser@1", "unknown fault kind"),
                                           ("stop-button@soon", "not a number")])
def test_bad_faults_are_named(spec, message):
    with pytest.raises(ValueError, match=message):
        Fault.parse(spec)
    assert Fault.parse("target-jump@2.5") == Fault("target-jump", 2.5)


@pytest.mark.parametrize("stage", ["after_frame", "after_step"])
def test_a_hook_that_fails_stops_the_arm_under_control_whatever_its_stage(stack, stage):
    from lwr_control.episode.stepper import Hook

    class Broken(Hook):
        def __init__(self):
            self.calls = 0

        def _maybe(self, episode, *args):
            self.calls += 1
            if episode.k * stack.config.control_dt >= 2.0:
                raise RuntimeError("hook broke")

    broken = Broken()
    setattr(broken, stage, broken._maybe)
    summary = stack.run("cnn", "marker", stack.layout.region_point(0.33, 0.55), hooks=[broken])
    assert summary["stop_reason"] == "Broken failed: hook broke" and summary["violations"] == 0
    assert 2.0 <= summary["stop"]["t_request_s"] <= 2.1 and summary["sim_time_s"] < 3.0


def test_a_hook_that_returns_no_target_pair_stops_the_arm_under_control(stack):
    from lwr_control.episode.stepper import Hook

    class Half(Hook):
        def before_command(self, episode, q_target, v_target):
            return q_target if episode.k == 1000 else (q_target, v_target)

    summary = stack.run("teacher", "marker", stack.layout.region_point(0.33, 0.55), hooks=[Half()])
    assert summary["stop_reason"].startswith("Half failed: ") and summary["violations"] == 0
    assert 2.0 <= summary["stop"]["t_request_s"] <= 2.01


def test_a_hook_that_fails_before_the_first_tick_keeps_the_arm_at_rest(stack):
    from lwr_control.episode.stepper import Hook

    class Early(Hook):
        def initialize_episode(self, episode):
            raise RuntimeError("no start")

    summary = stack.run("teacher", "marker", stack.layout.region_point(0.33, 0.55), hooks=[Early()])
    assert summary["stop_reason"] == "Early failed: no start" and summary["violations"] == 0
    assert summary["stop"]["t_request_s"] == 0.0 and summary["stop"]["max_distance_rad"] < 1e-9


def test_a_task_that_cannot_set_its_episode_up_raises_instead_of_running_one(stack, monkeypatch):
    from lwr_control.episode import stack as stack_module

    def no_world(self, episode):
        raise RuntimeError("no world")

    monkeypatch.setattr(stack_module.SweepTask, "initialize_episode", no_world)
    with pytest.raises(RuntimeError, match="no world"):   # not an episode in a world never reset
        stack.run("teacher", "marker", stack.layout.region_point(0.33, 0.55))


def test_a_stop_at_the_time_limit_brakes_to_standstill_before_the_episode_ends():
    short = Stack(SweepConfig(video=False, duration=2.0))
    summary = short.run("teacher", "marker", short.layout.region_point(0.33, 0.55),
                        faults=(Fault("stop-button", 1.99),))
    short.close()
    assert summary["stop"] is not None and summary["stop"]["duration_s"] > 0.0
    assert summary["violations"] == 0 and 2.0 < summary["sim_time_s"] < 2.0 + 5.0


def test_an_episode_that_raises_leaves_its_log_under_the_partial_name(stack, tmp_path, monkeypatch):
    from lwr_control.episode import stack as stack_module

    def crash(*args, recorder, **kwargs):
        recorder.row(list(range(len(recorder.columns))))
        raise KeyboardInterrupt

    monkeypatch.setattr(stack_module, "run_episode", crash)
    with pytest.raises(KeyboardInterrupt):
        stack.run("teacher", "marker", stack.layout.region_point(0.33, 0.55), out_dir=tmp_path / "run")
    lines = (tmp_path / "run" / "log.csv.partial").read_text().splitlines()
    assert lines[0].startswith("s,q1") and lines[1].startswith("0,1,2") and len(lines) == 2
    assert not (tmp_path / "run" / "log.csv").exists() and not (tmp_path / "run" / "summary.json").exists()
