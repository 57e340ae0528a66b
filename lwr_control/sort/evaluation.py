"""`lwr eval --task sort`: many seeded sort episodes on both cores, summarised as one JSON object.

Each episode's objects are drawn from the pool (at least two classes) and their starts in the
sort region, from the seed alone (episodes.py). Over the episodes: the share with every object
in its class's collection point (all_sorted_rate), the share of objects sorted
(object_sorted_rate), the share of swept objects whose class was right at their first sweep
(classification_accuracy; the oracle reads the true class, so this is 1 by construction for it), the
time each sorted object took, the camera policy's image error on the objects it saw (pixel_error,
pixels of a 200x200 frame) and sightings of kinds not on the table (phantom_detections), and the
gate's account (violations, stops).

With `out`, as `lwr eval --task sweep` (tools/evaluation.py): run.json (sort_eval_settings) first,
then episodes.jsonl, one line per episode as it ends; `resume` runs only the episodes not there,
`shard` one share of them, `backend` ray on Ray actors; an episode whose worker died twice is
recorded with stop_reason "worker_died", its objects' outcomes unknown (null), and the run goes on.
"""
from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..config import SweepConfig
from ..episode import DEFAULT_TEACHER, DEFAULT_WEIGHTS
from ..tools.backends import LOCAL, Backend
from ..tools.evaluation import OUTPUTS, RUN_MANIFEST, mean_of_episodes
from ..tools.jsonl_results import EPISODES, prepare_results, read_records, store_records, summarised
from ..tools.kill_switch import maybe_kill
from ..tools.parallel import WorkerLost
from ..tools.run_settings import digest, episode_settings, scene_settings
from ..tools.shards import WHOLE, Shard, check_share
from ..world.scenery import SceneOptions
from .episodes import draw_episodes
from .random_push import RandomPush, draw_sort_pushes
from .runner import check_sort_policy, check_sort_scene, detector_path, load_sort_detector, run_sort

OUTCOMES = ("sorted", "wrong_bin", "on_table", "off_table")


def _run_one(stack, job) -> dict:
    index, names, starts, pushes, policy, weights, scenery = job
    maybe_kill(index)
    s = run_sort(stack, names, starts, policy=policy, weights=weights, scenery=scenery,
                 person=RandomPush(pushes, names, stack.config.sort.min_spacing, stack.config.control_dt))
    return {"index": index, "objects": s["objects"], "time_per_object_s": s["time_per_object_s"],
            "disturbances": s["disturbances"], "pushes_skipped": s["pushes_skipped"],
            "all_sorted": s["all_sorted"], "success": s["all_sorted"], "sweeps": len(s["sweeps"]),
            "stop_reason": s["stop_reason"],
            "violations": s["violations"], "following_error_max_rad": s["following_error"]["max_rad"],
            "limit_interventions": s["statuses"].get("limited", 0), "sim_time_s": s["sim_time_s"],
            "pixel_error": s["pixel_error"], "phantom_detections": s["phantom_detections"],
            "wall_time_s": s["wall_time_s"], "scenery": s["scenery"]}


def worker_died_record(job, lost: WorkerLost, sort) -> dict:
    """The record of an episode whose workers died on it: nothing sorted, each outcome unknown."""
    index, names, starts, _, _, _, scenery = job
    objects = [{"name": name, "class_true": sort.class_of(name).name, "class_predicted": None, "outcome": None,
                "start": [float(v) for v in start], "final": None} for name, start in zip(names, starts)]
    return {"index": index, "objects": objects, "time_per_object_s": [None] * len(names), "disturbances": [],
            "pushes_skipped": 0, "all_sorted": False, "success": False, "sweeps": 0, "stop_reason": "worker_died",
            "worker_died": True,
            "worker_error": lost.message, "violations": 0, "following_error_max_rad": None, "limit_interventions": 0,
            "sim_time_s": None, "pixel_error": None, "phantom_detections": 0, "wall_time_s": None,
            "scenery": scenery.as_dict()}


