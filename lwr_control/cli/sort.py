"""`lwr run --task sort` and `lwr eval --task sort`: the sort task's episodes (lwr_control/sort/).

The policy is cnn (the object detector on the camera frame, sort/camera_policy.py; --weights names
its file) or teacher (the sort teacher at the true positions and classes). The options that only the
sweeping task has yet (the convrnn, the perception server, the hand, the Rerun recording,
distractors) are refused with one line.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .common import (check_resume, check_weights, command_line, lazy_progress, print_json, progress_bar,
                     run_folder, scene_options, scenery_from_args, stop_note, stoppable, sweep_config)

NOT_YET = "is not there yet for --task sort"


def _refuse(given: dict) -> None:
    """One line for the first option given that --task sort does not take."""
    for option, value in given.items():
        if value:
            raise ValueError(f"{option} {NOT_YET}")


def _starts(args, sort, names) -> np.ndarray:
    """One start per object: --trash-xy in metres, --trash-rel relative to the sort region, or drawn from --seed."""
    from ..sort.episodes import draw_starts, region_point

    given = args.trash_xy or ([region_point(sort, *ab) for ab in args.trash_rel] if args.trash_rel else None)
    if given is None:
        return draw_starts(np.random.default_rng(args.seed), sort, len(names))
    option = "--trash-xy" if args.trash_xy else "--trash-rel"
    if len(given) != len(names):
        raise ValueError(f"{option}: give one per object ({len(names)} for --objects {','.join(names)}), "
                         f"got {len(given)}")
    return np.asarray(given, dtype=float)


def check_sort_reach(config, path: Path | None) -> None:
    """Every collection point of the [sort] table and its start region within the arm's reach, before
    any episode starts (a worker would meet it only in its first episode); `path`: the --config file."""
    from ..episode.stack import arm_ik
    from ..sort.task import check_reach

    try:
        check_reach(arm_ik(config), config.scene, config.sort)
    except ValueError as exc:
        raise ValueError(f"config file {path}: {exc}" if path else str(exc)) from None


def run_sort_command(args) -> int:
    from perception.outputs import prepare_folder

    from ..episode import Stack
    from ..episode.recorder import OUTPUTS
    from ..sort.episodes import check_objects
    from ..sort.runner import check_inputs, check_sort_policy, run_sort, sort_config, sort_policy
    from .run import check_event_times

    policy = args.policy or "cnn"
    check_sort_policy(policy)
    check_weights(policy, args.weights, ("cnn",))
    _refuse({"--object": args.object, "--teacher": args.teacher,
             "--duration (the [sort] table's time_per_object sets it)": args.duration is not None,
             "--push-style hand": args.push_style == "hand", "--rerun": args.rerun,
             "--remote-perception": args.remote_perception, "--distractors": args.distractors})
    if args.objects is None:
        raise ValueError("--task sort needs --objects A,B,... (e.g. --objects paper_ball,bottle_cap,sponge)")
    stack = Stack(sweep_config(args.config, video=not args.no_video))
    config = stack.config
    try:
        names = check_objects(config.sort, args.objects)
        names, starts, _ = check_inputs(stack, names, _starts(args, config.sort, names), args.disturb,
                                        "--trash-xy" if args.trash_xy else "--trash-rel")
        episode_config = sort_config(config, len(names))
        check_event_times(episode_config, args.disturb, args.fault)
        scenery = scenery_from_args(args, config.scene)
        sort_policy(policy, episode_config, stack.layout, args.weights)  # a bad weights file: nothing written
        out = run_folder(args.out)
        with stoppable(stack):   # listening before anything is written (lwr run's sweep does the same)
            prepare_folder(out, OUTPUTS, args.overwrite, "run")
            bar, progress = progress_bar(episode_config.n_ticks, "sort", "tick", args.json, every=250)
            try:
                summary = run_sort(stack, names, starts, policy=policy, weights=args.weights, out_dir=out,
                                   progress=progress, disturbances=args.disturb, faults=args.fault,
                                   scenery=scenery, meta={"seed": args.seed}, realtime=args.realtime)
            finally:
                bar.close()
    finally:
        stack.close()
    if args.json:
        print_json(summary)
    else:
        each = ", ".join(f"{o['name']} {o['outcome']}" for o in summary["objects"])
        print(f"{policy} policy, sort: {summary['objects_sorted']}/{len(names)} objects sorted ({each})"
              f"{stop_note(summary)}; outputs in {out}/")
    return 0


def eval_sort_command(args) -> int:
    from perception.outputs import finite, write_json

    from ..sort.evaluation import evaluate_sort
    from ..sort.runner import check_sort_policy
    from .scale_options import backend_of

    policy = args.policy or "cnn"
    check_sort_policy(policy)   # first: a policy of the sweep task would otherwise be told about its --weights
    check_weights(policy, args.weights, ("cnn",))
    _refuse({"--region": args.region, "--push-style hand": args.push_style == "hand",
             "--teacher": args.teacher, "--plot": args.plot})
    check_resume(args)
    backend, scene = backend_of(args), scene_options(args)
    config = sweep_config(args.config, video=False)
    check_sort_reach(config, args.config)
    pool = args.objects or list(config.sort.members)
    with lazy_progress(f"eval sort {policy}", "episode", args.json) as progress:
        result = evaluate_sort(args.episodes, args.seed, pool, args.objects_per_episode or 3, policy, config,
                               workers=args.workers, progress=progress, disturb_rate=args.disturb_rate,
                               weights=args.weights, out=args.out, resume=args.resume, overwrite=args.overwrite,
                               shard=args.shard, backend=backend, scene=scene)
    result["command"] = command_line()
    if args.out is not None:
        write_json(args.out / "summary.json", finite(result))
    if args.json:
        print_json(result)
    else:
        s, t = result["safety"], result["time_per_object_s"]["max"]
        slowest = f"at most {t:.1f} s per sorted object" if t is not None else "no object sorted"
        print(f"sort, {policy}: {100 * result['all_sorted_rate']:.1f} % of {args.episodes} episodes all sorted, "
              f"{100 * result['object_sorted_rate']:.1f} % of objects; {slowest}; "
              f"safety violations {s['violations']}, stops {s['stops']}; {result['timing']['wall_time_s']:.0f} s")
        if args.disturb_rate:
            print(f"{result['disturbed_episodes']} episodes had an object pushed by a person "
                  f"(rate {args.disturb_rate}/s, teleport); {result['pushes_skipped']} drawn pushes not made")
    return 0
