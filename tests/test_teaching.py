"""The task-parameterized teacher: demonstrations on a grid, GMR over (s, T) -> F, the oracle policy."""
import numpy as np

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.tools.teaching import demo_starts, fit_teacher, record_demonstration
from lwr_control.world import Layout


def test_demo_starts_cover_the_region_and_a_margin_around_it():
    layout = Layout()
    starts = demo_starts(layout, per_side=5, margin=0.1)
    assert starts.shape == (25, 2)
    assert np.allclose(starts.min(axis=0), layout.region_point(-0.1, -0.1))
    assert np.allclose(starts.max(axis=0), layout.region_point(1.1, 1.1))


def test_the_shipped_teacher_reproduces_a_demonstration_it_was_fitted_on():
    stack = Stack(SweepConfig(video=False))
    start = demo_starts(stack.layout)[12]  # the grid's centre
    demo = record_demonstration(stack, start)
    F_teacher = stack.teacher().predict(demo.s, demo.trash)
    err = np.abs(F_teacher - demo.F).mean(axis=0)
    spread = demo.F.max(axis=0) - demo.F.min(axis=0)
    assert np.all(err < 0.1 * spread), (err, spread)


def test_the_teacher_sweeps_trash_it_has_not_seen_into_the_dustpan():
    stack = Stack(SweepConfig(video=False))
    rng = np.random.default_rng(11)
    for ab in rng.uniform(0, 1, size=(2, 2)):
        summary = stack.run("teacher", "marker", stack.layout.region_point(*ab))
        assert summary["success"] and summary["violations"] == 0, summary


def test_fitting_needs_successful_demonstrations():
    stack = Stack(SweepConfig(duration=10.0, video=False))
    demo = record_demonstration(stack, Layout().region_point(0.5, 0.5))
    demo.success = False
    try:
        fit_teacher([demo] * 3)
    except ValueError as exc:
        assert "0 of 3" in str(exc)
    else:
        raise AssertionError("fitting on failed demonstrations must be refused")
