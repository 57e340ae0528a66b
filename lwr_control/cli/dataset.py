"""`lwr dataset generate`: recorded teacher motions in the thesis' layout."""
from __future__ import annotations

from pathlib import Path

from .common import add_push_style_option, add_scene_options, non_negative_float, object_names, positive_int, print_json, progress_bar, scene_options, seed_int


def add(sub) -> None:
    ds = sub.add_parser("dataset", help="record datasets in the thesis' layout",
                        description="Datasets of recorded motions: DIR/<motion>/imgs/<i>.png, data.txt, motion.json.")
    ds_sub = ds.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    gen = ds_sub.add_parser("generate", help="run the teacher in the simulator and record its motions",
                            description="Run the GMR teacher (true trash position) for --motions episodes with starts "
                                        "drawn from --seed, and record every camera frame with its data.txt row. "
                                        "Motions already complete in --out are kept (an interrupted run continues); "
                                        "a dataset of other settings there (--motions included) is refused.")
    gen.add_argument("--motions", type=positive_int, default=50, help="number of motions (default 50)")
    objs = gen.add_mutually_exclusive_group()
    objs.add_argument("--object", help="trash object (default marker)")
    objs.add_argument("--objects", type=object_names,
                      help="comma-separated trash objects, one per motion, balanced and shuffled "
                           "with --seed (e.g. sponge,paper_ball,bottle_cap,cardboard)")
    gen.add_argument("--out", type=Path, required=True, help="dataset folder")
    gen.add_argument("--overwrite", action="store_true",
                     help="replace the dataset in --out (else one of other settings is refused)")
    gen.add_argument("--seed", type=seed_int, default=0, help="seed of the start positions (default 0)")
    gen.add_argument("--region", default="inside", choices=["inside", "outside", "all"],
                     help="where the starts are drawn: inside the region, in a ring around it, or both")
    gen.add_argument("--backgrounds", action="store_true",
                     help="also render every frame without the trash (DIR/<motion>/backgrounds/), for augmentation")
    add_scene_options(gen, allow_random=True)
    gen.add_argument("--disturb-rate", type=non_negative_float, default=0.0, metavar="R",
                     help="pushes of the trash per second while the arm approaches it, as in lwr eval (the teacher "
                          "follows the pushed trash); default 0: none")
    add_push_style_option(gen)
    gen.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    gen.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    gen.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    import time

    from ..config import SweepConfig
    from ..tools.datasets import DATASET_POLICY, generate
    from ..episode import DEFAULT_TEACHER, require_policy_files

    teacher = args.teacher or DEFAULT_TEACHER
    require_policy_files(DATASET_POLICY, teacher, None)
    scene = scene_options(args)
    bar, progress = progress_bar(args.motions, "motions", "motion", args.json)
    t0 = time.perf_counter()
    try:
        objects = args.objects or args.object or "marker"
        report = generate(args.out, args.motions, objects, args.seed, region=args.region,
                          backgrounds=args.backgrounds,
                          config=SweepConfig(video=False), workers=args.workers, teacher_path=teacher,
                          progress=progress, overwrite=args.overwrite, scene=scene,
                          disturb_rate=args.disturb_rate, push_style=args.push_style)
    finally:
        bar.close()
    report["wall_time_s"] = time.perf_counter() - t0
    if args.json:
        print_json(report)
    else:
        print(f"{report['recorded']} motions recorded ({report['successful']} swept in), {report['kept']} kept, "
              f"{report['frames']} frames, in {report['wall_time_s']:.0f} s: {args.out}/")
    return 0
