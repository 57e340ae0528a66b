"""Scheduled events of an episode: a person moving the trash, and injected faults.

Given on the command line as `--disturb T:DX:DY` (move the trash by DX, DY metres at T seconds;
`T:DX:DY:OBJECT` moves that object of a sort episode)
and `--fault KIND@T`. Each fault must end in a controlled stop with its own reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class FaultKind(StrEnum):
    """What an injected fault breaks (episode/hooks.py: Faults switches it on)."""

    CAMERA_FREEZE = "camera-freeze"        # no new frame: the perception ages until the watchdog stops
    PERCEPTION_NAN = "perception-nan"      # the perception gives NaN
    PERCEPTION_CRASH = "perception-crash"  # the perception raises
    TARGET_JUMP = "target-jump"            # one joint target jumps past the rate bound
    STOP_BUTTON = "stop-button"            # the stop button is pressed
    ARM_BLOCKED = "arm-blocked"            # a joint seizes: the measured arm stops following


FAULT_KINDS = tuple(kind.value for kind in FaultKind)
TARGET_JUMP = 0.5  # rad added to A1's target: past the gate's per-tick rate bound
BLOCKED_JOINT = 0  # arm-blocked seizes A1, the joint every sweep turns most: the arm cannot follow
MAX_PUSH_M = 0.5  # m a person's push (--disturb DX, DY) moves an object at most: across the table


def _number(text: str, what: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what} {text!r} in {spec!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} in {spec!r} must be finite")
    return value


@dataclass(frozen=True)
class Disturbance:
    t: float
    dx: float
    dy: float
    target: str | None = None  # the object moved (--task sort); None: the trash, or the object being swept

    @classmethod
    def parse(cls, spec: str) -> "Disturbance":
        parts = spec.split(":")
        if len(parts) not in (3, 4):
            raise ValueError(f"disturbance {spec!r} must read T:DX:DY or T:DX:DY:OBJECT (seconds, metres, metres)")
        t, dx, dy = (_number(p, name, spec) for p, name in zip(parts, ("time", "DX", "DY")))
        if t < 0:
            raise ValueError(f"disturbance time in {spec!r} must be >= 0")
        if max(abs(dx), abs(dy)) > MAX_PUSH_M:
            raise ValueError(f"disturbance {spec!r}: DX and DY must lie within {MAX_PUSH_M:g} m (a push across the table)")
        target = parts[3].strip() if len(parts) == 4 else None
        if target == "":
            raise ValueError(f"disturbance {spec!r}: the OBJECT after the third ':' is empty")
        return cls(t, dx, dy, target)


@dataclass(frozen=True)
class Fault:
    kind: FaultKind
    t: float

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r}; known: {', '.join(FAULT_KINDS)}")
        object.__setattr__(self, "kind", FaultKind(self.kind))

    @classmethod
    def parse(cls, spec: str) -> "Fault":
        kind, sep, t = spec.partition("@")
        if not sep:
            raise ValueError(f"fault {spec!r} must read KIND@T, e.g. camera-freeze@3.0")
        t = _number(t, "time", spec)
        if t < 0:
            raise ValueError(f"fault time in {spec!r} must be >= 0")
        return cls(kind, t)


def after_end(t: float, config) -> bool:
    """Whether an event at t seconds falls after the last control tick of an episode of `config`
    (an SweepConfig): the loop acts at the first tick at or after t, so it would never happen."""
    return math.ceil(t / config.control_dt - 1e-9) >= config.n_ticks


class PerceptionCrash(RuntimeError):
    """Raised by the (injected) perception failure `perception-crash`."""
