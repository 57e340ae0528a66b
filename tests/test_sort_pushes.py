"""`lwr eval --task sort --disturb-rate R`: a person's pushes of the objects, R a second, drawn per
episode from the seed (lwr_control/sort/random_push.py), and the plan following it."""
from types import SimpleNamespace

import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.episode.stepper import Hook
from lwr_control.events import Disturbance
from lwr_control.policies import Observation
from lwr_control.sort.episodes import draw_episodes
from lwr_control.sort.evaluation import evaluate_sort
from lwr_control.sort.random_push import PushDraw, RandomPush, draw_sort_pushes
from lwr_control.sort.runner import run_sort
from lwr_control.sort.task import ASIDE_TIMING
from lwr_control.sort.teacher import SortTeacher, SortTeacherForcing
from lwr_control.world.sort_world import ON_TABLE

SPACING, DT = 0.12, 0.002


@pytest.fixture(scope="module")
def stack():
    s = Stack(SweepConfig(video=False))
    yield s
    s.close()


pytestmark = pytest.mark.usefixtures("private_stop_button")   # tests/conftest.py


def test_the_pushes_are_drawn_from_the_seed_at_r_per_second():
    draws = [draw_sort_pushes(1, i, 0.5, 3) for i in range(200)]
    assert draws == [draw_sort_pushes(1, i, 0.5, 3) for i in range(200)]   # same seed, same pushes
    assert draws != [draw_sort_pushes(2, i, 0.5, 3) for i in range(200)]
    # 0.5 pushes a second over 0.5 .. 3 x 8 s: 11.75 an episode on average
    assert 10.5 < np.mean([len(d) for d in draws]) < 13.0
    made = [d for ds in draws for d in ds]
    assert all(0.5 <= d.t <= 3 * 8.0 and 0 <= d.pick < 1 for d in made)
    assert all(list(ds) == sorted(ds, key=lambda d: d.t) for ds in draws)
    lengths = [np.hypot(*step) for d in made for step in d.steps]
    assert 0.03 <= min(lengths) and max(lengths) <= 0.06
    assert all(draw_sort_pushes(1, i, 0.0, 3) == () for i in range(50))
    with pytest.raises(ValueError, match="--disturb-rate must be a finite number >= 0"):
        draw_sort_pushes(1, 0, float("nan"), 3)


class Drawn(Exception):
    """Raised in place of running the episodes: their jobs are drawn."""


def test_the_episodes_do_not_depend_on_the_rate(monkeypatch):
    jobs = []

    def stream(run, js, config, workers, *paths):
        jobs.append(js)
        raise Drawn

    monkeypatch.setattr("lwr_control.tools.backends.stream_on_stacks", stream)
    for rate in (0.0, 1.0):
        with pytest.raises(Drawn):
            evaluate_sort(5, 3, ["paper_ball", "marker", "sponge"], 3, disturb_rate=rate)
    drawn = draw_episodes(5, 3, SweepConfig().sort, ["paper_ball", "marker", "sponge"], 3)
    for job_0, job_1, (names, starts) in zip(*jobs, drawn):
        assert job_0[1] == job_1[1] == names and np.array_equal(job_0[2], starts) and np.array_equal(job_1[2], starts)
        assert job_0[3] == () and len(job_1[3]) > 0


def fake_episode(xy, places=None, blade=(0.0, 0.0)):
    """What RandomPush reads of an episode: the objects' places and positions, the tool, may_rest."""
    xy = np.array(xy, dtype=float)
    places = places or [ON_TABLE] * len(xy)
    tool = np.eye(4)
    tool[:2, 3] = blade
    moves = []

    def move(i, dx, dy):
        moves.append((i, dx, dy))
        xy[i] += (dx, dy)

    world = SimpleNamespace(object_place=lambda i: places[i], tool_pose=lambda: tool, move_object=move,
                            object_positions=lambda: np.c_[xy, np.zeros(len(xy))])
    task = SimpleNamespace(may_rest=lambda p, r: 0.42 <= np.hypot(*p) <= 0.68)
    return SimpleNamespace(world=world, task=task), moves


def push_in(episode, draw, names=("paper_ball", "marker", "sponge")) -> dict:
    hook = RandomPush((draw,), names, SPACING, DT)
    hook.initialize_episode(episode)
    for k in range(int(draw.t / DT) + 2):
        hook.before_step(episode, k)
    return hook.summary(episode)


def test_a_push_moves_the_picked_object_on_the_table_to_an_allowed_place():
    xy = [(0.45, 0.0), (0.55, 0.05), (0.6, -0.06)]
    # the second object on the table: the first is in a pan already, so the picked one is the sponge
    episode, moves = fake_episode(xy, places=["paper", ON_TABLE, ON_TABLE])
    far, near_marker, ok = (0.3, 0.0), (-0.05, 0.05), (0.0, -0.04)
    s = push_in(episode, PushDraw(1.0, 0.6, (far, near_marker, ok)))
    assert moves == [(2, *ok)]
    assert s["disturbances"] == [[1.0, *ok, "sponge"]] and s["pushes_skipped"] == 0


