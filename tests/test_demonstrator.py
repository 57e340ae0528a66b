"""The scripted demonstrator: from H round behind the trash, through it into the dustpan at G."""
import numpy as np
import pytest

from dmp import wrap
from lwr_control.config import SweepConfig
from lwr_control.policies.demonstrator import DemoTiming, sweep_demonstration, via_point
from lwr_control.episode import Stack
from lwr_control.ik import tool_pose
from lwr_control.episode.task import home_configuration
from lwr_control.world import Layout

DT = 0.002


@pytest.mark.parametrize("rel", [(0.0, 0.0), (1.0, 1.0), (0.3, 0.8)])
def test_path_starts_at_home_ends_at_the_goal_and_is_smooth(rel):
    layout = Layout()
    T = layout.region_point(*rel)
    t, X = sweep_demonstration(layout, T, 10.0, DT)
    assert np.allclose(X[0], layout.home) and np.allclose(X[-1, :2], layout.goal[:2])
    assert abs(wrap(X[-1, 2] - layout.goal[2])) < 1e-9
    v = np.diff(X, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    assert np.allclose(v[-100:], 0) and np.allclose(v[0], 0, atol=1e-6)   # rest to rest
    # continuous acceleration: a jump would be of the order of the peak acceleration (~0.3-1 per s^2)
    assert np.max(np.abs(np.diff(a, axis=0))) < 0.05


def test_via_point_lies_behind_the_trash_on_the_line_from_the_goal():
    layout = Layout()
    T = np.array(layout.region_point(0.5, 0.5))
    V, heading = via_point(layout, T, 0.09)
    G = np.array(layout.goal[:2])
    assert np.isclose(np.linalg.norm(V - T), 0.09)
    assert np.isclose(np.linalg.norm(V - G), np.linalg.norm(T - G) + 0.09)  # collinear, T between
    assert np.allclose([np.cos(heading), np.sin(heading)], (G - V) / np.linalg.norm(G - V))


def test_the_demonstration_needs_to_fit_the_duration():
    with pytest.raises(ValueError, match="needs"):
        sweep_demonstration(Layout(), (0.6, 0.0), 5.0, DT)
    with pytest.raises(ValueError, match="positive"):
        DemoTiming(push=0.0)


@pytest.mark.parametrize("rel", [(0.1, 0.9), (0.9, 0.1)])
def test_the_demonstration_sweeps_the_trash_into_the_dustpan(rel):
    stack = Stack(SweepConfig(video=False))
    summary = stack.run("demo", "marker", stack.layout.region_point(*rel))
    assert summary["success"] and summary["violations"] == 0 and summary["stop_reason"] is None


@pytest.mark.parametrize("rel", [(-0.5, -0.5), (-0.5, 1.5), (1.5, -0.5), (1.5, 1.5), (1.5, 0.5), (0.5, 1.5)])
def test_every_sweep_from_the_outside_ring_stays_within_the_arms_reach(lwr_ik, rel):
    """The ring of `--region outside` starts (half the region's size around it, corners included):
    the arm reaches the whole demonstrated path with the blade down, clear of its joint limits."""
    layout = Layout()
    q = home_configuration(lwr_ik, layout)
    _, X = sweep_demonstration(layout, layout.region_point(*rel), 8.0, DT)
    for x, y, yaw in X[::100]:
        q, info = lwr_ik.solve(tool_pose(x, y, yaw, layout.tool_height), q)
        assert info.converged, (rel, x, y)
        assert np.min(np.minimum(q - lwr_ik.q_min, lwr_ik.q_max - q)) > 0.05, (rel, x, y)
