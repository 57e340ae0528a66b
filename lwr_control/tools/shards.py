"""`--shard I/N`: one share of a run's episodes (or motions), so that N machines run a run between them.

Share I holds the episodes whose index modulo N is I: the shares are disjoint, their union is the
whole run, and each is spread over the run (not its first or last part), so their costs are alike.
An episode's index, not its place in a share, fixes its start, objects and scene, so a share's
records are those of the same episodes in the whole run.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Shard:
    index: int = 0
    count: int = 1

    def holds(self, episode_index: int) -> bool:
        return episode_index % self.count == self.index

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


WHOLE = Shard()


def parse_shard(text: str) -> Shard:
    """'I/N' with N >= 1 and 0 <= I < N; ValueError naming what is wrong otherwise."""
    head, slash, tail = text.partition("/")
    try:
        index, count = int(head), int(tail)
    except ValueError:
        raise ValueError(f"{text!r} is not I/N (two integers, e.g. 0/4)") from None
    if not slash or count < 1 or not 0 <= index < count:
        raise ValueError(f"{text!r}: I/N needs N >= 1 and I in 0..N-1")
    return Shard(index, count)


def check_share(shard: Shard, total: int, what: str = "episodes") -> None:
    """A ValueError when `shard` holds none of a run's `total` episodes (or motions): an empty share
    is a mistake in the command, not a run."""
    if shard.index >= total:
        raise ValueError(f"--shard {shard}: holds none of the {total} {what} (share I holds those whose index "
                         "modulo N is I)")
