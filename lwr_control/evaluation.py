"""`lwr eval`: many seeded episodes of one policy on both cores, summarised as one JSON object.

The episodes are drawn from the seed alone (start positions, objects), so every policy meets the
same episodes and policies compare side by side.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .config import EpisodeConfig
from .episode import DEFAULT_TEACHER, DEFAULT_WEIGHTS, POLICIES, Stack, require_policy_files
from .parallel import map_on_stacks
from .task import sample_relative
from .world import Layout


@dataclass(frozen=True)
class EpisodeSpec:
    index: int
    object_name: str
    trash_rel: tuple[float, float]
    trash_xy: tuple[float, float]


def draw_episodes(n: int, seed: int, objects: list[str], region: str, layout: Layout) -> list[EpisodeSpec]:
    rng = np.random.default_rng(seed)
    specs = []
    for i in range(n):
        ab = sample_relative(rng, region)
        xy = layout.region_point(*ab)
        specs.append(EpisodeSpec(i, objects[int(rng.integers(len(objects)))], tuple(map(float, ab)),
                                 tuple(map(float, xy))))
    return specs


def _run_one(stack: Stack, job) -> dict:
    policy, spec = job
    summary = stack.run(policy, spec.object_name, spec.trash_xy)
    layout = stack.layout
    final = np.array(summary["trash_final"])
    return {
        "index": spec.index, "object": spec.object_name, "trash_rel": list(spec.trash_rel),
        "trash_start": list(spec.trash_xy), "inside_region": bool(layout.in_region(*spec.trash_xy)),
        "success": summary["success"],
        "final_distance_m": float(np.hypot(*(final - np.array(layout.dustpan_center)))),
        "stop_reason": summary["stop_reason"], "violations": summary["violations"],
        "limit_interventions": summary["statuses"].get("limited", 0),
        "wall_time_s": summary["wall_time_s"],
    }


def evaluate(policy: str, episodes: int, seed: int, objects: list[str], region: str = "inside",
             config: EpisodeConfig = EpisodeConfig(video=False), workers: int = 2, teacher_path=DEFAULT_TEACHER,
             progress=None, weights_path=DEFAULT_WEIGHTS) -> dict:
    """Run the episodes (in `workers` processes) and summarise them."""
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; known: {', '.join(POLICIES)}")
    require_policy_files(policy, teacher_path, weights_path)
    specs = draw_episodes(episodes, seed, objects, region, Layout())
    t0 = time.perf_counter()
    results = map_on_stacks(_run_one, [(policy, spec) for spec in specs], config, workers=workers,
                            teacher_path=teacher_path, progress=progress, weights_path=weights_path)
    wall = time.perf_counter() - t0
    n_ok = sum(r["success"] for r in results)
    return {
        "policy": policy, "seed": seed, "region": region, "objects": objects,
        "success_rate": n_ok / len(results),
        "successes": n_ok,
        "episodes": results,
        "safety": {"violations": int(sum(r["violations"] for r in results)),
                   "stops": int(sum(r["stop_reason"] is not None for r in results)),
                   "limit_interventions": int(sum(r["limit_interventions"] for r in results))},
        "timing": {"wall_time_s": wall, "episodes_per_minute": 60 * len(results) / wall,
                   "mean_episode_wall_time_s": float(np.mean([r["wall_time_s"] for r in results]))},
    }
