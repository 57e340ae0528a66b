"""`lwr train`: the thesis' CNN or ConvRNN trained on a recorded dataset staged, resumable."""
from __future__ import annotations

import json
from pathlib import Path

from ..tools.new_folder import check_apart
from .common import (non_negative_float, non_negative_int, output_path, positive_float, positive_int, print_json,
                     seed_int, torch_device, view_size)


def add(sub) -> None:
    tr = sub.add_parser("train", help="train the thesis' CNN on a recorded dataset (staged, resumable)",
                        description="The thesis' stages: FC layers on (true image position, s) -> F, conv layers on "
                                    "image -> position, then end to end. A checkpoint is written every epoch; rerunning "
                                    "the same command continues where it stopped. Writes weights.npz, curves.png, "
                                    "history.json and report.json into --out.")
    tr.add_argument("--data", type=Path, required=True,
                    help="dataset folder (lwr dataset generate), in the PNG layout or the compact format")
    tr.add_argument("--out", type=output_path, required=True, help="training folder (checkpoints, weights, curves)")
    tr.add_argument("--overwrite", action="store_true",
                    help="replace the training in --out (else one of other settings or data is refused)")
    tr.add_argument("--config", choices=["cpu", "thesis"], default="cpu",
                    help="cpu: 96x96, batch 32, every 2nd frame, few epochs (minutes here); thesis: 200x200, "
                         "batch 100, every frame, Table 2.3 (for a GPU)")
    tr.add_argument("--model", choices=["cnn", "convrnn"], default="cnn",
                    help="cnn: the thesis' main CNN (default); convrnn: its first network (Fig. 2.6), trained in "
                         "the steps position, fc, end_to_end (Table 2.2; cpu: 64x64, every 3rd frame)")
    tr.add_argument("--stages", help="comma-separated stages to run (default: all of the model's: cnn "
                                     "fc,conv,end_to_end; convrnn position,fc,end_to_end)")
    tr.add_argument("--position-epochs", type=non_negative_int, help="convrnn: override the position step's epochs")
    for flag, kind in (("--input-size", view_size), ("--batch-size", positive_int),
                       ("--fc-epochs", non_negative_int), ("--fc-lr-every", positive_int),
                       ("--conv-epochs", non_negative_int),
                       ("--end-to-end-epochs", non_negative_int), ("--frame-stride", positive_int),
                       ("--n-validation", positive_int), ("--seed", seed_int), ("--threads", positive_int),
                       ("--device", torch_device)):
        tr.add_argument(flag, type=kind, help="override the configuration's value")
    tr.add_argument("--frames", choices=["disk", "memory"],
                    help="where the preprocessed frames are kept while training: disk = a temporary file in --out, "
                         "read per batch, so memory does not grow with the number of motions (default); memory = "
                         "all in memory, as before (no faster: docs/benchmarks.md)")
    tr.add_argument("--load-workers", type=non_negative_int,
                    help="processes decoding and preprocessing the motions before training (default 2; 0: none)")
    tr.add_argument("--augment", choices=["none", "paste", "gallery"],
                    help="none: the recorded frames as they are (default); paste: object crops cut from the "
                         "dataset pasted on its background frames (needs 'lwr dataset generate --backgrounds'); "
                         "gallery: the crops of --gallery pasted on the frames with the marker removed (by their "
                         "background frames where recorded, else by inpainting)")
    tr.add_argument("--gallery", type=Path, help="with --augment gallery: the object gallery (lwr gallery make)")
    tr.add_argument("--heatmap-weight", type=non_negative_float,
                    help="cnn: weight of a heatmap term in the conv stage (cross-entropy of the soft-argmax "
                         "distribution against a Gaussian at the label; cpu default 0.01, 0 is the thesis' loss)")
    tr.add_argument("--heatmap-sigma-px", type=positive_float,
                    help="cnn: that Gaussian's sigma, pixels of a 200x200 frame")
    tr.add_argument("--e2e-position-weight", dest="end_to_end_position_weight", type=non_negative_float,
                    help="cnn: weight of a position MSE term kept in the end-to-end stage (cpu default 10, 0 is the "
                         "thesis' loss)")
    tr.add_argument("--json", action="store_true", help="print the report as one JSON object")


