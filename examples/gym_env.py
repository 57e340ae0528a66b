"""The sweep as a Gymnasium environment: the shipped CNN drives it through the env's observations.

One step is one 30 Hz camera period; the action is the three forcing terms (or, with
action="tool", a planar tool target); the DMP, the IK and the safety gate stay inside the env.

    python examples/gym_env.py
"""
import gymnasium as gym

import lwr_control.env  # registers LwrSweep-v0

env = gym.make("LwrSweep-v0")
agent = lwr_control.env.CNNAgent()                       # the shipped CNN on the observed image
obs, info = env.reset(seed=0, options={"episode": 1})    # episode 1 of `lwr eval --seed 0`
agent.reset(obs, info)
done, ret = False, 0.0
while not done:
    obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
    ret, done = ret + reward, terminated or truncated
print(f"success {info['success']}, trash at {info['trash_xy'].round(3)}, return {ret:.2f}, "
      f"stop {info['stop_reason']}, violations {info['violations']}")
env.close()