def sort_eval_settings(policy: str, episodes: int, seed: int, pool, per_episode: int, disturb_rate: float,
                       weights, config: SweepConfig, scene: SceneOptions) -> dict:
    """What defines a sort evaluation's records (its run.json): the options, the detector's digest,
    the episode settings and the [sort] table; not the workers or the shard."""
    detector = None if policy == "teacher" else detector_path(weights)
    return {"command": "lwr eval", "task": "sort", "policy": policy, "episodes": episodes, "seed": seed,
            "objects": list(pool), "objects_per_episode": per_episode, "disturb_rate": disturb_rate,
            "push_style": "teleport", "scene": scene_settings(scene),
            "weights": None if weights is None else str(weights),
            "weights_sha256": None if detector is None else digest(detector),
            "episode": episode_settings(config), "sort": asdict(config.sort)}


def evaluate_sort(episodes: int, seed: int, pool, per_episode: int, policy: str = "cnn",
                  config: SweepConfig = SweepConfig(video=False), workers: int = 2, progress=None,
                  disturb_rate: float = 0.0, weights=None, out: Path | None = None, resume: bool = False,
                  overwrite: bool = False, shard: Shard = WHOLE, backend: Backend = LOCAL,
                  scene: SceneOptions = SceneOptions()) -> dict:
    """Run the episodes (in `workers` processes) and summarise them; a person pushes objects,
    `disturb_rate` pushes per second (random_push.py); `weights`: the detector's for policy cnn;
    `out`, `resume`, `shard`: see the module; `backend`: where the episodes run (tools/backends.py);
    `scene`: each episode's scenery (one for all, or with seed None one per episode), no distractors."""
    check_sort_scene(scene)
    check_sort_policy(policy)
    if policy != "teacher":   # a missing or foreign weights file: refused before anything is written
        load_sort_detector(weights)
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    check_share(shard, episodes)
    drawn = draw_episodes(episodes, seed, config.sort, pool, per_episode)
    if out is not None:
        prepare_results(out, OUTPUTS, RUN_MANIFEST, sort_eval_settings(policy, episodes, seed, pool, per_episode,
                        disturb_rate, weights, config, scene), resume, overwrite, "evaluation")
    records = read_records(out / EPISODES, range(episodes), seed) if out is not None else {}
    jobs = [(i, names, starts, draw_sort_pushes(seed, i, disturb_rate, len(names)), policy, weights,
             scene.scenery(config.scene, seed, i))
            for i, (names, starts) in enumerate(drawn) if shard.holds(i) and i not in records]
    t0 = time.perf_counter()

    def record_of(position, result) -> dict:
        job = jobs[position]
        return {**(worker_died_record(job, result, config.sort) if isinstance(result, WorkerLost) else result),
                "seed": seed}

    stream = backend.stream(_run_one, jobs, config, workers, DEFAULT_TEACHER, DEFAULT_WEIGHTS)
    store_records(stream, len(jobs), out, record_of, records, progress)
    return {"task": "sort", "policy": policy, "seed": seed, "objects": list(pool), "objects_per_episode": per_episode,
            "disturb_rate": disturb_rate, "push_style": "teleport", "scene": scene.as_dict(),
            **summarised(summarise, records, out, time.perf_counter() - t0, len(jobs))}


def summarise(results: list[dict], wall: float, ran: int) -> dict:
    """The evaluation's figures over `results`, `ran` of them run now (the others read back by a resume)."""
    objects = [o for r in results for o in r["objects"]]
    swept = [o for o in objects if o["class_predicted"] is not None]
    # an object carried into its pan by another's sweep took no sweep of its own (time None)
    sorted_times = [t for r in results for o, t in zip(r["objects"], r["time_per_object_s"])
                    if o["outcome"] == "sorted" and t is not None]
    walls = [r["wall_time_s"] for r in results if r["wall_time_s"] is not None]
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
                   "stops": int(sum(r["stop_reason"] not in (None, "worker_died") for r in results)),
                   "max_following_error_rad": max((r["following_error_max_rad"] for r in results
                                                   if r["following_error_max_rad"] is not None), default=None),
                   "limit_interventions": int(sum(r["limit_interventions"] for r in results))},
        "workers_died": int(sum(bool(r.get("worker_died")) for r in results)),
        "timing": {"wall_time_s": wall, "episodes_run": ran, "episodes_per_minute": 60 * ran / wall if wall else None,
                   "mean_episode_wall_time_s": float(np.mean(walls)) if walls else None},
    }

