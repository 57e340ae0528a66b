"""The scripted demonstrator: for a trash position T, a sweeping motion (x, y, yaw) over time.

From H into the dustpan at G for the sweeping task (`sweep_demonstration`); from any start pose
into any goal pose (`demonstration`) for the sort task's sweeps (lwr_control/sort/teacher.py).

It stands in for the human demonstrations of the thesis' teacher (Pervez & Lee 2017). From the
home pose H the blade goes round behind the trash to a via point V on the line from the dustpan
G through T, turned across that line; it then pushes straight through T to G, turns the blade back
to G's heading, and rests:

    H --approach--> V = T + d_via * (T - G)/|T - G| --push--> G --turn--> rest

Each segment is a minimum-jerk rest-to-rest motion, so position, velocity and acceleration are
continuous everywhere (the acceleration is zero at every via point).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmp import wrap

from ..world.layout import Layout


@dataclass(frozen=True)
class DemoTiming:
    approach: float = 3.0   # s, H to V
    push: float = 3.8       # s, V to G
    turn: float = 0.8       # s, blade back to G's heading
    via_distance: float = 0.09  # m behind the trash's centre

    def __post_init__(self):
        for name in ("approach", "push", "turn", "via_distance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"DemoTiming.{name} must be positive")

    @property
    def motion(self) -> float:
        return self.approach + self.push + self.turn


def min_jerk(p: np.ndarray) -> np.ndarray:
    """The minimum-jerk rest-to-rest profile over progress p: 0 at p <= 0, 1 at p >= 1."""
    p = np.clip(p, 0.0, 1.0)
    return p ** 3 * (10.0 - 15.0 * p + 6.0 * p * p)


def via_point(layout: Layout, trash_xy, via_distance: float) -> tuple[np.ndarray, float]:
    """V and the pushing heading for trash at T: behind T on the line from G, facing G."""
    return via_point_to(layout.goal[:2], trash_xy, via_distance)


def via_point_to(goal_xy, trash_xy, via_distance: float) -> tuple[np.ndarray, float]:
    """V and the pushing heading for trash at T and a goal at goal_xy: behind T on the line from the
    goal, facing it."""
    T = np.asarray(trash_xy, dtype=float)
    G = np.asarray(goal_xy)
    away = T - G
    norm = np.linalg.norm(away)
    if norm < 1e-6:
        raise ValueError(f"trash position {T} lies on the goal")
    away /= norm
    return T + via_distance * away, float(np.arctan2(-away[1], -away[0]))


def sweep_demonstration(layout: Layout, trash_xy, duration: float, dt: float,
                        timing: DemoTiming = DemoTiming()) -> tuple[np.ndarray, np.ndarray]:
    """Times t (N,) on the control grid and the path X (N, 3) of (x, y, yaw) from H, yaw continuous."""
    return demonstration(layout.home, layout.goal, trash_xy, duration, dt, timing)


def turn_yaws(start_yaw: float, push_yaw: float, goal_yaw: float, half_turns: int = 0) -> tuple[float, float]:
    """The blade's yaw at V and at the goal, continuous from `start_yaw`: each heading taken the short
    way from the previous one, plus `half_turns` half turns on the way to V. An even number is the
    long way round; an odd one pushes with the blade's back face (a flat plate centred on the tool,
    urdf/lwr4plus_sweeper.urdf: both faces push alike), and the goal's heading turns with it."""
    half = np.pi * int(half_turns)
    yaw_v = start_yaw + wrap(push_yaw - start_yaw) + half
    return yaw_v, yaw_v + wrap(goal_yaw + half - yaw_v)


def demonstration(start, goal, trash_xy, duration: float, dt: float,
                  timing: DemoTiming = DemoTiming(), half_turns: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The demonstrator's path from the pose `start` (x, y, yaw) via the trash into the goal pose
    `goal`: times t (N,) on the control grid and X (N, 3), yaw continuous from start's (turn_yaws,
    with `half_turns` half turns on the way to V)."""
    n = int(round(duration / dt)) + 1
    if timing.motion > duration:
        raise ValueError(f"the demonstration needs {timing.motion:.2f} s, more than the duration {duration} s")
    t = np.arange(n) * dt
    H, G = np.array(start, dtype=float), np.array(goal, dtype=float)
    V_xy, push_yaw = via_point_to(G[:2], trash_xy, timing.via_distance)
    yaw_v, yaw_g = turn_yaws(H[2], push_yaw, G[2], half_turns)
    V = np.array([V_xy[0], V_xy[1], yaw_v])
    G_push = np.array([G[0], G[1], yaw_v])
    G_end = np.array([G[0], G[1], yaw_g])

    t1, t2 = timing.approach, timing.approach + timing.push
    a = min_jerk(t / timing.approach)[:, None]
    b = min_jerk((t - t1) / timing.push)[:, None]
    c = min_jerk((t - t2) / timing.turn)[:, None]
    X = H + a * (V - H) + b * (G_push - V) + c * (G_end - G_push)
    return t, X
