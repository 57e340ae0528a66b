"""`lwr bench`: latency of the control tick's parts and the real-time factor."""
from __future__ import annotations

from .common import print_json


def add(sub) -> None:
    bench = sub.add_parser("bench", help="measure the latency of the control tick's parts",
                           description="Median and p99 of the IK step, the control tick without perception "
                                       "(DMP, IK, gate; an episode with no camera), the control tick, physics step, "
                                       "render and perception per frame of a cnn episode, "
                                       "with a bare Ruckig + Pinocchio baseline and a plain matrix product "
                                       "of the CNN's multiply-adds measured in the same run; perception at 200x200 "
                                       "input; the real-time factor and episodes per core-hour of one cnn episode "
                                       "(30 Hz camera, as lwr eval runs it) with the network's crop rendered on its "
                                       "own and cut from the full 640x480 frame, and how far the network's positions "
                                       "on the two agree.")
    bench.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from ..tools.bench import run_benchmarks

    result = run_benchmarks()
    if args.json:
        print_json(result)
        return 0
    compared = result["perception_vs_matmul"]
    rows = dict(result, perception_locate_ms=compared["perception_ms"], matmul_same_multiply_adds_ms=compared["matmul_ms"])
    for name, r in rows.items():
        if isinstance(r, dict) and "median" in r:
            unit = name.rsplit("_", 1)[-1]
            print(f"{name[: -len(unit) - 1]:34s} median {r['median']:8.2f} {unit:2s}  p99 {r['p99']:8.2f} {unit}  (n={r['n']})")
    episode = result["episode"]
    print(f"{'real-time factor':34s} {result['realtime_factor']:.2f} ({episode['policy']} policy, "
          f"{episode['camera_fps']:g} Hz camera, {episode['perceptions']} of {episode['frames']} frames perceived)")
    full, agreement = result["full_render"], result["render_agreement"]
    print(f"{'... with the full 640x480 render':34s} {result['realtime_factor_full_render']:.2f} "
          f"(the crop render {result['realtime_factor'] / result['realtime_factor_full_render']:.2f} x faster)")
    for name, episode in (("crop", result), ("full", full)):
        parts = ", ".join(f"{part} {seconds:.2f}" for part, seconds in episode["episode_seconds"].items())
        print(f"{'... ' + name + ' render episode, s':34s} {parts}")
    print(f"{'episodes per core-hour':34s} {result['episodes_per_core_hour']:.0f} "
          f"(full render {full['episodes_per_core_hour']:.0f})")
    print(f"{'render agreement':34s} {agreement['mean_px']:.3f} px mean, {agreement['p95_px']:.3f} p95 "
          f"(200x200 frame; {agreement['frames']} frames, crop rendered at {agreement['crop_resolution']} px)")
    print(f"{'perception / plain matmul':34s} {compared['ratio_median']:.2f} x ({compared['conv_multiply_adds'] / 1e6:.1f} M "
          f"multiply-adds at {compared['input_size']}x{compared['input_size']})")
    missed = [name for name, t in result["targets"].items() if not t["met"]]
    print(f"{'targets':34s} {'all met' if not missed else 'missed: ' + ', '.join(missed)}"
          f" (load average {result['load_average']['start'][0]:.1f} at the start)")
    return 0
