"""Scheduled events of an episode: a person moving the trash, and injected faults.

Given on the command line as `--disturb T:DX:DY` (move the trash by DX, DY metres at T seconds)
and `--fault KIND@T`. Each fault must end in a controlled stop with its own reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

FAULT_KINDS = ("camera-freeze", "perception-nan", "perception-crash", "target-jump", "stop-button")
TARGET_JUMP = 0.5  # rad added to A1's target: past the gate's per-tick rate bound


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

    @classmethod
    def parse(cls, spec: str) -> "Disturbance":
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError(f"disturbance {spec!r} must read T:DX:DY (seconds, metres, metres)")
        t, dx, dy = (_number(p, name, spec) for p, name in zip(parts, ("time", "DX", "DY")))
        if t < 0:
            raise ValueError(f"disturbance time in {spec!r} must be >= 0")
        return cls(t, dx, dy)


@dataclass(frozen=True)
class Fault:
    kind: str
    t: float

    @classmethod
    def parse(cls, spec: str) -> "Fault":
        kind, sep, t = spec.partition("@")
        if not sep:
            raise ValueError(f"fault {spec!r} must read KIND@T, e.g. camera-freeze@3.0")
        if kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault kind {kind!r}; known: {', '.join(FAULT_KINDS)}")
        t = _number(t, "time", spec)
        if t < 0:
            raise ValueError(f"fault time in {spec!r} must be >= 0")
        return cls(kind, t)


def after_end(t: float, config) -> bool:
    """Whether an event at t seconds falls after the last control tick of an episode of `config`
    (an EpisodeConfig): the loop acts at the first tick at or after t, so it would never happen."""
    return math.ceil(t / config.control_dt - 1e-9) >= config.n_ticks


class PerceptionCrash(RuntimeError):
    """Raised by the (injected) perception failure `perception-crash`."""
