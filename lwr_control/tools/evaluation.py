"""`lwr eval`: many seeded episodes of one policy on both cores, summarised as one JSON object.

The episodes are drawn from the seed alone (start positions, objects), so every policy meets the
same episodes and policies compare side by side.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.conditions import episode_summary, tabulate
from perception.outputs import finite_number

from ..config import SweepConfig
from ..episode import DEFAULT_TEACHER, POLICIES, Stack, default_weights, require_policy_files
from ..episode.stack import PUSH_STYLES
from ..episode.task import sample_relative
from ..events import Disturbance
from ..world import Layout
from ..world.scenery import SceneOptions, Scenery
from .backends import LOCAL, Backend
from .jsonl_results import EPISODES, prepare_results, read_records, store_records, summarised
from .kill_switch import maybe_kill
from .parallel import WorkerLost
from .run_settings import digest, episode_settings, scene_settings
from .shards import WHOLE, Shard, check_share


RUN_MANIFEST = "run.json"
# what `--out` holds: the settings, the records, then the summary and the map (cli/evaluate.py)
OUTPUTS = (RUN_MANIFEST, EPISODES, "summary.json", "success_map.png", ".*.partial.*")

# --disturb-rate: pushes while the blade approaches (the thesis' hand moved the sponge then), each
# by 3-6 cm in a random direction, keeping the trash within the region grown by a quarter of its size
PUSH_WINDOW_S = (0.5, 3.0)
PUSH_DISTANCE_M = (0.03, 0.06)
PUSH_BOUNDS_REL = (-0.25, 1.25)
PUSH_TRIES = 10_000


@dataclass(frozen=True)
class EpisodeSpec:
    index: int
    object_name: str
    trash_rel: tuple[float, float]
    trash_xy: tuple[float, float]
    disturbances: tuple[Disturbance, ...] = ()
    scenery: Scenery = Scenery()


def draw_pushes(rng: np.random.Generator, rate: float, trash_rel, layout: Layout) -> tuple[Disturbance, ...]:
    """A Poisson process of `rate` pushes per second over PUSH_WINDOW_S, each PUSH_DISTANCE_M long."""
    t0, t1 = PUSH_WINDOW_S
    times = np.sort(rng.uniform(t0, t1, size=rng.poisson(rate * (t1 - t0))))
    rel, pushes = np.array(trash_rel, dtype=float), []
    size = np.array(layout.region_max) - np.array(layout.region_min)
    for t in times:
        # the bounds grown to hold the trash where it is: an outside start may lie beyond them
        low, high = np.minimum(PUSH_BOUNDS_REL[0], rel), np.maximum(PUSH_BOUNDS_REL[1], rel)
        for _ in range(PUSH_TRIES):  # rejection: a push that would carry the trash too far is redrawn
            angle, length = rng.uniform(0, 2 * np.pi), rng.uniform(*PUSH_DISTANCE_M)
            d = length * np.array([np.cos(angle), np.sin(angle)])
            new = rel + d / size
            if np.all((new >= low) & (new <= high)):
                break
        else:   # in a region of the default size about one draw in four lands
            raise ValueError(f"--disturb-rate: a start region of {size[0]:g} x {size[1]:g} m is too small for "
                             f"pushes of {PUSH_DISTANCE_M[0]:g}-{PUSH_DISTANCE_M[1]:g} m")
        rel = new
        pushes.append(Disturbance(float(t), float(d[0]), float(d[1])))
    return tuple(pushes)


def episode_pushes(seed: int, index: int, rate: float, trash_rel, layout: Layout) -> tuple[Disturbance, ...]:
    """The pushes of episode (or motion) `index` of a run seeded `seed`, from their own stream, so the
    starts do not depend on the rate."""
    return draw_pushes(np.random.default_rng([seed, index, 1]), rate, trash_rel, layout) if rate else ()


def draw_episodes(n: int, seed: int, objects: list[str], region: str, layout: Layout,
                  disturb_rate: float = 0.0, scene: SceneOptions = SceneOptions()) -> list[EpisodeSpec]:
    """Starts and objects from `seed`; pushes and scenes (`scene`, see SceneOptions.scene_seed)
    from their own streams per episode, so the starts depend on neither."""
    check_disturb_rate(disturb_rate)
    starts = episode_starts(seed, objects, region)
    return [episode_spec(i, *next(starts), seed, layout, disturb_rate, scene) for i in range(n)]


def check_disturb_rate(disturb_rate: float) -> None:
    if not (finite_number(disturb_rate) and disturb_rate >= 0):
        raise ValueError(f"--disturb-rate must be a finite number >= 0 (pushes per second), got {disturb_rate}")


def episode_starts(seed: int, objects: list[str], region: str):
    """The relative start and the object of episodes 0, 1, 2, ... of a run of `seed`, in turn: the
    one stream of draw_episodes, cheap to walk (a scene is drawn only by episode_spec)."""
    rng = np.random.default_rng(seed)
    while True:
        ab = sample_relative(rng, region)
        yield ab, objects[int(rng.integers(len(objects)))]


def episode_spec(i: int, ab, name: str, seed: int, layout: Layout, disturb_rate: float,
                 scene: SceneOptions) -> EpisodeSpec:
    """Episode `i` of a run of `seed`, from its start and object (episode_starts)."""
    return EpisodeSpec(i, name, tuple(map(float, ab)), tuple(map(float, layout.region_point(*ab))),
                       episode_pushes(seed, i, disturb_rate, ab, layout), scene.scenery(layout, seed, i))


def _run_one(stack: Stack, job) -> dict:
    policy, spec, push_style = job
    maybe_kill(spec.index)
    summary = stack.run(policy, spec.object_name, spec.trash_xy, disturbances=spec.disturbances, scenery=spec.scenery,
                        push_style=push_style)
    layout = stack.layout
    final = np.array(summary["trash_final"])
    return {
        **_start_of(spec, layout),
        "success": summary["success"],
        "final_distance_m": layout.dustpan_distance(final),
        "disturbances": summary["disturbances"], "pushes_skipped": summary["pushes_skipped"],
        "pixel_error": summary["pixel_error"],
        "forcing_error": summary.get("forcing_error"),  # none without a teacher file to compare with
        "stop_reason": summary["stop_reason"], "held_s": summary["held_s"], "violations": summary["violations"],
        "following_error_max_rad": summary["following_error"]["max_rad"],
        "limit_interventions": summary["statuses"].get("limited", 0),
        "wall_time_s": summary["wall_time_s"], "scenery": summary["scenery"],
    }


def _start_of(spec: EpisodeSpec, layout: Layout) -> dict:
    return {"index": spec.index, "object": spec.object_name, "trash_rel": list(spec.trash_rel),
            "trash_start": list(spec.trash_xy), "inside_region": bool(layout.in_region(*spec.trash_xy))}


def worker_died_record(spec: EpisodeSpec, layout: Layout, lost: WorkerLost) -> dict:
    """The record of an episode whose workers died on it: a failure, stopped by "worker_died"."""
    return {**_start_of(spec, layout), "success": False, "final_distance_m": None, "disturbances": [],
            "pushes_skipped": 0, "pixel_error": None, "forcing_error": None, "stop_reason": "worker_died",
            "held_s": None, "worker_died": True, "worker_error": lost.message, "violations": 0, "following_error_max_rad": None,
            "limit_interventions": 0, "wall_time_s": None, "scenery": spec.scenery.as_dict()}


def eval_settings(policy: str, episodes: int, seed: int, objects: list[str], region: str, config: SweepConfig,
                  teacher_path, weights_path, disturb_rate: float, scene: SceneOptions, push_style: str) -> dict:
    """What defines an evaluation's records (its run.json): the options, the input files' digests
    and the episode settings; not the workers, the backend or the shard, which change none."""
    files = {"teacher_sha256": digest(teacher_path) if Path(teacher_path).is_file() else None,
             "weights": None if weights_path is None else str(weights_path),
             "weights_sha256": None if weights_path is None else digest(weights_path)}
    return {"command": "lwr eval", "policy": policy, "episodes": episodes, "seed": seed, "objects": list(objects),
            "region": region, "disturb_rate": disturb_rate, "push_style": push_style,
            "scene": scene_settings(scene), **files, "episode": episode_settings(config),
            **push_bounds(region, disturb_rate)}


def push_bounds(region: str, disturb_rate: float) -> dict:
    """What a run's manifest records of draw_pushes' bounds where starts outside the region are
    pushed: grown to hold the start, so a folder of pushes drawn before they grew (which drew
    others for such starts, or never ended) is not resumed with these; nothing where every start
    lies within the bounds, whose pushes are the same either way."""
    return {"push_bounds": "grown to hold the start"} if disturb_rate and region != "inside" else {}


def evaluate(policy: str, episodes: int, seed: int, objects: list[str], region: str = "inside",
             config: SweepConfig = SweepConfig(video=False), workers: int = 2, teacher_path=DEFAULT_TEACHER,
             progress=None, weights_path=None, disturb_rate: float = 0.0, scene: SceneOptions = SceneOptions(),
             push_style: str = "teleport", out: Path | None = None, resume: bool = False, overwrite: bool = False,
             shard: Shard = WHOLE, backend: Backend = LOCAL) -> dict:
    """Run the episodes (in `workers` processes) and summarise them; `disturb_rate` pushes per second
    (see draw_pushes) move the trash while the arm approaches it, made as `push_style` says
    (episode.stack.PUSH_STYLES); `scene` gives each episode's
    scenery (one for all, or with seed None one per episode). `weights_path` None: every
    episode's camera-driven policy loads the shipped weights of that episode's object.

    `out`: a folder for run.json (eval_settings), then episodes.jsonl, a line per episode as it
    ends (tools/jsonl_results.py); `resume` runs only the episodes not there and summarises all
    of them. `shard` runs one share of the episodes (tools/shards.py); `backend` where they run."""
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; known: {', '.join(POLICIES)}")
    check_share(shard, episodes)
    for name in objects:
        require_policy_files(policy, teacher_path, weights_path or default_weights(policy, name), config)
    specs = [s for s in draw_episodes(episodes, seed, objects, region, config.scene, disturb_rate, scene)
             if shard.holds(s.index)]
    if push_style not in PUSH_STYLES:
        raise ValueError(f"--push-style must be one of {', '.join(PUSH_STYLES)}, got {push_style!r}")
    if out is not None:
        prepare_results(out, OUTPUTS, RUN_MANIFEST, eval_settings(policy, episodes, seed, objects, region, config,
                        teacher_path, weights_path, disturb_rate, scene, push_style), resume, overwrite, "evaluation")
    records = read_records(out / EPISODES, range(episodes), seed) if out is not None else {}
    todo = [spec for spec in specs if spec.index not in records]
    t0 = time.perf_counter()
    stream = backend.stream(_run_one, [(policy, spec, push_style) for spec in todo], config, workers,
                            teacher_path, weights_path)

    def record_of(position, result) -> dict:
        spec = todo[position]
        record = worker_died_record(spec, config.scene, result) if isinstance(result, WorkerLost) else result
        return {"index": spec.index, "seed": seed, **record}

    store_records(stream, len(todo), out, record_of, records, progress)
    summary = summarised(summarise, records, out, time.perf_counter() - t0, len(todo))
    return {"policy": policy, "seed": seed, "region": region, "objects": objects, "disturb_rate": disturb_rate,
            "scene": scene.as_dict(), "push_style": push_style, **summary}


def summarise(results: list[dict], wall: float, ran: int) -> dict:
    """Success, pushes, errors, safety and timing over the records; `ran` of them ran in `wall` s
    (the others were read back by a resume)."""
    n_ok = sum(r["success"] for r in results)
    walls = [r["wall_time_s"] for r in results if r["wall_time_s"] is not None]
    return {
        "success_rate": n_ok / len(results),
        "successes": n_ok,
        "disturbed_episodes": int(sum(bool(r["disturbances"]) for r in results)),
        "pushes": int(sum(len(r["disturbances"]) for r in results)),
        "pushes_skipped": int(sum(r["pushes_skipped"] for r in results)),
        "pixel_error": mean_of_episodes([r["pixel_error"] for r in results]),
        "forcing_error": mean_of_episodes([r["forcing_error"] for r in results]),
        "conditions": tabulate([(r.get("scenery"), r) for r in results], episode_summary),
        "episodes": results,
        "safety": {"violations": int(sum(r["violations"] for r in results)),
                   "stops": int(sum(r["stop_reason"] not in (None, "worker_died") for r in results)),
                   "following_error_stops": int(sum((r["stop_reason"] or "").startswith("following-error")
                                                    for r in results)),
                   "max_following_error_rad": max((r["following_error_max_rad"] for r in results
                                                   if r["following_error_max_rad"] is not None), default=None),
                   "limit_interventions": int(sum(r["limit_interventions"] for r in results))},
        "workers_died": int(sum(bool(r.get("worker_died")) for r in results)),
        "timing": {"wall_time_s": wall, "episodes_per_minute": 60 * ran / wall if ran else None,
                   "episodes_run": ran, "mean_episode_wall_time_s": float(np.mean(walls)) if walls else None},
    }


def mean_of_episodes(values: list):
    """The mean over episodes of per-episode error dicts or lists (None where an episode had none)."""
    values = [v for v in values if v is not None]
    if not values:
        return None
    if isinstance(values[0], dict):
        return {k: float(np.mean([v[k] for v in values])) for k in values[0]}
    return np.mean(values, axis=0).tolist()
