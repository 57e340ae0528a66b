"""Latency of one 3-D DMP control tick (x, y, yaw at 500 Hz), as the control loop calls it.

Run: .venv/bin/python bench/bench_dmp.py [--ticks N] [--seed S]
Prints the median and 99th percentile of `step` (and of `mid_tick_phase` + `step`).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dmp import DMP  # noqa: E402

DT = 0.002


def time_ticks(d: DMP, forcing: np.ndarray, *, with_phase: bool) -> np.ndarray:
    """Per-tick wall time in microseconds; each tick is timed on its own so p99 shows jitter."""
    clock = time.perf_counter_ns
    out = np.empty(forcing.shape[0])
    for k, F in enumerate(forcing):
        start = clock()
        if with_phase:
            d.mid_tick_phase(DT)
        d.step(F, DT)
        out[k] = clock() - start
    return out / 1000.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=50_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    forcing = rng.normal(scale=0.1, size=(args.ticks, 3))
    d = DMP(3, K=100.0, tau=10.0, alpha=4.0, angular=[False, False, True])
    for with_phase in (False, True):
        d.reset([0.5, -0.2, 2.8], [0.8, 0.2, -2.8])
        time_ticks(d, forcing[:1000], with_phase=with_phase)  # warm-up: caches, branch predictors
        us = time_ticks(d, forcing, with_phase=with_phase)
        label = "mid_tick_phase + step" if with_phase else "step"
        print(f"{label:>22}: median {np.median(us):.2f} us, p99 {np.percentile(us, 99):.2f} us "
              f"({args.ticks} ticks, 3-D)")


if __name__ == "__main__":
    main()
