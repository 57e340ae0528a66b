"""The IK on our LWR 4+ and on a second 7-DoF arm (Franka Panda from example-robot-data)."""
import re

import numpy as np
import pinocchio as pin
import pytest

from lwr_control.ik import IK, planar_pose, tool_pose
from lwr_control.robot import LWR_URDF
from lwr_control.episode.task import NOMINAL_SEED, home_configuration
from lwr_control.sort.config import SortConfig
from lwr_control.sort.task import home_configuration as sort_home
from lwr_control.world.layout import Layout


def pose_errors(ik: IK, q, T):
    Tq = ik.forward(q)
    return np.linalg.norm(Tq[:3, 3] - T[:3, 3]), np.linalg.norm(pin.log3(Tq[:3, :3].T @ T[:3, :3]))


@pytest.mark.parametrize("robot", ["lwr_ik", "panda_ik"])
def test_solve_succeeds_on_random_reachable_targets(robot, request):
    ik = request.getfixturevalue(robot)
    rng = np.random.default_rng(1)
    successes = 0
    for _ in range(1000):
        q_true = rng.uniform(ik.q_min, ik.q_max)
        T = ik.forward(q_true)
        seed = np.clip(q_true + rng.uniform(-0.3, 0.3, ik.nq), ik.q_min, ik.q_max)
        q, info = ik.solve(T, seed)
        pos, rot = pose_errors(ik, q, T)
        assert np.all(q >= ik.q_min) and np.all(q <= ik.q_max)
        successes += pos < 1e-4 and rot < 1e-3
        if info.converged:  # the solver's own verdict must be honest
            assert pos < 1e-4 and rot < 1e-3
    assert successes >= 995


@pytest.mark.parametrize("robot", ["lwr_ik", "panda_ik"])
def test_unreachable_target_gives_closest_pose_within_limits(robot, request):
    ik = request.getfixturevalue(robot)
    far = np.eye(4)
    far[:3, 3] = (3.0, 0.5, 0.4)
    q, info = ik.solve(far, ik.posture)
    assert not info.converged
    assert np.all(np.isfinite(q)) and np.all(q >= ik.q_min) and np.all(q <= ik.q_max)
    # closest reachable: the arm stretches towards the target, not away from it
    start_distance = np.linalg.norm(ik.forward(ik.posture)[:3, 3] - far[:3, 3])
    assert info.position_error < start_distance - 0.2


def test_step_tracks_a_continuous_sweep_without_branch_flips(lwr_ik):
    layout = Layout()
    q = home_configuration(lwr_ik, layout)
    dt = 0.002
    x0, y0, yaw0 = layout.home
    worst_jump, worst_error = 0.0, 0.0
    for k in range(1, 4001):  # 8 s: across the table and back, turning the blade
        ph = k / 4000
        T = tool_pose(x0 + 0.2 * np.sin(np.pi * ph), y0 - 0.8 * np.sin(np.pi * ph / 2) ** 2,
                      yaw0 + 0.6 * np.sin(2 * np.pi * ph), layout.tool_height)
        q_next = lwr_ik.step(T, q, dt)
        worst_jump = max(worst_jump, np.max(np.abs(q_next - q)))
        q = q_next
        worst_error = max(worst_error, pose_errors(lwr_ik, q, T)[0])
    assert worst_jump < lwr_ik.v_max.max() * dt + 1e-12  # never faster than the velocity limits
    assert worst_jump < 0.01                              # and no jump to another branch
    assert worst_error < 1e-3                             # tracking within a millimetre


def test_step_respects_limits_and_velocity_for_a_far_target(panda_ik):
    q = panda_ik.posture.copy()
    far = np.eye(4)
    far[:3, 3] = (0.0, 0.0, -2.0)
    for _ in range(500):
        q_next = panda_ik.step(far, q, 0.002)
        assert np.all(q_next >= panda_ik.q_min) and np.all(q_next <= panda_ik.q_max)
        assert np.all(np.abs(q_next - q) <= panda_ik.v_max * 0.002 + 1e-12)
        q = q_next


