"""The sweeping task as a Gymnasium environment: `SweepEnv`, registered as `LwrSweep-v0` on import.

    import gymnasium as gym
    import lwr_control.env
    env = gym.make("LwrSweep-v0")                # or gym.make("LwrSweep-v0", action="tool")
    obs, info = env.reset(seed=0)                # episode 0 of `lwr eval --seed 0`

sweep_env.py: the environment; spaces.py: what it observes and takes; actions.py: how an action
reaches the DMP; reward.py: the reward; cnn_agent.py: the shipped CNN policy as an agent of it.
"""
import gymnasium as gym

from .cnn_agent import CNNAgent
from .sweep_env import SweepEnv

ENV_ID = "LwrSweep-v0"

if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="lwr_control.env.sweep_env:SweepEnv")

__all__ = ["ENV_ID", "CNNAgent", "SweepEnv"]
