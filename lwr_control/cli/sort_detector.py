"""`lwr sort-detector data` and `lwr sort-detector train`: the sort task's object detector.

`data` runs sort episodes of the teacher at the true positions and keeps labelled frames
(lwr_control/sort/detector_data.py); `train` fits the detector to them (perception/training/
detector.py), resuming from OUT.ckpt when a run of the same settings was cut off.
"""
from __future__ import annotations

from pathlib import Path

from .common import (add_scene_options, episode_count, learning_rate, output_path, positive_int, print_json,
                     progress_bar, scene_options, seed_int, view_size)


def add(sub) -> None:
    sd = sub.add_parser("sort-detector", help="the sort task's object detector: its frames and its training",
                        description="One reduced map per object kind, with presence (perception/detector.py): "
                                    "what --task sort's cnn policy sees the objects with (docs/sorting.md).")
    actions = sd.add_subparsers(dest="detector_command", metavar="ACTION", required=True)
    data = actions.add_parser("data", help="labelled frames from teacher sort episodes",
                              description="Run sort episodes of the teacher (2 and 3 objects, a person's pushes at "
                                          "0.3/s) and keep every --every-th camera frame as the network's view, "
                                          "with every object kind's image position and presence.")
    data.add_argument("--out", type=output_path, required=True, help="the data file to write (.npz)")
    data.add_argument("--episodes", type=episode_count, default=120, help="sort episodes (every 10th is held out "
                                                                          "for validation)")
    data.add_argument("--seed", type=seed_int, default=0, help="seed of the objects, starts and pushes")
    data.add_argument("--every", type=positive_int, default=3, help="keep every N-th camera frame")
    data.add_argument("--input-size", type=view_size, default=96, help="the network's input, pixels a side "
                                                                        "(8 to 480, the frame's square)")
    data.add_argument("--workers", type=positive_int, default=2, help="processes")
    add_scene_options(data, allow_random=True)
    data.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    data.add_argument("--json", action="store_true", help="print one JSON object")
    train = actions.add_parser("train", help="train the detector on labelled frames",
                               description="Cross-entropy of each kind's map and absence with a Gaussian target at "
                                           "its label (perception/training/detector.py); a checkpoint OUT.ckpt "
                                           "after every epoch, which a run of the same settings resumes.")
    train.add_argument("--data", type=Path, required=True, help="a file written by 'lwr sort-detector data'")
    train.add_argument("--out", type=output_path, required=True, help="the weights file to write (.npz)")
    train.add_argument("--epochs", type=positive_int, default=15, help="passes over the training frames")
    train.add_argument("--batch", type=positive_int, default=64, help="frames per step")
    train.add_argument("--lr", type=learning_rate, default=3e-3, help="Adam's learning rate at the start "
                                                                            "(cosine-decayed)")
    train.add_argument("--seed", type=seed_int, default=0, help="seed of the initial weights and the shuffling")
    train.add_argument("--overwrite", action="store_true",
                       help="replace an existing --out, training afresh (its checkpoint OUT.ckpt removed)")
    train.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    import time

    from perception.outputs import prepare_file

    t0 = time.perf_counter()
    if args.detector_command == "train" and args.out.resolve() == args.data.resolve():
        raise ValueError(f"--out {args.out} is the --data file: the weights would replace the frames")
    prepare_file(args.out, args.overwrite, suffix=".npz")
    report = _data(args) if args.detector_command == "data" else _train(args)
    report["wall_time_s"] = time.perf_counter() - t0
    if args.json:
        print_json(report)
    else:
        print(report["line"] + f" ({report['wall_time_s']:.0f} s): {args.out}")
    return 0


def _data(args) -> dict:
    from perception.training.detector import write_detector_data

    from ..sort.detector_data import detector_frames
    from ..sort.runner import check_sort_scene

    scene = scene_options(args)
    check_sort_scene(scene)  # before the progress bar: bad input is one line
    bar, progress = progress_bar(args.episodes, "sort episodes", "episode", args.json)
    try:
        data = detector_frames(args.episodes, args.seed, args.input_size, args.every, args.workers, progress=progress,
                               scene=scene)
    finally:
        bar.close()
    write_detector_data(args.out, data)
    n = len(data["views"])
    return {"frames": n, "kinds": [str(k) for k in data["kinds"]], "episodes": args.episodes,
            "line": f"{n} labelled frames of {args.episodes} sort episodes"}


def _train(args) -> dict:
    from perception.training.detector import read_detector_data, train_detector, training_frames

    from ..config import SweepConfig

    data = read_detector_data(args.data)
    SweepConfig().sort.check_kinds(data["kinds"], f"{args.data}: its")  # before hours of training, not at the run
    if args.overwrite:   # a new training, not the continuation of the one whose weights it replaces
        args.out.with_name(args.out.name + ".ckpt").unlink(missing_ok=True)
    # the bar counts batches: an epoch of the default data is minutes
    n_batches = -(-int(training_frames(data)) // args.batch)
    bar, step = progress_bar(args.epochs * n_batches, "train detector", "batch", args.json, every=10)
    log = (lambda line: None) if args.json else (lambda line: bar.write(line))
    try:
        result = train_detector(data, args.out, args.epochs, args.batch, args.lr, args.seed,
                                progress=lambda epoch, b, n, loss: step(epoch * n + b + 1, args.epochs * n), log=log)
    finally:
        bar.close()
    v = result["validation"]
    result["line"] = (f"detector: {v['position_error_px_mean']:.2f} px mean position error (200x200), "
                      f"presence {100 * v['presence_accuracy']:.1f} % right on held-out episodes")
    return result
