"""sort/wrist.py: a sweep's blade turns the long way round only where the short way would wind the
wrist into its limit and the long way keeps it clear, at a speed the joint has; where neither way
does, the blade's back face pushes."""
import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode.task import NOMINAL_SEED
from lwr_control.ik import IK, tool_pose
from lwr_control.policies.demonstrator import DemoTiming, demonstration, turn_yaws
from lwr_control.robot import LWR_URDF
from lwr_control.sort.task import RETREAT_TIMING
from lwr_control.sort.teacher import SortTeacher
from lwr_control.sort.wrist import ROOM, Wrist

LIMIT, V_MAX = np.deg2rad(170.0), 3.21


def wrist(q: float) -> Wrist:
    return Wrist(q, -LIMIT, LIMIT, V_MAX)


def test_the_short_way_while_it_leaves_the_wrist_room():
    assert wrist(0.0).half_turns(0.0, -1.5, -1.7, approach=3.0) == 0
    near = wrist(LIMIT - ROOM - 1.75)   # the goal's -1.7 rad leaves it 0.05 rad of room
    assert near.beyond(0.0, turn_yaws(0.0, -1.5, -1.7)) == 0 and near.half_turns(0.0, -1.5, -1.7, approach=3.0) == 0


def test_the_long_way_round_when_the_short_way_meets_the_limit():
    # turning the blade by -1.5 rad turns the wrist by +1.5: from 2.6 rad past its 2.97 rad limit
    w = wrist(2.6)
    assert w.beyond(0.0, turn_yaws(0.0, -1.5, -1.7)) > 0
    assert w.half_turns(0.0, -1.5, -1.7, approach=3.0) == 2
    assert w.beyond(0.0, turn_yaws(0.0, -1.5, -1.7, 2)) == 0
    assert wrist(-2.6).half_turns(0.0, 1.5, 1.7, approach=3.0) == -2


@pytest.mark.parametrize("q, approach", [(2.6, 2.1), (1.5, 3.0)])
def test_the_back_face_where_the_long_way_is_too_fast_or_no_better(q, approach):
    # 4.8 rad in a 2.1 s min-jerk approach peaks at 4.3 rad/s, above the joint's 3.21; from 1.5 rad
    # the short way ends at 3.2 and the long way at -3.3 rad: both beyond. Half a turn the short
    # way (+1.64 rad) leaves the wrist room
    w = wrist(q)
    assert w.beyond(0.0, turn_yaws(0.0, -1.5, -1.7)) > 0
    assert w.half_turns(0.0, -1.5, -1.7, approach=approach) == 1
    assert w.beyond(0.0, turn_yaws(0.0, -1.5, -1.7, 1)) == 0


def test_the_short_way_where_no_turn_leaves_room_at_the_joints_speed():
    # half a turn in 0.5 s peaks at 6.2 rad/s
    assert wrist(2.6).half_turns(0.0, -1.5, -1.7, approach=0.5) == 0


def test_the_demonstration_takes_the_turns_on_its_way_to_the_via_point():
    timing = DemoTiming()
    start, goal = np.array([0.55, -0.04, 0.0]), np.array([0.45, -0.36, -1.753])
    _, short = demonstration(start, goal, (0.45, 0.08), 9.0, 0.01, timing)
    _, long = demonstration(start, goal, (0.45, 0.08), 9.0, 0.01, timing, half_turns=2)
    _, back = demonstration(start, goal, (0.45, 0.08), 9.0, 0.01, timing, half_turns=1)
    assert np.allclose(long[:, :2], short[:, :2]) and np.allclose(back[:, :2], short[:, :2])
    assert np.isclose(long[-1, 2] - short[-1, 2], 2 * np.pi)
    assert np.isclose(back[-1, 2] - short[-1, 2], np.pi)   # the goal's heading, with the back face
    assert np.isclose(long[0, 2], short[0, 2]) and np.isclose(back[0, 2], short[0, 2])


def test_turning_the_blade_turns_the_wrist_the_other_way():
    # the module's premise, on the arm: the blade turned by +0.5 rad at one place, the last joint by about -0.5
    ik = IK.from_urdf(LWR_URDF, "tool")
    q0, _ = ik.solve(tool_pose(0.55, 0.0, 3.0, 0.006), NOMINAL_SEED)
    q1, info = ik.solve(tool_pose(0.55, 0.0, 3.5, 0.006), q0)
    assert info.converged and abs((q1[6] - q0[6]) + 0.5) < 0.1


def test_a_move_home_takes_the_turns_too():
    teacher = SortTeacher(SweepConfig())
    start, home = np.array([0.45, 0.36, 1.753]), np.array([0.70, 0.0, np.pi])
    _, short = teacher.plan_move(start, home, RETREAT_TIMING)
    _, long = teacher.plan_move(start, home, RETREAT_TIMING, half_turns=-2)
    assert np.allclose(long[:2], short[:2]) and np.isclose(short[2] - long[2], 2 * np.pi)
