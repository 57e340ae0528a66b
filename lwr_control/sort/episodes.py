"""The objects of a sort episode and where they start: checked as given, or drawn from a seed."""
from __future__ import annotations

import numpy as np

from ..world.layout import Layout, relative_point
from ..world.trash import trash_spec
from .config import SortConfig, pan_layout

DRAWS = 1000        # tries at a set of starts at min_spacing before they are judged not to fit
SAME_PLACE_M = 0.01  # m footprints must keep apart: closer, two objects are at the same place


def check_objects(sort: SortConfig, names, option: str = "--objects", at_once: bool = True) -> tuple[str, ...]:
    """The names, each a known object of a sort class, at most once; `at_once` (the objects of one
    episode, not a pool to draw from): no more than fit on the table."""
    names = tuple(names)
    for name in names:
        trash_spec(name)
        try:
            sort.class_of(name)
        except ValueError as exc:   # an object the [sort] table of --config leaves out
            raise ValueError(f"{option}: {exc}") from None
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ValueError(f"{option}: each object at most once, {', '.join(twice)} given twice")
    if at_once and not 1 <= len(names) <= sort.max_objects:
        raise ValueError(f"{option}: {len(names)} objects; 1 to {sort.max_objects} fit on the table at once "
                         "(config field 'sort.max_objects')")
    return names


def check_starts(sort: SortConfig, layout: Layout, names, starts, option: str = "--trash-rel") -> np.ndarray:
    """The starts (n, 2), each on the table, off the base and out of every pan, no two at the same place."""
    starts = np.asarray(starts, dtype=float)
    if starts.shape != (len(names), 2) or not np.all(np.isfinite(starts)):
        raise ValueError(f"{option}: give one start per object ({len(names)}), got {len(starts)}")
    radii = [trash_spec(name).footprint_radius() for name in names]
    for name, (x, y), r in zip(names, starts, radii):
        problem = layout.start_problem(x, y, margin=r)
        if problem:
            raise ValueError(f"{option}: {name} at ({x:.3f}, {y:.3f}) m {problem}")
        for c in sort.classes:
            if pan_layout(layout, c).in_dustpan(x, y):
                raise ValueError(f"{option}: {name} at ({x:.3f}, {y:.3f}) m starts in the collection point "
                                 f"of {c.name!r}")
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.hypot(*(starts[i] - starts[j])) < radii[i] + radii[j] + SAME_PLACE_M:
                raise ValueError(f"{option}: {names[i]} and {names[j]} are at the same place "
                                 f"({np.hypot(*(starts[i] - starts[j])):.3f} m apart)")
    return starts


def region_point(sort: SortConfig, a: float, b: float) -> np.ndarray:
    """A point given relative to the sort task's start region: (0, 0) and (1, 1) its corners."""
    return relative_point(sort.region_min, sort.region_max, a, b)


def draw_starts(rng: np.random.Generator, sort: SortConfig, n: int) -> np.ndarray:
    """n starts uniform in the start region, every two at least min_spacing apart."""
    for _ in range(DRAWS):
        starts = np.array([region_point(sort, *rng.uniform(0.0, 1.0, size=2)) for _ in range(n)])
        gaps = [np.hypot(*(starts[i] - starts[j])) for i in range(n) for j in range(i + 1, n)]
        if min(gaps, default=np.inf) >= sort.min_spacing:
            return starts
    raise ValueError(f"{n} objects do not fit in the sort region {sort.region_min}-{sort.region_max} at "
                     f"{sort.min_spacing} m from each other (config fields 'sort.region_*', 'sort.min_spacing')")


def draw_objects(rng: np.random.Generator, sort: SortConfig, pool, n: int) -> tuple[str, ...]:
    """n distinct objects of the pool, of at least two classes."""
    pool = check_objects(sort, pool, at_once=False)
    if len({sort.class_of(name).name for name in pool}) < 2:
        raise ValueError(f"--objects: {', '.join(pool)} are of one class; a sort episode needs two")
    if not 2 <= n <= min(len(pool), sort.max_objects):
        raise ValueError(f"--objects-per-episode: {n}; give 2 to {min(len(pool), sort.max_objects)} "
                         f"(the pool's size and config field 'sort.max_objects')")
    while True:  # terminates: the pool holds two classes and n >= 2
        names = tuple(pool[i] for i in rng.permutation(len(pool))[:n])
        if len({sort.class_of(name).name for name in names}) >= 2:
            return names


def draw_episodes(episodes: int, seed: int, sort: SortConfig, pool, per_episode: int) -> list[tuple]:
    """(names, starts) of every episode, from the seed alone."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(episodes):
        names = draw_objects(rng, sort, pool, per_episode)
        out.append((names, draw_starts(rng, sort, per_episode)))
    return out
