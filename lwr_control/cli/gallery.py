"""`lwr gallery make`: RGBA crops of the simulated objects for the "gallery" augmentation of `lwr train`."""
from __future__ import annotations

from .common import crops_per_object, lazy_progress, object_names, output_path, print_json, seed_int


def add(sub) -> None:
    from ..tools.gallery import LIGHTS
    from ..world.trash import OBJECTS

    ga = sub.add_parser("gallery", help="object galleries for the paste augmentation",
                        description="A gallery: DIR/<object>/<k>.png, RGBA crops of each object as the network's "
                                    "camera sees it, and DIR/gallery.json. Real photographs with a transparent "
                                    "background may be added to DIR/<object>/.")
    ga_sub = ga.add_subparsers(dest="gallery_command", metavar="ACTION", required=True)
    make = ga_sub.add_parser("make", help="render crops of the simulated objects",
                             description="Render each object at random places of the start region, headings and "
                                         "lights, cut from the frame's right 480x480 square at the camera's "
                                         "resolution, the alpha from the difference with the frame without it.")
    make.add_argument("--out", type=output_path, required=True, help="gallery folder")
    make.add_argument("--objects", type=object_names, default=list(OBJECTS),
                      help=f"comma-separated objects (default: all, {','.join(OBJECTS)})")
    make.add_argument("--per-object", type=crops_per_object, default=50, help="crops of each object, 1-10000")
    make.add_argument("--seed", type=seed_int, default=0, help="seed of the poses and lights")
    make.add_argument("--lights", choices=LIGHTS, default="gallery",
                      help="gallery: the default scene's two lights, each at 0.5-1.5x, tinted and turned; scenes: "
                           "each crop in a scene of its own as --scene-seed random draws them (table, lights), "
                           "with the calibrated camera and no image effects (default: gallery)")
    make.add_argument("--overwrite", action="store_true", help="replace a gallery in --out")
    make.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    import time

    from ..tools.gallery import make_gallery

    t0 = time.perf_counter()
    with lazy_progress("crops", "crop", args.json) as progress:
        report = make_gallery(args.out, args.objects, args.per_object, args.seed, args.overwrite, progress,
                              args.lights)
    report["wall_time_s"] = time.perf_counter() - t0
    if args.json:
        print_json(report)
    else:
        counts = ", ".join(f"{k} {v}" for k, v in report["objects"].items())
        print(f"gallery of {counts} crops in {report['wall_time_s']:.0f} s: {args.out}/")
    return 0
