"""The control loop of one episode: clock -> forcing -> DMP -> tool pose -> IK -> safety -> sim.

Every arrow is a plain call with plain data; the loop owns no global state. Per tick (500 Hz):

    s      = the DMP's phase
    F      = policy.forcing(s, observation)          (3,) forcing terms of x, y, yaw
    x      = dmp.step(F, dt)                         Cartesian target (x, y, yaw)
    q_ik   = ik.step(tool_pose(x), q_ik, dt)         differential IK on the commanded state
    cmd    = gate.step(q_ik)                         the only way a command reaches the arm
    world.step(cmd.q, cmd.v)
"""
from __future__ import annotations

import time

import numpy as np

from dmp import DMP
from safety import audit_commands

from .config import EpisodeConfig
from .ik import IK, tool_pose
from .policies import Observation
from .recorder import EpisodeRecorder
from .world import SweepWorld

EXTRA_COLUMNS = (["t", "x_ref", "y_ref", "yaw_ref", "tool_yaw"] + [f"q{i}_cmd" for i in range(1, 8)]
                 + ["status"])


def make_dmp(config: EpisodeConfig) -> DMP:
    return DMP(n_dims=3, K=config.dmp_K, tau=config.dmp_tau, alpha=config.dmp_alpha,
               angular=[False, False, True])


def run_episode(world: SweepWorld, ik: IK, gate, policy, config: EpisodeConfig, q_home: np.ndarray,
                trash_xy, recorder: EpisodeRecorder | None = None, progress=None, on_tick=None) -> dict:
    """Run one episode from the home configuration; returns its summary (success judged by physics).

    `progress(k, n)` is called after every tick; `on_tick(obs, F)` sees what the policy saw and said.
    """
    layout = world.layout
    world.reset(q_home, trash_xy)
    dmp = make_dmp(config)
    dmp.reset(np.array(layout.home), np.array(layout.goal))
    q_ik = q_home.copy()
    dt, h = config.control_dt, layout.tool_height
    need_images = recorder is not None or getattr(policy, "needs_images", False)
    image = None
    wall0 = time.perf_counter()
    max_track = 0.0
    commands = np.empty((config.n_ticks, len(q_home)))
    statuses: dict[str, int] = {}
    for k in range(config.n_ticks):
        t = k * dt
        if need_images and config.is_camera_tick(k):
            image = world.render()
            if recorder is not None:
                recorder.frame(image)
        trash = world.trash_position()
        s = float(dmp.s)
        if recorder is not None:  # the state the frame shows, before this tick's command
            q_meas, T_meas = world.q, world.tool_pose()
        # the forcing is held over the tick, so it is sampled at the tick's middle phase (exact for
        # the DMP's discretisation; start-of-tick sampling would lag by half a tick)
        obs = Observation(t, dmp.mid_tick_phase(dt), image, trash[:2])
        F = np.asarray(policy.forcing(obs), dtype=float)
        if on_tick is not None:
            on_tick(obs, F)
        ref = dmp.step(F, dt)
        q_prev = q_ik
        q_ik = ik.step(tool_pose(ref[0], ref[1], ref[2], h), q_ik, dt)
        cmd = gate.step(q_ik, (q_ik - q_prev) / dt)
        world.step(cmd.q, cmd.v)
        commands[k] = cmd.q
        statuses[cmd.status] = statuses.get(cmd.status, 0) + 1
        if recorder is not None:
            recorder.row([s, *q_meas, T_meas[0, 3], T_meas[1, 3], trash[0], trash[1], *F,
                          t, *ref, np.arctan2(T_meas[1, 0], T_meas[0, 0]), *cmd.q, cmd.status])
        max_track = max(max_track, float(np.max(np.abs(world.q - cmd.q))))
        if progress is not None:
            progress(k + 1, config.n_ticks)
    final = world.trash_position()
    tool = world.tool_pose()[:3, 3]
    audit = audit_commands(np.vstack([q_home, commands]), dt, gate.limits)  # the arm rested at q_home
    stop = gate.last_stop
    summary = {
        "success": bool(world.trash_in_dustpan()),
        "policy": policy.name,
        "object": world.spec.name,
        "trash_start": [float(v) for v in trash_xy],
        "trash_final": [float(v) for v in final[:2]],
        "tool_final": [float(v) for v in tool],
        "goal_error_m": float(np.hypot(tool[0] - layout.goal[0], tool[1] - layout.goal[1])),
        "max_tracking_error_rad": max_track,
        "stop_reason": (stop.reason if stop is not None else ("stopping" if gate.latched else None)),
        "statuses": statuses,
        "violations": audit.violations,
        "sim_time_s": config.n_ticks * dt,
        "wall_time_s": time.perf_counter() - wall0,
    }
    return summary