def test_a_push_with_no_allowed_place_no_object_on_the_table_or_after_the_end_is_skipped():
    xy = [(0.45, 0.0), (0.55, 0.05), (0.6, -0.06)]
    episode, moves = fake_episode(xy, blade=(0.6, -0.1))
    s = push_in(episode, PushDraw(1.0, 0.9, ((0.0, -0.03), (0.3, 0.0))))  # under the blade; out of reach
    assert moves == [] and s["disturbances"] == [] and s["pushes_skipped"] == 1
    episode, moves = fake_episode(xy, places=["paper", "rest", "paper"])
    s = push_in(episode, PushDraw(1.0, 0.0, ((0.0, -0.04),)))
    assert moves == [] and s["pushes_skipped"] == 1
    hook = RandomPush((PushDraw(30.0, 0.0, ((0.0, -0.04),)),), ("paper_ball", "marker", "sponge"), SPACING, DT)
    hook.initialize_episode(episode)   # the episode ends before the push's time
    assert hook.summary(episode) == {"disturbances": [], "push_style": "teleport", "pushes_skipped": 1}


class Positions(Hook):
    """The objects' positions at every tick, after that tick's push."""

    def initialize_episode(self, episode):
        self.seen = []

    def before_step(self, episode, k):
        self.seen.append(episode.world.object_positions()[:, :2].copy())


@pytest.mark.parametrize("pick, step", [(0.0, (-0.12, 0.0)), (0.9, (0.0, -0.05))])
def test_the_plan_follows_a_push_of_the_swept_object_and_of_another(stack, pick, step):
    # the marker is swept first (its via point is nearest home); 0.0 picks it and moves it 12 cm
    # across its way to its pan (a sweep planned for its start misses it: seen with the teacher's
    # re-planning switched off), 0.9 picks the paper ball, waiting for its sweep, which the first
    # step would put beyond the blade's reach (0.35 m from the base): the second moves it
    names, starts = ("marker", "paper_ball"), [(0.6, 0.05), (0.46, -0.08)]
    seen = Positions()
    push = RandomPush((PushDraw(1.0, pick, ((-0.12, 0.0), (0.0, -0.05))),), names, SPACING, stack.config.control_dt)
    s = run_sort(stack, names, starts, policy="teacher", person=push, hooks=[seen])
    moved = names[int(pick * 2)]
    assert s["sweeps"][0]["object"] == "marker"
    assert s["disturbances"] == [[1.0, *step, moved]]
    k = int(round(1.0 / stack.config.control_dt))
    shift = seen.seen[k] - seen.seen[k - 1]
    assert np.allclose(shift[names.index(moved)], step, atol=1e-3)
    assert np.allclose(shift[1 - names.index(moved)], 0.0, atol=1e-3)
    assert all(o["outcome"] == "sorted" for o in s["objects"]) and s["violations"] == 0



def test_a_sweep_is_planned_anew_when_its_object_moves_and_a_push_aside_is_not(stack):
    teacher = SortTeacherForcing(SortTeacher(stack.config), stack.config.sort)
    start, goal, at = np.array([0.70, 0.0, np.pi]), np.array([0.55, -0.05, -1.2]), np.array([0.55, 0.05])
    moved = Observation(t=1.0, s=0.7, image=None, trash_xy=at + [0.05, 0.0])
    for follow in (True, False):
        teacher.begin_sweep(start, 0, at, goal, 0.0, ASIDE_TIMING, follow=follow)
        planned = teacher._F_of_s(0.7)
        assert np.allclose(teacher.forcing(moved), planned) != follow


def test_a_push_aside_whose_object_a_person_moves_on_the_way_ends_without_a_stop(stack):
    # an evaluation's episode (seed 2): the paper ball, between the sponge and the pan of the rest,
    # was pushed aside first; moved 5.7 cm while the blade approached it, its push planned anew for
    # the same end pose turned the blade by 2.3 rad in the push's last 0.2 s: a workspace stop. Since
    # the swept corridor is a rectangle (planner.in_path) the sponge is pushed aside first; it is moved
    names, starts = ("marker", "sponge", "paper_ball"), [(0.6165, 0.0722), (0.4704, 0.0403), (0.5751, -0.0780)]
    s = run_sort(stack, names, starts, policy="teacher", disturbances=[Disturbance(1.67, 0.057, 0.004, "sponge")])
    assert s["sweeps"][0]["object"] == "sponge" and s["sweeps"][0]["aside"]
    assert s["stop_reason"] is None and s["violations"] == 0
    assert all(o["outcome"] == "sorted" for o in s["objects"])
