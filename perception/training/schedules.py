"""Learning-rate schedules of the thesis' training steps (Tables 2.2 and 2.3), by 0-based epoch."""
from __future__ import annotations

from collections.abc import Sequence


def stepped(rates: Sequence[float], every: int, epoch: int) -> float:
    """rates[0] for `every` epochs, then rates[1], ...; the last one stays."""
    return float(rates[min(epoch // every, len(rates) - 1)])


def halved(rate: float, every: int, epoch: int, floor: float = 0.0) -> float:
    """`rate` halved every `every` epochs, not below `floor`."""
    return float(max(rate * 0.5 ** (epoch // every), floor))
