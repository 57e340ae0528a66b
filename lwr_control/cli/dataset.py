"""`lwr dataset generate`: recorded teacher motions in the thesis' layout or the compact format;
`lwr dataset convert`: one into the other; `lwr dataset export` and `lwr dataset import`: the same
in LeRobot's dataset format (version 3.0) and back."""
from __future__ import annotations

from pathlib import Path

from .common import (add_config_option, add_push_style_option, add_scene_options, crf_int, disturb_rate, motion_count,
                     lazy_progress, object_name, object_names, output_path, positive_int, print_json, scene_options,
                     seed_int, sweep_config)
from .scale_options import add_scale_options, backend_of


def add(sub) -> None:
    ds = sub.add_parser("dataset", help="record datasets in the thesis' layout or the compact format; convert; "
                                        "export and import LeRobot's format",
                        description="Datasets of recorded motions: DIR/<motion>/imgs/<i>.png, data.txt, motion.json "
                                    "(the thesis' layout), or frames.mkv, frames.json, data.txt, motion.json (compact).")
    ds_sub = ds.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    gen = ds_sub.add_parser("generate", help="run the teacher in the simulator and record its motions",
                            description="Run the GMR teacher (true trash position) for --motions episodes with starts "
                                        "drawn from --seed, and record every camera frame with its data.txt row. "
                                        "Motions already complete in --out are kept (an interrupted run continues); "
                                        "a dataset of other settings there (--motions included) is refused. Each "
                                        "motion's line (index, seed, success, final_distance_m, ...) is appended to "
                                        "DIR/episodes.jsonl as it ends.")
    gen.add_argument("--motions", type=motion_count, default=50, help="number of motions, 1-100000 (default 50)")
    objs = gen.add_mutually_exclusive_group()
    objs.add_argument("--object", type=object_name, help="trash object (default marker)")
    objs.add_argument("--objects", type=object_names,
                      help="comma-separated trash objects, one per motion, balanced and shuffled "
                           "with --seed (e.g. sponge,paper_ball,bottle_cap,cardboard)")
    gen.add_argument("--out", type=output_path, required=True, help="dataset folder")
    gen.add_argument("--overwrite", action="store_true",
                     help="replace the dataset in --out (else one of other settings is refused)")
    gen.add_argument("--seed", type=seed_int, default=0, help="seed of the start positions (default 0)")
    gen.add_argument("--region", default="inside", choices=["inside", "outside", "all"],
                     help="where the starts are drawn: inside the region, in a ring around it, or both")
    gen.add_argument("--backgrounds", action="store_true",
                     help="also render every frame without the trash (DIR/<motion>/backgrounds/), for augmentation")
    _add_format(gen, "how the frames are stored: png = the thesis' layout, imgs/<i>.png (about 60 MB a "
                     "default-scene motion); compact = one H.264 video in RGB a motion, lossless at --crf 0 (about "
                     "3 MB; a drawn scene codes its frames as rendered and keeps the camera's image effects as a "
                     "recipe that gives them back bit for bit: about 6 MB with --backgrounds)")
    add_scene_options(gen, allow_random=True)
    gen.add_argument("--disturb-rate", type=disturb_rate, default=0.0, metavar="R",
                     help="pushes of the trash per second while the arm approaches it, as in lwr eval (the teacher "
                          "follows the pushed trash); default 0: none")
    add_push_style_option(gen)
    gen.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    add_config_option(gen)
    gen.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    add_scale_options(gen, "motion")
    gen.add_argument("--json", action="store_true", help="print one JSON object")
    conv = ds_sub.add_parser("convert", help="rewrite a dataset in the PNG layout or the compact format",
                             description="Write the dataset DIR to the new folder OUT with its frames in --format; "
                                         "data.txt, motion.json and the dataset's files are copied byte for byte. "
                                         "Every command reading motions (train, score, export, ...) reads both "
                                         "formats.")
    conv.add_argument("dir", type=Path, metavar="DIR", help="dataset folder (either format)")
    conv.add_argument("out", type=Path, metavar="OUT", help="new dataset folder (refused if it exists)")
    _add_format(conv, "the format written: png = the thesis' layout; compact = one H.264 video in RGB a motion, "
                      "lossless at --crf 0", required=True)
    conv.add_argument("--json", action="store_true", help="print one JSON object")
    _add_lerobot(ds_sub)


def _add_format(parser, help_text: str, required: bool = False) -> None:
    from perception.dataset import FORMATS

    parser.add_argument("--format", choices=FORMATS, required=required, default=None if required else "png",
                        help=help_text)
    parser.add_argument("--crf", type=crf_int, default=0,
                        help="with --format compact: x264's constant rate factor in RGB, 0-51; 0 = lossless "
                             "(frames bit-exact); above 0 lossy, the frames coded as delivered, image effects "
                             "included (default 0)")