def test_step_converges_to_a_fixed_target(lwr_ik):
    layout = Layout()
    q = home_configuration(lwr_ik, layout)
    T = tool_pose(0.6, 0.0, -2.0, layout.tool_height)
    for _ in range(300):
        q = lwr_ik.step(T, q, 0.002)
    pos, rot = pose_errors(lwr_ik, q, T)
    assert pos < 1e-5 and rot < 1e-4


def test_step_near_the_stretched_singularity_stays_bounded(lwr_ik):
    q = np.zeros(7)  # arm straight up: a singular configuration
    T = lwr_ik.forward(q)
    T[:3, 3] += (0.0, 0.0, 0.05)  # further up than the arm can reach
    for _ in range(100):
        q_next = lwr_ik.step(T, q, 0.002)
        assert np.all(np.isfinite(q_next))
        assert np.max(np.abs(q_next - q)) < 0.01
        q = q_next


def test_tool_pose_keeps_the_blade_vertical_and_round_trips():
    T = tool_pose(0.5, -0.2, 2.5, 0.006)
    assert np.allclose(T[:3, 2], [0, 0, -1])          # tool z points into the table
    assert np.allclose(T[:3, 0], [np.cos(2.5), np.sin(2.5), 0])  # face normal along yaw
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3))
    assert np.allclose(planar_pose(T), (0.5, -0.2, 2.5))


def test_home_configuration_is_elbow_up_and_flange_down(lwr_ik):
    q = home_configuration(lwr_ik, Layout())
    assert np.allclose(planar_pose(lwr_ik.forward(q)), Layout().home, atol=1e-4)
    assert np.sign(q[3]) == np.sign(NOMINAL_SEED[3])


def test_the_sort_task_starts_where_the_control_ticks_ik_is_at_rest(lwr_ik):
    sort, layout = SortConfig(), Layout()
    T = tool_pose(*sort.home, layout.tool_height)
    solved, _ = lwr_ik.solve(T, NOMINAL_SEED)
    # a full solve ends elsewhere in the null space: the tick's posture term would swing the joints
    assert np.max(np.abs(lwr_ik.step(T, solved, 0.002) - solved)) / 0.002 > 1.0
    q = sort_home(lwr_ik, layout, sort)
    assert np.max(np.abs(lwr_ik.step(T, q, 0.002) - q)) <= 1e-9
    assert np.allclose(planar_pose(lwr_ik.forward(q)), sort.home, atol=1e-4) and np.sign(q[3]) == np.sign(NOMINAL_SEED[3])


@pytest.mark.parametrize("bad, message", [
    (np.full((4, 4), np.nan), "non-finite"),
    (np.eye(3), "4x4"),
    (np.diag([1.0, 1.0, 2.0, 1.0]), "rotation"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "rotation"),
])
def test_malformed_targets_are_rejected_clearly(lwr_ik, bad, message):
    with pytest.raises(ValueError, match=message):
        lwr_ik.solve(bad, NOMINAL_SEED)
    with pytest.raises(ValueError, match=message):
        lwr_ik.step(bad, NOMINAL_SEED, 0.002)


def test_bad_seed_unknown_frame_and_bad_urdf_are_reported(lwr_ik, tmp_path):
    with pytest.raises(ValueError, match="q_seed"):
        lwr_ik.solve(np.eye(4), np.zeros(6))
    with pytest.raises(ValueError, match="frame 'nope'"):
        IK(lwr_ik.model, "nope")
    with pytest.raises(ValueError, match="not found"):
        IK.from_urdf(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ValueError, match="well-formed"):
        IK.from_urdf(broken)
    crossed = lwr_ik.model.copy()   # a URDF whose joint 3 has lower="1" upper="-1"
    crossed.lowerPositionLimit[2], crossed.upperPositionLimit[2] = 1.0, -1.0
    with pytest.raises(ValueError, match=r"joints \[2\] have a lower position limit above the upper one"):
        IK(crossed, lwr_ik.frame)
    text = LWR_URDF.read_text()
    first = re.search(r"<limit[^>]*>", text).group(0)
    (tmp_path / "crossed.urdf").write_text(text.replace(first, re.sub(r'upper="[^"]*"', 'upper="-3"', first), 1))
    with pytest.raises(ValueError, match=r"crossed.urdf: the model's joints \[0\] have a lower position limit"):
        IK.from_urdf(tmp_path / "crossed.urdf")
