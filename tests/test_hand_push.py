"""`--push-style hand`: a person's hand pushes the trash through contact, is seen doing it, and
never comes near the arm; the default teleport push is today's."""
import json
import subprocess
import sys

import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.episode.hand_pushes import VANISH_CLEARANCE
from lwr_control.episode.hand_stroke import outline_reach, plan_strokes
from lwr_control.episode.task import home_configuration
from lwr_control.events import Disturbance
from lwr_control.tools.evaluation import evaluate
from lwr_control.world import SweepWorld
from lwr_control.world.hand import PARK


@pytest.fixture(scope="module")
def world():
    w = SweepWorld("marker")
    yield w
    w.close()


@pytest.fixture(scope="module")
def q_home(world, lwr_ik):
    return home_configuration(lwr_ik, world.layout)


def _stroke_through(world, q_home, xy, stroke, frame_at=None, choice=0):
    """Reset with the trash at xy, drive the hand along its planned path (the `choice`-th, cyclic)
    while the arm holds its home pose; the trash's displacement, and the frame at `frame_at` s
    into the path if asked."""
    world.reset(q_home, xy)
    paths = plan_strokes(xy, stroke, outline_reach(world.spec, 0.0, stroke), world.layout)
    path = paths[choice % len(paths)]
    frame = None
    for k in range(int(np.ceil(path.duration / world.control_dt)) + 100):  # and 0.2 s to come to rest
        t = k * world.control_dt
        world.hand.set_pose(path.at(t), path.yaw) if t <= path.duration else world.hand.park()
        if frame_at is not None and abs(t - frame_at) < world.control_dt / 2:
            frame = world.render()
        world.step(q_home)
    return world.trash_position()[:2] - np.asarray(xy), frame


def test_the_hand_collides_with_the_trash_alone(world):
    m = world.physics.model
    trash = set(world._trash_geoms.tolist())
    for h in world.hand.geoms:
        for g in range(m.ngeom):
            meets = (m.geom_contype[h] & m.geom_conaffinity[g]) | (m.geom_contype[g] & m.geom_conaffinity[h])
            assert bool(meets) == (g in trash and h == world.hand.geoms[0]), (h, g)


def test_the_hand_pushes_the_trash_through_contact_by_about_its_stroke(world, q_home):
    rng = np.random.default_rng(5)
    for i in range(4):  # each with another of its paths: side, fingertips or heel, from either side
        xy = world.layout.region_point(*rng.uniform(0, 1, 2))
        angle, length = rng.uniform(0, 2 * np.pi), rng.uniform(0.03, 0.06)
        stroke = length * np.array([np.cos(angle), np.sin(angle)])
        moved, _ = _stroke_through(world, q_home, xy, stroke, choice=i)
        assert abs(np.hypot(*moved) - length) < 0.4 * length, (xy, stroke, moved)
        turn = np.degrees(np.arccos(moved @ stroke / (np.hypot(*moved) * length)))
        assert turn < 30, (xy, stroke, moved)


def test_the_hand_is_seen_while_it_strokes_and_not_when_idle(world, q_home, monkeypatch):
    xy, stroke = world.layout.region_point(0.5, 0.5), (0.0, -0.05)
    path = plan_strokes(xy, stroke, outline_reach(world.spec, 0.0, stroke), world.layout)[0]
    world.reset(q_home, xy)
    assert world.hand.parked
    idle = world.render()  # parked, the hand is left out of the scene
    left_out = world._renderer._scene.ngeom
    with monkeypatch.context() as patch:
        patch.setattr(type(world.hand), "parked", property(lambda hand: False))
        drawn = world.render()
        assert world._renderer._scene.ngeom == left_out + len(world.hand.geoms)
    assert np.array_equal(idle, drawn)  # drawn where it is parked, the hand is in no pixel
    for entering in plan_strokes(xy, stroke, outline_reach(world.spec, 0.0, stroke), world.layout):
        world.hand.set_pose(entering.at(0.0), entering.yaw)  # it comes into view from beyond the table's edge
        assert np.array_equal(world.render(), idle), entering.side
    world.hand.park()
    _, stroking = _stroke_through(world, q_home, xy, stroke, frame_at=path.stroke_end - 0.1)
    changed = np.any(stroking != idle, axis=2)
    assert changed.mean() > 0.01
    u, v = np.round(world.project(path.at(path.stroke_end - 0.1) + (0, 0, 0.02))).astype(int)
    assert changed[v - 3:v + 4, u - 3:u + 4].all()  # the hand is where it is drawn


