"""`lwr eval --task sort`: many seeded sort episodes on both cores, summarised as one JSON object.

Each episode's objects are drawn from the pool (at least two classes) and their starts in the
sort region, from the seed alone (episodes.py). Over the episodes: the share with every object
in its class's collection point (all_sorted_rate), the share of objects sorted
(object_sorted_rate), the share of swept objects whose class was right at their first sweep
(classification_accuracy; the oracle reads the true class, so this is 1 by construction for it), the
time each sorted object took, the camera policy's image error on the objects it saw (pixel_error,
pixels of a 200x200 frame) and sightings of kinds not on the table (phantom_detections), and the
gate's account (violations, stops).
"""
from __future__ import annotations

import time

import numpy as np

from ..config import SweepConfig
from ..tools.evaluation import mean_of_episodes
from ..tools.parallel import WorkerLost, stream_on_stacks
from .episodes import draw_episodes
from .random_push import RandomPush, draw_sort_pushes
from .runner import check_sort_policy, run_sort

OUTCOMES = ("sorted", "wrong_bin", "on_table", "off_table")


def _run_one(stack, job) -> dict:
    index, names, starts, pushes, policy, weights = job
    s = run_sort(stack, names, starts, policy=policy, weights=weights,
                 person=RandomPush(pushes, names, stack.config.sort.min_spacing, stack.config.control_dt))
    return {"index": index, "objects": s["objects"], "time_per_object_s": s["time_per_object_s"],
            "disturbances": s["disturbances"], "pushes_skipped": s["pushes_skipped"],
            "all_sorted": s["all_sorted"], "sweeps": len(s["sweeps"]), "stop_reason": s["stop_reason"],
            "violations": s["violations"], "following_error_max_rad": s["following_error"]["max_rad"],
            "limit_interventions": s["statuses"].get("limited", 0), "sim_time_s": s["sim_time_s"],
            "pixel_error": s["pixel_error"], "phantom_detections": s["phantom_detections"],
            "wall_time_s": s["wall_time_s"]}


def evaluate_sort(episodes: int, seed: int, pool, per_episode: int, policy: str = "cnn",
                  config: SweepConfig = SweepConfig(video=False), workers: int = 2, progress=None,
                  disturb_rate: float = 0.0, weights=None) -> dict:
    """Run the episodes (in `workers` processes) and summarise them; a person pushes objects,
    `disturb_rate` pushes per second (random_push.py); `weights`: the detector's for policy cnn."""
    check_sort_policy(policy)
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    drawn = draw_episodes(episodes, seed, config.sort, pool, per_episode)
    jobs = [(i, names, starts, draw_sort_pushes(seed, i, disturb_rate, len(names)), policy, weights)
            for i, (names, starts) in enumerate(drawn)]
    records: dict[int, dict] = {}
    t0 = time.perf_counter()
    for k, (position, result) in enumerate(stream_on_stacks(_run_one, jobs, config, workers), 1):
        if isinstance(result, WorkerLost):
            raise RuntimeError(f"sort episode {position}: its worker died ({result.message})")
        records[position] = {**result, "seed": seed}
        if progress:
            progress(k, len(jobs))
    results = [records[i] for i in sorted(records)]
    return {"task": "sort", "policy": policy, "seed": seed, "objects": list(pool), "objects_per_episode": per_episode,
            "disturb_rate": disturb_rate, "push_style": "teleport", **summarise(results, time.perf_counter() - t0)}


def summarise(results: list[dict], wall: float) -> dict:
    objects = [o for r in results for o in r["objects"]]
    swept = [o for o in objects if o["class_predicted"] is not None]
    # an object carried into its pan by another's sweep took no sweep of its own (time None)
    sorted_times = [t for r in results for o, t in zip(r["objects"], r["time_per_object_s"])
                    if o["outcome"] == "sorted" and t is not None]
    walls = [r["wall_time_s"] for r in results]
    return {
        "all_sorted_rate": sum(r["all_sorted"] for r in results) / len(results),
        "object_sorted_rate": sum(o["outcome"] == "sorted" for o in objects) / len(objects),
        "classification_accuracy": (sum(o["class_predicted"] == o["class_true"] for o in swept) / len(swept)
                                    if swept else None),
        "outcomes": {name: sum(o["outcome"] == name for o in objects) for name in OUTCOMES},
        "disturbed_episodes": int(sum(bool(r["disturbances"]) for r in results)),
        "pushes": int(sum(len(r["disturbances"]) for r in results)),
        "pushes_skipped": int(sum(r["pushes_skipped"] for r in results)),
        "pixel_error": mean_of_episodes([r["pixel_error"] for r in results]),
        "phantom_detections": int(sum(r["phantom_detections"] for r in results)),
        "time_per_object_s": {"max": max(sorted_times, default=None),
                              "mean": float(np.mean(sorted_times)) if sorted_times else None},
        "episodes": results,
        "safety": {"violations": int(sum(r["violations"] for r in results)),
                   "stops": int(sum(r["stop_reason"] is not None for r in results)),
                   "max_following_error_rad": max(r["following_error_max_rad"] for r in results),
                   "limit_interventions": int(sum(r["limit_interventions"] for r in results))},
        "timing": {"wall_time_s": wall, "episodes_per_minute": 60 * len(results) / wall if wall else None,
                   "mean_episode_wall_time_s": float(np.mean(walls))},
    }

