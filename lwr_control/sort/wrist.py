"""Which way the blade turns on its way to an object: the way that keeps the wrist within its range.

With the blade vertical (the tool's z axis down, ik.tool_pose), turning the blade by dyaw about the
vertical turns the arm's last joint by about -dyaw, and that joint stops at +-170 deg
(urdf/lwr4plus_sweeper.urdf). The demonstrator takes every heading the short way
(policies/demonstrator.turn_yaws), so sweeps that leave one pan and turn the same way into the next
object wind that joint up until it meets its limit: the gate holds it there, the blade's yaw lags
its target (by 1.1 rad in the README's `lwr run --task sort` example) and the push fails (the
paper ball rolled off the slanted blade) or stops. So a sweep takes the long way round to its via
point (a move, such as the camera's retreat home, to its goal) when the short way would leave the
joint too little room and the long way leaves enough, at a speed the joint has.

The joint's 340 deg, less the room at both ends, leave about 55 deg of headings that neither way
reaches (for the arm as it leaves the sort task's home: pushes roughly along +x, away from the
base). The blade is a flat plate centred on the tool, so there its back face pushes instead (half
a turn, the shorter way first): with the wrist held at its limit, the other joints made up the yaw
and the blade left its path until the gate stopped the arm (4 of the oracle's 8 stops on seeds
1-10, docs/sorting.md).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..policies.demonstrator import turn_yaws

WRIST = 6      # the arm's last joint, which turns the blade about the tool's axis
ROOM = 0.3     # rad kept clear of its limits, for what the other joints add to a turn
PEAK = 1.875   # a min-jerk move's peak speed over its mean (policies/demonstrator.min_jerk)


@dataclass(frozen=True)
class Wrist:
    """The last joint's angle now, its range and its top speed (rad, rad/s)."""

    q: float
    lower: float
    upper: float
    v_max: float

    @classmethod
    def of(cls, q, ik) -> Wrist:
        """The wrist of the arm at joint angles q, with the IK's limits."""
        return cls(float(q[WRIST]), float(ik.q_min[WRIST]), float(ik.q_max[WRIST]), float(ik.v_max[WRIST]))

    def beyond(self, start_yaw: float, yaws) -> float:
        """rad by which the wrist, turned from start_yaw to each of `yaws`, leaves its range less ROOM."""
        predicted = [self.q - (yaw - start_yaw) for yaw in yaws]
        return max(max(self.lower + ROOM - q, q - (self.upper - ROOM), 0.0) for q in predicted)

    def half_turns(self, start_yaw: float, push_yaw: float, goal_yaw: float, approach: float) -> int:
        """The half turns (turn_yaws) of a sweep's way to V that approach s long (a move's: push_yaw =
        goal_yaw, its goal): none, unless the short way leaves the wrist without ROOM; then the first
        that leaves ROOM at a speed the joint has, of a full turn either way and the blade's back face
        (the shorter half turn first)."""
        if not self.beyond(start_yaw, turn_yaws(start_yaw, push_yaw, goal_yaw)):
            return 0
        back = sorted((-1, 1), key=lambda h: abs(turn_yaws(start_yaw, push_yaw, goal_yaw, h)[0] - start_yaw))
        for half_turns in (-2, 2, *back):
            yaws = turn_yaws(start_yaw, push_yaw, goal_yaw, half_turns)
            if not self.beyond(start_yaw, yaws) and PEAK * abs(yaws[0] - start_yaw) / approach <= self.v_max:
                return half_turns
        return 0
