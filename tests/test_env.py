"""The Gymnasium environment (lwr_control.env): the checker, seeding, vector envs, actions, reward and
parity with `lwr eval`'s episodes."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lwr_control.env as lwr_env
from lwr_control.config import SweepConfig
from lwr_control.env.reward import DISTANCE_SCALE
from lwr_control.episode import Stack
from lwr_control.tools.evaluation import draw_episodes
from lwr_control.world.scenery import SceneOptions


def short(duration: float) -> SweepConfig:
    return SweepConfig(video=False, duration=duration)


def run_to_end(env, agent=None, action=np.zeros(3)):
    """Steps until the episode ends; the last observation and info, and the rewards' sum."""
    obs, info = env.reset(seed=0)
    if agent is not None:
        agent.reset(obs, info)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(action if agent is None else agent.act(obs, info))
        total += reward
        if terminated or truncated:
            return obs, info, total


def test_registered_on_import_and_passes_the_checker():
    assert lwr_env.ENV_ID in gym.registry
    env = gym.make("LwrSweep-v0", config=short(0.5), image_size=64, render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (64, 64, 3) and obs["image"].dtype == np.uint8
    assert env.render().shape == (480, 640, 3)
    env.close()


def test_seeding_gives_eval_episodes_in_order_and_by_index():
    env = lwr_env.SweepEnv(config=short(0.2))
    specs = draw_episodes(3, 5, ["marker"], "inside", env.layout)
    starts = [env.reset(seed=5)[1]["trash_xy"], env.reset()[1]["trash_xy"],
              env.reset(seed=5, options={"episode": 2})[1]["trash_xy"]]
    for spec, xy in zip(specs, starts):
        np.testing.assert_array_equal(xy, spec.trash_xy)
    assert env.reset()[1]["episode"] == 3
    first, _ = env.reset(seed=5)
    steps = [env.step(np.array([0.1, -0.2, 0.0]))[0] for _ in range(3)]
    again, _ = env.reset(seed=5)
    for a, b in zip([first, *steps], [again, *[env.step(np.array([0.1, -0.2, 0.0]))[0] for _ in range(3)]]):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    with pytest.raises(ValueError, match="unknown option"):
        env.reset(options={"episodes": 1})
    env.close()


def test_a_two_env_vector_env_runs_100_steps():
    envs = gym.make_vec("LwrSweep-v0", num_envs=2, vectorization_mode="sync", config=short(1.0))
    obs, _ = envs.reset(seed=1)
    ends = 0
    for _ in range(100):
        obs, reward, terminated, truncated, info = envs.step(np.zeros((2, 3)))
        assert np.all(np.isfinite(reward))
        ends += int(np.sum(terminated | truncated))
    assert obs["image"].shape == (2, 96, 96, 3)
    assert ends == 6  # 30 camera periods a second: each env truncated at steps 30, 60 and 90
    envs.close()


@pytest.mark.slow
def test_an_async_vector_env_runs():
    envs = gym.make_vec("LwrSweep-v0", num_envs=2, vectorization_mode="async", config=short(0.5))
    envs.reset(seed=1)
    for _ in range(20):
        envs.step(np.zeros((2, 3)))
    envs.close()


def test_a_non_finite_action_is_a_safety_stop():
    env = lwr_env.SweepEnv(config=short(2.0))
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.array([np.nan, 0.0, 0.0]))
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(3))
    assert terminated and not truncated
    assert "non-finite" in info["stop_reason"] and info["violations"] == 0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))
    env.close()


def test_a_success_while_a_stop_brakes_ends_the_episode_at_standstill():
    env = lwr_env.SweepEnv(config=short(2.0))
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(3))
    env.episode.gate.stop("operator")
    env.episode.world.trash_in_dustpan = lambda: True   # the trash lands in the pan as the stop is pressed
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(3))
    assert terminated and info["success"] and info["stop_reason"] == "operator"
    assert env.episode.gate.standstill and not env.episode.gate.stopping
    env.close()


def test_a_tool_target_is_reached_through_the_dmp():
    env = lwr_env.SweepEnv(action="tool", config=short(2.5))
    obs, _ = env.reset(seed=0)
    target = obs["tool"] + np.array([0.08, -0.06, 0.3])
    obs, info, _ = run_to_end(env, action=target)
    assert info["stop_reason"] is None and info["violations"] == 0
    tool = obs["tool"]
    assert np.hypot(*(tool[:2] - target[:2])) < 0.005 and abs(tool[2] - target[2]) < 0.02
    env.close()