def test_a_push_whose_path_meets_the_arm_is_skipped_and_counted():
    stack = Stack(SweepConfig(duration=0.3, video=False))
    home = np.array(stack.layout.home[:2])
    start = home + (0.0, -0.1)  # just before the blade at H: the hand would come down onto it
    summary = stack.run("straight", "marker", start, disturbances=[Disturbance(0.05, 0.0, -0.05)],
                        push_style="hand")
    (record,) = summary["pushes"]
    assert summary["pushes_skipped"] == 1 and record["outcome"] == "skipped", record
    assert np.hypot(*(np.array(summary["trash_final"]) - start)) < 2e-3  # nothing touched it
    assert np.allclose(stack.world("marker").hand.pose[0], PARK)
    assert summary["hand_arm_min_distance_m"] is None  # it never came out
    stack.close()


def test_the_default_push_is_the_teleport():
    stack = Stack(SweepConfig(duration=0.2, video=False))
    rows = []

    class Rows:
        wants_frames = False

        def frame(self, image, marks):
            pass

        def row(self, values):
            rows.append(values[10:12])  # the trash's x, y at each tick's start

    start = stack.layout.region_point(0.5, 0.5)
    summary = stack.run("straight", "marker", start, disturbances=[Disturbance(0.1, 0.03, -0.02)], recorder=Rows())
    jumps = np.diff(np.array(rows), axis=0)
    k = int(round(0.1 / stack.config.control_dt))
    np.testing.assert_allclose(jumps[k - 1], (0.03, -0.02), atol=1e-6)  # at its tick, at once
    assert np.abs(np.delete(jumps, k - 1, axis=0)).max() < 1e-4
    assert summary["push_style"] == "teleport" and summary["pushes_skipped"] == 0
    assert np.allclose(stack.world("marker").hand.pose[0], PARK)
    stack.close()


def test_a_teacher_sweep_with_a_hand_push_succeeds_and_keeps_the_hand_off_the_arm(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))  # a stop button of its own (see test_cli.py)
    r = subprocess.run([sys.executable, "-m", "lwr_control.cli", "run", "--policy", "teacher", "--disturb",
                        "1.5:0.04:0.02", "--push-style", "hand", "--no-video", "--json", "--out", str(tmp_path / "r")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["success"] and summary["violations"] == 0, summary
    (record,) = summary["pushes"]
    assert record["outcome"] == "pushed" and np.hypot(*record["moved"]) > 0.02, record
    assert summary["hand_arm_min_distance_m"] > VANISH_CLEARANCE
    written = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert written["push_style"] == "hand" and written["pushes_skipped"] == 0


def test_eval_reports_the_push_style_and_the_skipped_pushes_per_episode_and_in_all():
    result = evaluate("teacher", 1, seed=2, objects=["marker"], config=SweepConfig(duration=3.5, video=False),
                      workers=1, disturb_rate=0.8, push_style="hand")
    (episode,) = result["episodes"]
    assert result["push_style"] == "hand" and result["pushes"] == len(episode["disturbances"]) > 0
    assert result["pushes_skipped"] == episode["pushes_skipped"] >= 0
    with pytest.raises(ValueError, match="--push-style"):
        evaluate("teacher", 1, seed=2, objects=["marker"], push_style="magic")
