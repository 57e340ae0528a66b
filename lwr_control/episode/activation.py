"""The activation check the thesis ran by hand: the arm moves only once the perception holds.

Before the first tick of an episode whose policy looks at the camera, with the arm at rest at
home, frames are taken and perceived until the perception has given a confident position
(`Percept`, i.e. above the policy's confidence gate) for FRAMES consecutive frames, each within
TOLERANCE_PX of the first of them; after MAX_FRAMES frames without that, or with the arm away
from home, the gate is stopped before the first tick: the arm never moves and the summary says
"refused" with the reason. The oracle policies (no camera) are not checked.

The frames are those of the scene as it stands, so the perception's filters have seen the still
trash when the motion begins, as they would have on the real robot.
"""
from __future__ import annotations

import numpy as np

from perception import from_normalized

from .stepper import Episode, Hook

FRAMES = 5            # consecutive confident frames before the motion (1/6 s at 30 Hz)
MAX_FRAMES = 10       # frames looked at before refusing
TOLERANCE_PX = 2.0    # frame pixels: a position that wanders further is not held
HOME_TOLERANCE_RAD = 1e-3


def held_position(perceive, frames, needed: int = FRAMES, tolerance_px: float = TOLERANCE_PX) -> str | None:
    """None when `perceive(frame)` (a Percept or None) gave `needed` consecutive confident positions
    within `tolerance_px` of the first of them, among `frames`; else why not."""
    run: list[np.ndarray] = []
    confident = seen = 0
    for frame in frames:
        seen += 1
        percept = perceive(frame)
        if percept is None:
            run = []
            continue
        confident += 1
        uv = from_normalized(percept.position)
        run = [uv] if not run or np.hypot(*(uv - run[0])) > tolerance_px else run + [uv]
        if len(run) >= needed:
            return None
    return (f"activation: the perception did not hold a confident position for {needed} consecutive frames "
            f"(confident in {confident} of {seen} frames)")


class Activation(Hook):
    """Refuses the motion (a stop before the first tick) unless the perception holds (see above)."""

    def initialize_episode(self, episode: Episode) -> None:
        self.reason = None
        if not episode.perceives:
            return
        distance = float(np.max(np.abs(episode.world.q - episode.q_home)))
        if distance > HOME_TOLERANCE_RAD:
            self.reason = f"activation: the arm is not at home ({distance:.4f} rad from it)"
        else:
            frames = (episode.camera.still(0.0, episode.world.trash_position()) for _ in range(MAX_FRAMES))
            try:
                self.reason = held_position(lambda frame: episode.policy.perceive(episode.perceived(frame)), frames)
            except Exception as exc:  # a perception that fails here would fail the motion
                self.reason = f"activation: the perception failed: {exc}"
        if self.reason is not None:
            episode.gate.stop(self.reason)

    def summary(self, episode: Episode) -> dict:
        return {"refused": True, "reason": self.reason} if self.reason is not None else {"refused": False}
