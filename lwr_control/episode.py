"""One episode end to end with the default world: what `lwr run` does."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from safety import SafetyGate, lwr4plus_limits

from .config import EpisodeConfig
from .ik import IK
from .loop import EXTRA_COLUMNS, run_episode
from .policies import ZeroForcing
from .recorder import EpisodeRecorder
from .robot import LWR_URDF
from .task import home_configuration, trash_start
from .world import Layout, SweepWorld

POLICIES = {"straight": ZeroForcing}


def make_policy(name: str):
    try:
        return POLICIES[name]()
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}") from None


def run_default_episode(config: EpisodeConfig, policy: str = "straight", object_name: str = "marker",
                        seed: int = 0, trash_xy=None, trash_rel=None, out_dir: str | Path | None = None,
                        layout: Layout = Layout(), progress=None) -> dict:
    """Build the world, place the trash (given, or drawn from the region with `seed`), run, record."""
    rng = np.random.default_rng(seed)
    start = trash_start(layout, rng, trash_xy=trash_xy, trash_rel=trash_rel)
    pol = make_policy(policy)
    world = SweepWorld(object_name, layout=layout, timestep=config.physics_dt, control_dt=config.control_dt)
    world.place_trash(start)  # validates the start before any output is written
    ik = IK.from_urdf(LWR_URDF, "tool")
    q_home = home_configuration(ik, layout)
    ik.posture = q_home
    gate = SafetyGate(lwr4plus_limits(), config.control_dt, q_home)
    recorder = (EpisodeRecorder(out_dir, EXTRA_COLUMNS, fps=config.camera_fps, video=config.video)
                if out_dir is not None else None)
    try:
        summary = run_episode(world, ik, gate, pol, config, q_home, start, recorder=recorder, progress=progress)
        summary["seed"] = seed
    finally:
        world.close()
    if recorder is not None:
        recorder.close(summary)
    return summary