def _run_training(args, train, config_class, all_stages, names, model: str) -> dict:
    """The configuration from the options given (on the cpu or thesis preset), the stages, the run."""
    from perception.dataset import DatasetError

    overrides = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    config = config_class.thesis(**overrides) if args.config == "thesis" else config_class(**overrides)
    if args.stages is not None and not args.stages.replace(",", " ").strip():
        raise ValueError(f"--stages {args.stages!r}: names no stage; known: {', '.join(all_stages)}")
    stages = [x.strip() for x in (args.stages or ",".join(all_stages)).split(",") if x.strip()]
    unknown = [x for x in stages if x not in all_stages]
    if unknown:
        raise ValueError(f"unknown {'' if model == 'cnn' else model + ' '}stage(s) {unknown}; "
                         f"known: {', '.join(all_stages)}")
    check_apart(args.out, args.data, "the dataset it trains on")
    try:
        return train(args.data, args.out, config, stages=stages, progress=not args.json, overwrite=args.overwrite)
    except DatasetError as exc:
        raise ValueError(str(exc)) from None


def run(args) -> int:
    from perception.training.cnn import train
    from perception.training.cnn_config import STAGES, TrainConfig

    if args.model == "convrnn":
        return _train_convrnn(args)
    if args.position_epochs is not None:
        raise ValueError("--position-epochs is a convrnn setting (add --model convrnn)")
    if (args.augment == "gallery") != (args.gallery is not None):
        raise ValueError("--augment gallery needs --gallery DIR" if args.gallery is None
                         else "--gallery is used only with --augment gallery")
    if args.gallery is not None:
        args.gallery = str(args.gallery)
    names = ("input_size", "batch_size", "fc_epochs", "fc_lr_every", "conv_epochs", "end_to_end_epochs",
             "frame_stride", "n_validation", "seed", "threads", "device", "augment", "heatmap_weight",
             "heatmap_sigma_px", "end_to_end_position_weight", "gallery", "frames", "load_workers")
    report = _run_training(args, train, TrainConfig, STAGES, names, "cnn")
    if args.json:
        print_json(report, default=str)
    else:
        m = report["metrics"]
        times = ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in report["stages"].items())
        print(f"trained ({times}); validation: {json.dumps(m)}; weights {report['paths']['weights']}")
    return 0


def _train_convrnn(args) -> int:
    from perception.training.convrnn import train
    from perception.training.convrnn_config import STAGES, ConvRNNTrainConfig

    for flag, value in (("--conv-epochs", args.conv_epochs), ("--fc-lr-every", args.fc_lr_every),
                        ("--augment", args.augment), ("--gallery", args.gallery),
                        ("--heatmap-weight", args.heatmap_weight),
                        ("--heatmap-sigma-px", args.heatmap_sigma_px),
                        ("--e2e-position-weight", args.end_to_end_position_weight)):
        if value is not None:
            raise ValueError(f"{flag} is a cnn setting; the convrnn trains on the recorded frames as they are")
    names = ("input_size", "batch_size", "position_epochs", "fc_epochs", "end_to_end_epochs", "frame_stride",
             "n_validation", "seed", "threads", "device", "frames", "load_workers")
    report = _run_training(args, train, ConvRNNTrainConfig, STAGES, names, "convrnn")
    if args.json:
        print_json(report, default=str)
    else:
        times = ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in report["stages"].items())
        accuracy = ", ".join("n/a" if a is None else f"{a:.1f}"   # n/a: a term that is zero throughout
                             for a in report["forcing_accuracy"]["validation"] or [])
        print(f"convrnn trained ({times}); validation: {json.dumps(report['metrics'])}; forcing accuracy "
              f"{accuracy} %; weights {report['paths']['weights']}")
    return 0
