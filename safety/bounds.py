"""Hard bounds on the gate's settings: a value outside them would switch a protection off.

Each bound says how far a setting may go before the protection it sets stops protecting: a
watchdog that waits a second lets the arm sweep blind for a second; a rate bound of half a radian
per tick lets through any jump an IK could make. Values inside the bounds are the user's choice;
values outside are refused with one line naming the setting, the bound and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Bound:
    lower: float
    upper: float
    unit: str
    why: str
    lower_open: bool = True
    """True: the lower end itself is refused (0 s of watchdog makes no sense)."""

    def admits(self, value: float) -> bool:
        above = value > self.lower if self.lower_open else value >= self.lower
        return above and value <= self.upper

    def describe(self) -> str:
        return f"{'(' if self.lower_open else '['}{self.lower:g}, {self.upper:g}] {self.unit}"


BOUNDS = {
    "max_age": Bound(0.0, 0.5, "s", "older data would steer the arm blind for longer than 15 camera frames"),
    "max_hold": Bound(0.0, 2.0, "s", "a longer standstill on old data leaves the task waiting on a camera that "
                      "may be dead", lower_open=False),
    "max_target_step": Bound(0.005, 0.25, "rad per tick",
                             "a larger bound lets any jump of the IK's target through the rate check"),
    "margin": Bound(0.005, 0.2, "rad", "the brake needs room before each joint's hard limit", lower_open=False),
    "following_error": Bound(0.0, 0.2, "rad", "a larger lag means the arm is not where the gate believes"),
    "following_time": Bound(0.0, 0.1, "s", "a following error must request a stop within 0.1 s"),
    "workspace_height": Bound(0.0, 0.3, "m", "the tool would be allowed far above the table"),
    "contact_allowance": Bound(0.0, 0.03, "m", "the tool would be allowed to press deep into the table",
                               lower_open=False),
}


def _finite(value: int | float) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:   # an integer too large for a float
        return False


def bounded(name: str, value, field: str | None = None) -> float:
    """`value` as a float if it lies within BOUNDS[name]; else ValueError naming `field` (default name)."""
    bound = BOUNDS[name]
    field = field or name
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{field} must be a number in {bound.describe()}, got {value!r}")
    if not (_finite(value) and bound.admits(value)):
        raise ValueError(f"{field} = {value!r} is outside its hard bound {bound.describe()}: {bound.why}")
    return float(value)
