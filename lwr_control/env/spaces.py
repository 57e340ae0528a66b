"""The environment's spaces and its observation: what an agent sees each camera period and what it sends.

Observation (a dict):

    image  uint8 (S, S, 3)  the latest camera frame as the network sees it: the base marker covered,
                            the right 480x480 square (rendered on its own, world/camera.network_crop),
                            resized to S x S (perception.preprocess.crop_view; S = 96, the shipped CNN's
                            input, unless the env is made with another size)
    s      (1,)             the DMP's clock (phase) half-way through the coming period, in (0, 1]: the
                            phase at which a forcing F(s) held over the period errs least (the
                            midpoint rule, as dmp.DMP.mid_tick_phase for one tick)
    q, qd  (7,)             the measured joint positions (rad) and velocities (rad/s)
    tool   (3,)             the tool's planar pose (x, y in m, yaw in rad), as simulated

Action: `forcing` -- the three forcing terms F (x, y, yaw) held over the next camera period;
`tool` -- a planar tool-pose target (x, y, yaw) on the table.
"""
from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from perception.preprocess import crop_view

from ..ik import planar_pose
from ..world.layout import Layout

IMAGE_SIZE = 96        # the shipped CNN's input size (perception/data/cnn_marker.npz: input_size)
FORCING_BOUND = 100.0  # |F| per term; the teacher's forcing over the region and its ring stays within 13
ACTIONS = ("forcing", "tool")
QD_BOUND = 20.0        # rad/s
REACH_M = 1.5          # m from the base, in x and y


def observation_space(image_size: int) -> spaces.Dict:
    """Bounds the simulated arm stays within: every LWR 4+ joint's range lies inside +-pi (at most
    +-170 deg), QD_BOUND is over five times the fastest joint's velocity limit, and REACH_M
    exceeds the arm's reach from its base."""
    box = lambda bound, n: spaces.Box(-bound, bound, (n,), np.float64)  # noqa: E731
    return spaces.Dict({
        "image": spaces.Box(0, 255, (image_size, image_size, 3), np.uint8),
        "s": spaces.Box(0.0, 1.0, (1,), np.float64),
        "q": box(np.pi, 7), "qd": box(QD_BOUND, 7),
        "tool": spaces.Box(np.array([-REACH_M, -REACH_M, -np.pi]), np.array([REACH_M, REACH_M, np.pi]),
                           dtype=np.float64),
    })


def action_space(action: str, layout: Layout) -> spaces.Box:
    """Forcing terms within FORCING_BOUND, or a tool target on the table with yaw in [-pi, pi]."""
    if action == "forcing":
        return spaces.Box(-FORCING_BOUND, FORCING_BOUND, (3,), np.float64)
    if action == "tool":
        low = np.array([*layout.table_min, -np.pi])
        high = np.array([*layout.table_max, np.pi])
        return spaces.Box(low, high, dtype=np.float64)
    raise ValueError(f"action must be one of {', '.join(ACTIONS)}, got {action!r}")


def observe(episode, view: np.ndarray) -> dict:
    """The observation of an Episode (lwr_control.episode) at a camera tick, with its image view."""
    world = episode.world
    return {"image": view, "s": np.array([period_phase(episode)]), "q": world.q, "qd": world.v,
            "tool": np.array(planar_pose(world.tool_pose()))}


def period_phase(episode) -> float:
    """The DMP's phase half-way through the ticks from this one to the next camera tick (or the end)."""
    config, k, dmp = episode.config, episode.k, episode.dmp
    n = 1
    while k + n < config.n_ticks and not config.is_camera_tick(k + n):
        n += 1
    return dmp.s * math.exp(-0.5 * n * config.control_dt * dmp.alpha / dmp.tau)


def view_of(crop: np.ndarray, image_size: int, world) -> np.ndarray:
    """The network's square of a frame, rendered on its own, as the network sees it: with the cover
    the world's base marker needs, resized to the image size."""
    return np.ascontiguousarray(crop_view(crop, image_size, world.base_marker.cover(world.camera)))
