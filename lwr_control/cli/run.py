"""`lwr run`: one simulated sweep with its video, log, plot and summary."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..events import Disturbance, Fault
from . import camera_check
from .common import (POLICY_CHOICES, add_config_option, add_push_style_option, add_scene_options, add_trash_options,
                     check_teacher, check_trash_start, check_weights, duration_s, object_name, object_names,
                     output_path, parsed_by, print_json, progress_bar, run_folder, scenery_from_args, seed_int,
                     stop_note, stoppable, sweep_config)


def add(sub) -> None:
    from ..policies.remote import DEFAULT_ENDPOINT

    run = sub.add_parser("run", help="run one simulated sweeping episode (video, log, summary)",
                         description="Run one episode in the simulator and write episode.mp4, log.csv and "
                                     "summary.json into --out.")
    run.add_argument("--task", default="sweep", choices=["sweep", "sort"],
                     help="sweep = one trash object into the dustpan (the thesis' task); sort = several objects "
                          "(--objects), each swept into its class's collection point (docs/sorting.md)")
    run.add_argument("--objects", type=object_names, metavar="A,B,...",
                     help="--task sort: the objects on the table, comma-separated (1 to 4, each once, each of a "
                          "[sort] class; by default paper = paper_ball, cardboard; rest = bottle_cap, sponge, "
                          "marker); their "
                          "starts are drawn from --seed unless given by --trash-rel/--trash-xy")
    run.add_argument("--policy", choices=POLICY_CHOICES,
                     help="what shapes the motion: cnn = the thesis' CNN on the camera image (default for "
                          "--task sweep); "
                          "convrnn = the thesis' first network (CONVRNN, Fig. 2.6) on the camera image; "
                          "teacher = the GMR teacher fed with the true trash position; demo = the scripted "
                          "demonstration for the true start; straight = zero forcing (the straight line H -> G). --task sort: "
                          "cnn (its default) = the object detector on the camera frame; teacher = the sort teacher "
                          "at the true positions and classes")
    run.add_argument("--weights", type=Path, help="cnn or convrnn weights (default: the policy's model shipped "
                                                  "for --object: cnn marker or real-objects, convrnn marker); "
                                                  "--task sort: the object detector's (default: the shipped one)")
    run.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    run.add_argument("--object", type=object_name, help="--task sweep: the trash object: marker (default), sponge, paper_ball, "
                                      "bottle_cap, cardboard")
    add_trash_options(run, per_object=True)
    add_scene_options(run, allow_random=False)
    run.add_argument("--seed", type=seed_int, default=0, help="seed of every random choice (default 0)")
    run.add_argument("--out", type=output_path, help="output folder (default runs/<timestamp>/)")
    run.add_argument("--overwrite", action="store_true",
                     help="replace an earlier run's files in --out (and an existing --rerun file)")
    run.add_argument("--rerun", type=Path, metavar="FILE.rrd",
                     help="also record the episode for the Rerun viewer ('rerun FILE.rrd'): the arm from the URDF "
                          "moving, the camera frames with the predicted trash position, the forcing terms beside "
                          "the teacher's, the safety gate's status and stops; needs the extra 'viewer'")
    add_config_option(run)
    run.add_argument("--duration", type=duration_s, help="simulated seconds (default 10)")
    run.add_argument("--disturb", action="append", default=[], metavar="T:DX:DY[:OBJECT]",
                     type=parsed_by(Disturbance.parse),
                     help="move the trash by DX, DY metres at T seconds, like a person's hand (repeatable); "
                          "--task sort: the OBJECT named, else the one being swept at T")
    add_push_style_option(run)
    run.add_argument("--fault", action="append", default=[], metavar="KIND@T", type=parsed_by(Fault.parse),
                     help="inject a fault at T seconds: camera-freeze, perception-nan, perception-crash, "
                          "target-jump, stop-button or arm-blocked (A1 seized: the arm cannot follow; the "
                          "following-error supervision stops it) (repeatable); each ends in a controlled stop")
    run.add_argument("--realtime", action="store_true",
                     help="pace the episode to the wall clock, so a person can press 'lwr stop' in time")
    run.add_argument("--no-video", action="store_true", help="skip episode.mp4 (faster)")
    run.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    run.add_argument("--skip-camera-check", action="store_true",
                     help="move without first checking the camera's pose ('lwr camera-check'); by default a "
                          "camera off its calibrated pose refuses the run (exit 3, the summary only)")
    run.add_argument("--remote-perception", nargs="?", const=DEFAULT_ENDPOINT, metavar="ENDPOINT",
                     help="run the camera-driven policy in a perception server ('lwr perception-server') "
                          f"at ENDPOINT (default {DEFAULT_ENDPOINT}; loopback tcp or ipc://PATH)")


def run(args) -> int:
    from perception.outputs import prepare_folder

    from ..episode import DEFAULT_TEACHER, Stack, default_weights
    from ..episode.recorder import OUTPUTS as RUN_OUTPUTS
    from ..episode.rerun_log import rerun_recording
    from ..episode.task import trash_start

    if args.task == "sort":
        from .sort import run_sort_command

        return run_sort_command(args)
    args.object, args.policy = _sweep_options(args)
    check_weights(args.policy, args.weights)
    config = sweep_config(args.config, args.duration, video=not args.no_video)
    check_teacher(args.teacher, args.policy, config)
    start = trash_start(config.scene, np.random.default_rng(args.seed), trash_xy=args.trash_xy and args.trash_xy[0],
                        trash_rel=args.trash_rel and args.trash_rel[0])
    check_trash_start(args, config.scene, start, args.object)
    out = run_folder(args.out)
    disturbances, faults = args.disturb, args.fault
    check_event_times(config, disturbances, faults)
    _check_rerun_file(args.rerun, args.overwrite)
    scenery = scenery_from_args(args, config.scene)
    stack = Stack(config, teacher_path=args.teacher or DEFAULT_TEACHER,
                  weights_path=args.weights or default_weights(args.policy, args.object), remote=args.remote_perception)
    # fail on a missing teacher or weights file, or on no perception server, before anything is written
    stack.policy(args.policy, start).close()
    check = None if args.skip_camera_check else camera_check.check(stack, args.object, scenery, start)
    try:
        # the stop button listens before anything is written: a socket another controller holds
        # leaves an earlier run's folder as it was
        with stoppable(stack):
            prepare_folder(out, RUN_OUTPUTS, args.overwrite, "run")
            if check is not None and not check["within"]:
                return camera_check.refuse_run(out, check, {"policy": args.policy, "object": args.object,
                                                            "seed": args.seed, "trash_start": [float(v) for v in start],
                                                            "scenery": scenery.as_dict()}, args.json)
            bar, progress = progress_bar(config.n_ticks, "episode", "tick", args.json, every=250)
            try:
                with rerun_recording(args.rerun) as hooks:
                    summary = stack.run(args.policy, args.object, start, out_dir=out, progress=progress,
                                        meta={"seed": args.seed}, disturbances=disturbances, faults=faults,
                                        realtime=args.realtime, scenery=scenery, push_style=args.push_style,
                                        hooks=hooks)
            finally:
                bar.close()
    finally:
        stack.close()
    return _report(summary, out, args.json)


def _report(summary: dict, out: Path, as_json: bool) -> int:
    """Print the run's outcome; the exit status (REFUSED when the activation check kept the arm still)."""
    if as_json:
        print_json(summary)
    else:
        verdict = "trash in the dustpan" if summary["success"] else "trash NOT in the dustpan"
        print(f"{summary['policy']} policy, {summary['object']}: {verdict}{stop_note(summary)}; outputs in {out}/")
    if summary["refused"]:
        print(f"lwr run: refused: {summary['reason']}", file=sys.stderr)
        return camera_check.REFUSED
    return 0


