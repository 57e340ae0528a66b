"""`lwr teach`: scripted demonstrations and the GMR teacher fitted on them."""
from __future__ import annotations

from .common import (add_config_option, gmm_components, grid_sides, lazy_progress, output_path, positive_int,
                     print_json, seed_int, sweep_config)


def add(sub) -> None:
    teach = sub.add_parser("teach", help="record scripted demonstrations and fit the GMR teacher",
                           description="Run demonstrations on a grid of trash starts over the region (both cores) "
                                       "and fit the task-parameterized GMR F(s, T); writes an .npz file.")
    teach.add_argument("--out", type=output_path, help="teacher file to write (default: the package's teacher.npz)")
    teach.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    teach.add_argument("--grid", type=grid_sides, default=5,
                       help="demonstrations per side of the grid, 2-100 (default 5: 25 demos)")
    teach.add_argument("--components", type=gmm_components, default=20, help="Gaussian components, 1-100 (default 20)")
    teach.add_argument("--seed", type=seed_int, default=0, help="seed of the EM initialisation")
    add_config_option(teach)   # its [scene]: the demonstrations' H, G and region (lwr run --config F --teacher T)
    teach.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    teach.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from ..episode import DEFAULT_TEACHER
    from ..tools.teaching import teach

    config = sweep_config(args.config, video=False)
    with lazy_progress("demonstrations", "demo", args.json) as progress:   # drawn once --out was checked
        report = teach(args.out or DEFAULT_TEACHER, config, per_side=args.grid, n_components=args.components,
                       seed=args.seed, workers=args.workers, progress=progress, overwrite=args.overwrite)
    if args.json:
        print_json(report)
    else:
        print(f"teacher fitted on {report['successful']}/{report['demonstrations']} demonstrations: "
              f"{report['teacher']}")
    return 0
