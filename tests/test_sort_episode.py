"""The sort task in the simulator: a world of several objects and pans, and whole episodes with the
oracle (the sort teacher at the true positions), through the IK and the safety gate."""
import json

import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.events import Disturbance, Fault
from lwr_control.sort.config import pan_layout
from lwr_control.sort.runner import run_sort
from lwr_control.sort.task import ASIDE_TIMING, DESCENT_S, LIFT_DOWN, SortTask
from lwr_control.world.sort_world import ON_TABLE, SortWorld


@pytest.fixture(scope="module")
def stack():
    s = Stack(SweepConfig(video=False))
    yield s
    s.close()


pytestmark = pytest.mark.usefixtures("private_stop_button")   # tests/conftest.py


def test_the_world_holds_several_objects_and_judges_where_each_lies(stack):
    sort, layout = stack.config.sort, stack.layout
    pans = {c.name: pan_layout(layout, c) for c in sort.classes}
    world = SortWorld(["paper_ball", "bottle_cap", "sponge"], pans, layout)
    try:
        paper, rest = sort.classes
        world.reset_objects(stack.q_home, [(0.5, 0.0), (0.58, 0.05), paper.center])
        for _ in range(100):
            world.step(stack.q_home)
        assert [world.object_place(i) for i in range(3)] == [ON_TABLE, ON_TABLE, "paper"]
        world.select(1)
        assert np.allclose(world.trash_position()[:2], (0.58, 0.05), atol=1e-3)
        world.move_object(2, *(np.array(rest.center) - paper.center))  # a person carries it to the other pan
        assert world.object_place(2) == "rest" and world.target == 1
        with pytest.raises(ValueError, match="at most once"):
            SortWorld(["marker", "marker"], pans, layout)
    finally:
        world.close()


def test_the_blade_is_lifted_on_the_way_and_down_before_the_object():
    sort = SweepConfig().sort
    task = SortTask(sort, SweepConfig().scene, ["marker"], [(0.5, 0.0)])
    timing = task.timing
    lift = lambda tau: task.lift(tau, timing)  # noqa: E731
    assert lift(0.0) == 0.0 and lift(0.5 * timing.approach) == pytest.approx(sort.approach_lift)
    assert lift(0.7 * timing.approach) == pytest.approx(sort.approach_lift)  # still over the objects
    assert lift(0.95 * timing.approach) == pytest.approx(0.0, abs=1e-12)
    assert lift(timing.approach + 1.0) == 0.0  # the push slides at tool_height


def test_the_oracle_sorts_three_objects_in_the_default_scene(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(["run", "--task", "sort", "--objects", "paper_ball,bottle_cap,sponge", "--policy", "teacher",
               "--no-video", "--json", "--out", "run"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out == json.loads((tmp_path / "run" / "summary.json").read_text())
    assert [o["name"] for o in out["objects"]] == ["paper_ball", "bottle_cap", "sponge"]
    assert all(o["outcome"] == "sorted" for o in out["objects"])
    # an object may go along into its own pan with another's sweep, never swept as its own class
    assert all(o["class_predicted"] in (None, o["class_true"]) for o in out["objects"])
    assert out["all_sorted"] and out["violations"] == 0 and out["stop_reason"] is None
    assert all(t is None or t <= 12.0 for t in out["time_per_object_s"])


def test_the_oracle_parts_a_pair_at_the_near_edge_by_a_push_beside_the_blades_centre(stack):
    # no push centred on either object parts them (tests/test_sort_config.py): the marker is pushed
    # aside with the blade's centre beside it, then both are swept into their pans
    s = run_sort(stack, ["paper_ball", "marker"], [(0.424, 0.06), (0.443, -0.069)], policy="teacher")
    assert s["sweeps"][0]["object"] == "marker" and s["sweeps"][0]["aside"]
    assert all(o["outcome"] == "sorted" for o in s["objects"])
    assert s["violations"] == 0 and s["stop_reason"] is None


def test_the_blades_back_face_pushes_where_the_wrist_cannot_turn_its_front(stack):
    # the marker pushed aside along +x, half a turn from home: the wrist cannot turn the blade's front
    # there either way, and with it held at its limit the arm stopped (workspace; sort/wrist.py)
    s = run_sort(stack, ["marker", "paper_ball", "cardboard"], [(0.522, -0.078), (0.604, 0.014), (0.456, 0.037)],
                 policy="teacher")
    assert any(w["back_face"] for w in s["sweeps"])
    assert all(o["outcome"] == "sorted" for o in s["objects"])
    assert s["violations"] == 0 and s["stop_reason"] is None


def test_a_stop_stops_the_whole_task(stack):
    s = run_sort(stack, ["paper_ball", "marker"], [(0.45, 0.0), (0.6, 0.03)], policy="teacher", faults=[Fault("stop-button", 2.0)])
    assert "stop button" in s["stop_reason"] and s["violations"] == 0
    assert len(s["sweeps"]) == 1 and s["sim_time_s"] < 3.0   # no sweep after the stop, ended at standstill
    assert [o["outcome"] for o in s["objects"]] == ["on_table", "on_table"]
    assert sum(o["class_predicted"] is None for o in s["objects"]) == 1  # one never swept


def test_the_plan_follows_an_object_moved_on_the_way(stack):
    # 12 cm across the way to the pan: a sweep planned for the start misses it (seen: it stays on the table)
    s = run_sort(stack, ["cardboard"], [(0.5, 0.0)], policy="teacher", disturbances=[Disturbance(1.0, 0.12, -0.03, "cardboard")])
    assert s["objects"][0]["outcome"] == "sorted" and s["violations"] == 0
    assert s["disturbances"] == [[1.0, 0.12, -0.03, "cardboard"]]


def test_a_short_approach_comes_down_no_faster_than_a_sweep():
    # a push aside's 2.1 s approach came down in 0.42 s, too fast for the gate's limits (task.DESCENT_S)
    sort = SweepConfig().sort
    task = SortTask(sort, SweepConfig().scene, ["marker"], [(0.5, 0.0)])
    a = ASIDE_TIMING.approach
    end = sum(LIFT_DOWN) * a
    assert task.lift(end - DESCENT_S - 1e-6, ASIDE_TIMING) == pytest.approx(sort.approach_lift)
    assert 0.0 < task.lift(end - 0.5, ASIDE_TIMING) < sort.approach_lift - 1e-3  # coming down 0.5 s before its end
    assert task.lift(end, ASIDE_TIMING) == pytest.approx(0.0, abs=1e-12)
    assert LIFT_DOWN[1] * task.timing.approach == pytest.approx(DESCENT_S)  # a sweep's own descent is that long
