"""`lwr score`: a trained CNN scored on a dataset thesis Tables 3.1, 3.2."""
from __future__ import annotations

import sys
from pathlib import Path

from ..tools.new_folder import check_apart
from .common import command_line, lazy_progress, output_path, positive_int, print_json, run_folder


def add(sub) -> None:
    sc = sub.add_parser("score", help="score a trained CNN on a recorded dataset (thesis Tables 3.1, 3.2)",
                        description="Run the CNN on every frame of DIR and print one JSON object "
                                    '{"training": {...}, "validation": {...}}: position error in pixels of a '
                                    "200x200 frame (horizontal, vertical) with accuracy by eq. (3.1), forcing-term "
                                    "error per term with accuracy by eq. (3.2). The split is the one 'lwr train' "
                                    "uses. Also saves the curve-fitting plots and the feature maps into --out.")
    sc.add_argument("--data", type=Path, required=True,
                    help="dataset folder (lwr dataset generate, or a recording), in the PNG layout or the compact format")
    sc.add_argument("--weights", type=Path, help="weights file (default: the shipped model for the dataset's object)")
    sc.add_argument("--validation-only", action="store_true",
                    help="score every motion as validation (a dataset the model never saw)")
    sc.add_argument("--n-validation", type=positive_int, help="validation motions of the split (default 5; not "
                                                                  "with --validation-only)")
    sc.add_argument("--frame-stride", type=positive_int, default=1, help="score every k-th frame (default 1: all)")
    sc.add_argument("--out", type=output_path, help="folder for the plots (default runs/score-<timestamp>/)")
    sc.add_argument("--overwrite", action="store_true", help="replace an earlier score's plots in --out")
    sc.add_argument("--json", action="store_true", help="print only the JSON object")


def run(args) -> int:
    from perception.dataset import DatasetError
    from perception.scoring import N_VALIDATION, score

    if args.validation_only and args.n_validation is not None:
        raise ValueError("--n-validation sets the split; --validation-only scores every motion, without one")
    out = run_folder(args.out, "score-")
    check_apart(out, args.data, "the dataset it scores")
    try:
        with lazy_progress("motions", "motion", False) as progress:   # drawn once the dataset was read
            result = score(args.data, args.weights, validation_only=args.validation_only,
                           n_validation=args.n_validation or N_VALIDATION, frame_stride=args.frame_stride, plots_dir=out,
                           progress=progress, overwrite=args.overwrite)
    except DatasetError as exc:
        raise ValueError(str(exc)) from None
    result["command"] = command_line()
    print_json(result, indent=None if args.json else 2)
    print(f"plots in {out}/", file=sys.stderr)
    return 0