def _add_lerobot(ds_sub) -> None:
    from ..tools.lerobot_format import DEFAULT_CRF

    exp = ds_sub.add_parser("export", help="write a dataset in LeRobot's format (version 3.0)",
                            description="Write the dataset DIR to the new folder OUT in LeRobot's dataset format "
                                        "v3.0: parquet rows under data/, mp4 videos under videos/, meta/ (info, "
                                        "stats, tasks, episodes). One episode per motion; observation.state = "
                                        "q1-q7, tool_x, tool_y; observation.environment_state = trash_x, trash_y; "
                                        "observation.clock = s; action = F1-F3; lwr.row = the exact data.txt row.")
    exp.add_argument("dir", type=Path, metavar="DIR", help="dataset in the thesis' layout (lwr dataset generate)")
    exp.add_argument("out", type=Path, metavar="OUT", help="new folder for the LeRobot dataset (refused if it exists)")
    exp.add_argument("--format", default="lerobot", choices=["lerobot"], help="the format written")
    exp.add_argument("--crf", type=crf_int, default=DEFAULT_CRF,
                     help=f"libx264's constant rate factor, 0-51: lower keeps the frames closer, in larger files "
                          f"(default {DEFAULT_CRF})")
    exp.add_argument("--json", action="store_true", help="print one JSON object")
    imp = ds_sub.add_parser("import", help="read a LeRobot dataset (version 3) into the thesis' layout",
                            description="Read the LeRobot dataset LEROBOT_DIR into the new folder OUT: one motion "
                                        "folder per episode (imgs/, data.txt, motion.json where the export kept "
                                        "it). The data.txt columns come from lwr.row, else from the features "
                                        "whose names list them.")
    imp.add_argument("dir", type=Path, metavar="LEROBOT_DIR", help="LeRobot dataset folder (meta/info.json inside)")
    imp.add_argument("out", type=Path, metavar="OUT", help="new dataset folder (refused if it exists)")
    imp.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    if args.dataset_command in ("export", "import"):
        return _run_lerobot(args)
    if args.crf and args.format != "compact":
        raise ValueError("--crf is a setting of --format compact")
    if args.dataset_command == "convert":
        return _run_convert(args)
    import time

    from ..tools.datasets import DATASET_POLICY, generate
    from ..episode import DEFAULT_TEACHER, require_policy_files

    teacher, config = args.teacher or DEFAULT_TEACHER, sweep_config(args.config, video=False)
    require_policy_files(DATASET_POLICY, teacher, None, config)
    scene = scene_options(args)
    backend = backend_of(args)
    t0 = time.perf_counter()
    with lazy_progress("motions", "motion", args.json) as progress:
        objects = args.objects or args.object or "marker"
        report = generate(args.out, args.motions, objects, args.seed, region=args.region,
                          backgrounds=args.backgrounds, config=config,
                          workers=args.workers, teacher_path=teacher, progress=progress, overwrite=args.overwrite,
                          scene=scene,
                          disturb_rate=args.disturb_rate, push_style=args.push_style, shard=args.shard,
                          backend=backend, format=args.format, crf=args.crf)
    report["wall_time_s"] = time.perf_counter() - t0
    if args.json:
        print_json(report)
    else:
        died = f", {report['worker_died']} lost with their workers" if report["worker_died"] else ""
        print(f"{report['recorded']} motions recorded ({report['successful']} swept in), {report['kept']} kept{died}, "
              f"{report['frames']} frames, in {report['wall_time_s']:.0f} s: {args.out}/")
    return 0


def _run_convert(args) -> int:
    from ..tools.dataset_convert import convert_dataset

    with lazy_progress(f"convert to {args.format}", "motion", args.json) as progress:
        report = convert_dataset(args.dir, args.out, args.format, args.crf, progress)
    if args.json:
        print_json(report)
    else:
        print(f"{report['motions']} motions, {report['frames']} frames, {report['bytes_in'] / 1e6:.0f} MB -> "
              f"{report['bytes_out'] / 1e6:.0f} MB ({report['mb_per_motion']:.1f} MB a motion): {args.out}/")
    return 0


def _run_lerobot(args) -> int:
    from ..tools.lerobot_export import export_lerobot
    from ..tools.lerobot_format import require_pyarrow
    from ..tools.lerobot_import import import_lerobot

    require_pyarrow()

    unit = "motion" if args.dataset_command == "export" else "episode"
    with lazy_progress(f"{args.dataset_command} lerobot", unit, args.json) as progress:
        if args.dataset_command == "export":
            report = export_lerobot(args.dir, args.out, crf=args.crf, progress=progress)
        else:
            report = import_lerobot(args.dir, args.out, progress=progress)
    if args.json:
        print_json(report)
    elif args.dataset_command == "export":
        print(f"{report['episodes']} episodes, {report['frames']} frames at {report['fps']} fps, "
              f"{len(report['tasks'])} task(s), videos {', '.join(report['videos'])}: {args.out}/")
    else:
        print(f"{report['motions']} motions, {report['frames']} frames: {args.out}/")
    return 0