def _sweep_options(args) -> tuple[str, str]:
    """The object and policy of --task sweep (defaults: marker, cnn), its options of --task sort refused."""
    if args.objects is not None:
        raise ValueError("--objects is for --task sort; --task sweep takes one --object")
    for option, given in (("--trash-xy", args.trash_xy), ("--trash-rel", args.trash_rel)):
        if given and len(given) > 1:
            raise ValueError(f"{option}: --task sweep takes one start, got {len(given)}")
    targets = [d for d in args.disturb if d.target is not None]
    if targets:
        raise ValueError(f"--disturb {targets[0].t:g}:{targets[0].dx:g}:{targets[0].dy:g}:{targets[0].target}: "
                         "OBJECT is for --task sort; --task sweep moves its one trash object")
    return args.object or "marker", args.policy or "cnn"


def check_event_times(config, disturbances, faults) -> None:
    """A push or fault after the episode's last tick is a mistake, named before anything runs."""
    from ..events import after_end

    for option, events in (("--disturb", disturbances), ("--fault", faults)):
        late = [e for e in events if after_end(e.t, config)]
        if late:
            raise ValueError(f"{option}: time {late[0].t:g} s is after the episode's last control tick "
                             f"(duration {config.duration:g} s)")


def _check_rerun_file(path, overwrite: bool) -> None:
    """--rerun FILE.rrd: a new .rrd file (or --overwrite) and rerun-sdk installed, before anything runs."""
    from perception.outputs import prepare_file

    from ..episode.rerun_log import import_rerun

    if path is None:
        return
    if path.suffix != ".rrd":
        raise ValueError(f"--rerun {path}: the file name must end in .rrd (the viewer goes by it)")
    prepare_file(path, overwrite, option="--rerun")
    import_rerun()
