"""`lwr eval`: a policy over many seeded episodes."""
from __future__ import annotations

from pathlib import Path

from .common import (POLICY_CHOICES, add_config_option, add_push_style_option, add_scene_options, check_resume,
                     check_teacher, check_weights, command_line, disturb_rate, episode_count, finite, lazy_progress,
                     object_names, output_path, positive_int, print_json, scene_options, seed_int, sweep_config)
from .scale_options import add_scale_options, backend_of

def add(sub) -> None:
    ev = sub.add_parser("eval", help="evaluate a policy over many seeded episodes",
                        description="Run N episodes drawn from --seed (start positions, objects) on both cores "
                                    "and print the success rate, per-episode results, safety counts and timing.")
    ev.add_argument("--task", default="sweep", choices=["sweep", "sort"],
                    help="sweep = one trash object into the dustpan; sort = --objects-per-episode objects drawn from "
                         "--objects (at least two classes), each swept into its class's collection point "
                         "(docs/sorting.md)")
    ev.add_argument("--policy", choices=POLICY_CHOICES,
                    help="the policy to evaluate (default teacher); --task sort: cnn (its default) = the object "
                         "detector on the camera frame, teacher = the sort teacher at the true positions and classes")
    ev.add_argument("--episodes", type=episode_count, default=20, help="number of episodes, 1-1000000")
    ev.add_argument("--seed", type=seed_int, default=0, help="seed of the starts, objects and pushes")
    ev.add_argument("--objects", type=object_names,
                    help="comma-separated object names, one drawn per episode (default marker); --task sort: the "
                         "pool each episode's objects are drawn from, of two classes at least: each episode holds "
                         "two (default: every object of the [sort] classes)")
    ev.add_argument("--objects-per-episode", type=positive_int, metavar="N",
                    help="--task sort: objects on the table in each episode, 2-4 (default 3)")
    ev.add_argument("--region", choices=["inside", "outside", "all"],
                    help="where the starts are drawn: inside the region (default), in a ring around it, or both; "
                         "--task sort: always its own [sort] region")
    ev.add_argument("--disturb-rate", type=disturb_rate, default=0.0, metavar="R",
                    help="pushes of the trash per second while the arm approaches it (0.5-3 s; each 3-6 cm in a "
                         "random direction, drawn from the seed); --task sort: pushes of the objects per second "
                         "while the arm works (teleport; docs/sorting.md); default 0: none")
    add_push_style_option(ev)
    add_scene_options(ev, allow_random=True)
    ev.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    ev.add_argument("--weights", type=Path, help="cnn or convrnn weights (default: the policy's model shipped "
                                                 "for each episode's object); --task sort: the object detector's "
                                                 "(default: the shipped one)")
    add_config_option(ev)
    ev.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    ev.add_argument("--plot", type=Path, metavar="FILE",
                    help="also draw success and pixel error per scene condition (texture, light, camera offset, "
                         "distractors, noise) into this file (.png, .pdf or .svg); refused if it exists")
    ev.add_argument("--out", type=output_path, metavar="DIR",
                    help="also write DIR/run.json (the settings, first), DIR/episodes.jsonl (one JSON line per "
                         "episode as it ends: index, seed, success, final_distance_m, ...), then DIR/summary.json "
                         "(the JSON object --json prints) and DIR/success_map.png (the start positions on the table "
                         "coloured by outcome: success, miss, each kind of stop); --task sort: run.json, "
                         "episodes.jsonl (index, seed, objects, all_sorted, ...) and summary.json")
    again = ev.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="continue the evaluation in --out: run only the episodes not in its episodes.jsonl "
                            "(refused if its run.json holds other settings), then summarise them all; also merges "
                            "shards: their episodes.jsonl lines concatenated beside one shard's run.json")
    again.add_argument("--overwrite", action="store_true", help="replace an earlier evaluation in --out")
    add_scale_options(ev, "episode")
    ev.add_argument("--json", action="store_true", help="print one JSON object")


PLOT_FORMATS = (".png", ".pdf", ".svg")  # what --plot writes (by its name's ending)


def run(args) -> int:
    from ..episode import DEFAULT_TEACHER
    from ..tools.evaluation import evaluate

    if args.task == "sort":
        from .sort import eval_sort_command

        return eval_sort_command(args)
    if args.objects_per_episode is not None:
        raise ValueError("--objects-per-episode is for --task sort; --task sweep has one object per episode")
    args.policy = args.policy or "teacher"
    check_weights(args.policy, args.weights)
    objects, args.region = args.objects or ["marker"], args.region or "inside"
    scene, config = scene_options(args), sweep_config(args.config, video=False)
    check_teacher(args.teacher, args.policy, config)
    if args.plot is not None and (args.plot.exists() or not args.plot.parent.is_dir()):
        raise ValueError(f"--plot {args.plot}: " + ("exists; give a new name" if args.plot.exists()
                                                     else "its folder does not exist"))
    if args.plot is not None and args.plot.suffix.lower() not in PLOT_FORMATS:
        raise ValueError(f"--plot {args.plot}: give a name ending in {', '.join(PLOT_FORMATS)}")
    check_resume(args)
    backend = backend_of(args)
    # the bar is made on the first episode, after the folder was checked, so an error stays one line
    with lazy_progress(f"eval {args.policy}", "episode", args.json) as progress:
        result = evaluate(args.policy, args.episodes, args.seed, objects, region=args.region, config=config,
                          workers=args.workers, teacher_path=args.teacher or DEFAULT_TEACHER, progress=progress,
                          weights_path=args.weights, disturb_rate=args.disturb_rate, scene=scene,
                          push_style=args.push_style, out=args.out, resume=args.resume, overwrite=args.overwrite,
                          shard=args.shard, backend=backend)
    result["command"] = command_line()
    if args.plot is not None:
        _plot(result, args.plot)
    if args.out is not None:
        _write_out(result, args.out, config.scene)
    if args.json:
        print_json(result)
    else:
        s = result["safety"]
        print(f"{args.policy}: {result['successes']}/{len(result['episodes'])} episodes succeeded "
              f"({100 * result['success_rate']:.1f} %), region {args.region}; safety violations {s['violations']}, "
              f"stops {s['stops']}; {result['timing']['wall_time_s']:.0f} s")
        if result["disturbed_episodes"]:
            print(f"{result['disturbed_episodes']} episodes had the trash pushed (rate {args.disturb_rate}/s, "
                  f"{args.push_style}); {result['pushes_skipped']} of {result['pushes']} pushes skipped")
    return 0


def _write_out(result: dict, out: Path, layout) -> None:
    """summary.json and the success map, drawn on the table of the evaluation's `layout` (its [scene])."""
    from perception.outputs import write_json

    from ..tools.success_map import plot_success_map

    write_json(out / "summary.json", finite(result))
    plot_success_map(result, out / "success_map.png", layout)


def _plot(result: dict, path: Path) -> None:
    from perception.conditions import plot_conditions
    from perception.outputs import atomic_write

    title = f"lwr eval --policy {result['policy']}: {result['successes']}/{len(result['episodes'])} episodes"
    atomic_write(path, lambda p: plot_conditions(result["conditions"], p, title))
