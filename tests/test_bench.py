"""`lwr bench`'s bookkeeping: the multiply-adds it compares perception with, and its target verdicts."""
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.tools.bench import TARGETS, conv_multiply_adds, targets_met


@pytest.fixture
def short_stack():
    """A factory of stacks whose episodes last `duration` s, closed after the test."""
    stacks = []

    def make(duration: float) -> Stack:
        stacks.append(Stack(SweepConfig(duration=duration, video=False)))
        return stacks[-1]

    yield make
    for stack in stacks:
        stack.close()


def test_conv_multiply_adds_of_the_thesis_cnn():
    from perception import ThesisCNN

    # 3x3 SAME convolutions 3->8->16->32 channels: H W 9 (3*8 + 8*16 + 16*32) = 239.04 M at 200x200
    assert conv_multiply_adds(ThesisCNN(input_size=200), 200) == 200 * 200 * 9 * (3 * 8 + 8 * 16 + 16 * 32)
    assert conv_multiply_adds(ThesisCNN(input_size=96), 96) == 96 * 96 * 9 * 664


def test_targets_are_judged_against_their_limits():
    result = {"tick_us": {"median": 0.9 * TARGETS["tick_median_us"], "p99": 1.5 * TARGETS["tick_p99_us"]},
              "realtime_factor": TARGETS["realtime_factor"], "perception_200_ms": {"median": 9.0},
              "realtime_factor_full_render": 0.5 * TARGETS["realtime_factor"],
              "tick_in_vision_episode_us": {"median": 100.0, "p99": 301.0}, "render_agreement_px": 0.2}
    verdicts = targets_met(result)
    assert {name: v["met"] for name, v in verdicts.items()} == {
        "tick_median_us": True, "tick_p99_us": False, "realtime_factor": True, "perception_200_median_ms": False,
        "realtime_factor_over_full_render": True, "vision_tick_p99_over_median": False, "render_agreement_px": True}
    assert verdicts["vision_tick_p99_over_median"]["value"] == 3.01
    assert verdicts["tick_p99_us"]["value"] == 1.5 * TARGETS["tick_p99_us"]


def test_the_control_tick_is_timed_over_a_whole_episode_without_camera(short_stack):
    from lwr_control.tools.bench import bench_control_tick

    tick = bench_control_tick(short_stack(0.2))
    assert tick["n"] == 100 and 0.0 < tick["median"] <= tick["p99"]


def test_the_network_finds_the_same_positions_on_the_crop_render_as_on_the_full_frame(short_stack):
    from lwr_control.tools.bench import bench_render_agreement

    agreement = bench_render_agreement(short_stack(0.5))
    assert agreement["frames"] == 3 * 15 and agreement["crop_resolution"] == 288
    assert agreement["mean_px"] <= TARGETS["render_agreement_px"], agreement


def test_the_episode_benchmark_accounts_for_its_wall_time(short_stack):
    from lwr_control.tools.bench import run_episode_benchmark

    episode = run_episode_benchmark(short_stack(0.5))
    seconds = episode["episode_seconds"]
    assert set(seconds) == {"render", "perception", "control", "physics", "rest"}
    assert min(seconds[p] for p in ("render", "perception", "control", "physics")) > 0
    assert sum(seconds.values()) == pytest.approx(episode["episode"]["wall_time_s"])