def test_episodes_taken_in_any_order_are_evals_with_their_pushes_and_scenes():
    scene = SceneOptions(seed=None, distractors=None)
    env = lwr_env.SweepEnv(config=short(0.2), disturb_rate=1.0, scene=scene, objects=["marker", "sponge"])
    specs = draw_episodes(8, 3, ["marker", "sponge"], "inside", env.layout, 1.0, scene)
    for index in (0, 1, 5, 2, 7, 3):
        env.reset(seed=3 if index == 0 else None, options={"episode": index})
        assert env._drawn == specs[index], index
    env.reset()   # the next after the last asked for
    assert env._drawn == specs[4]
    for bad in (2.7, True, -1, "3"):
        with pytest.raises(ValueError, match="option 'episode' must be an integer >= 0"):
            env.reset(options={"episode": bad})
    env.close()


def test_bad_arguments_name_themselves():
    for kwargs, name in (({"action": "joints"}, "action"), ({"image_size": 4}, "image_size"),
                         ({"region": "far"}, "region"), ({"objects": ["rock"]}, "rock"),
                         ({"disturb_rate": -1.0}, "disturb-rate")):
        with pytest.raises(ValueError, match=name):
            lwr_env.SweepEnv(**kwargs)


def eval_run(config: SweepConfig, policy: str, episode: int, seed: int = 0, disturb_rate: float = 0.0) -> dict:
    """Episode `episode` of `lwr eval --seed seed` as eval runs it (tools/evaluation._run_one)."""
    stack = Stack(config)
    spec = draw_episodes(episode + 1, seed, ["marker"], "inside", config.scene, disturb_rate)[episode]
    try:
        return stack.run(policy, spec.object_name, spec.trash_xy, disturbances=spec.disturbances,
                         scenery=spec.scenery)
    finally:
        stack.close()


def test_zero_forcing_is_evals_straight_policy_bit_for_bit():
    """Same start, pushes and ticks: with forcing that does not change within a camera period the
    env is `lwr eval`'s episode exactly. The reward sums to the distance gained."""
    config = short(3.0)
    env = lwr_env.SweepEnv(config=config, disturb_rate=2.0)
    _, info, total = run_to_end(env)
    summary = eval_run(config, "straight", 0, disturb_rate=2.0)
    assert summary["disturbances"]
    assert info["trash_xy"].tolist() == summary["trash_final"]
    assert env.episode.world.tool_pose()[:3, 3].tolist() == summary["tool_final"]
    start = draw_episodes(1, 0, ["marker"], "inside", config.scene, 2.0)[0].trash_xy
    gained = env.layout.dustpan_distance(start) - env.layout.dustpan_distance(info["trash_xy"])
    assert math.isclose(total, gained / DISTANCE_SCALE, abs_tol=1e-9)
    env.close()


def test_the_cnn_agent_drives_the_arm_as_eval_does():
    """The first 2 s of episode 0 (the blade approaching): the tool within 0.1 mm of eval's; the
    forcing is held over each camera period here and evaluated every tick there (see the slow test)."""
    config = short(2.0)
    env = lwr_env.SweepEnv(config=config)
    _, info, _ = run_to_end(env, lwr_env.CNNAgent())
    summary = eval_run(config, "cnn", 0)
    assert summary["refused"] is False and info["stop_reason"] is None and summary["stop_reason"] is None
    assert np.max(np.abs(env.episode.world.tool_pose()[:3, 3] - summary["tool_final"])) < 1e-4
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("episode", [0, 1])
def test_the_cnn_agent_gives_evals_outcome(episode):
    """Whole episodes: the same success, the tool within 0.1 mm; the trash within 1 cm, as the
    contacts magnify the tool's micrometres (seen: 1 um and 2.3 mm for episodes 0 and 1)."""
    config = SweepConfig(video=False)
    env = lwr_env.SweepEnv(config=config, end_on_success=False)
    obs, info = env.reset(seed=0, options={"episode": episode})
    agent = lwr_env.CNNAgent()
    agent.reset(obs, info)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(agent.act(obs, info))
    summary = eval_run(config, "cnn", episode)
    assert info["success"] == summary["success"] and info["stop_reason"] == summary["stop_reason"]
    assert np.max(np.abs(env.episode.world.tool_pose()[:3, 3] - summary["tool_final"])) < 1e-4
    assert np.hypot(*(info["trash_xy"] - summary["trash_final"])) < 0.01
    env.close()
