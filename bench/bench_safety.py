"""Time one SafetyGate.step (7 DoF, LWR 4+ limits, 500 Hz): median and p99.

    python bench/bench_safety.py [--ticks 20000]

A benchmark, not a test: numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np

from safety import SafetyGate, lwr4plus_limits

DT = 0.002


def scenarios(limits, rng):
    """(name, gate keyword arguments, target function of tick k) for typical ticks."""
    q_mid = 0.5 * (limits.q_min + limits.q_max)
    phase = rng.uniform(0.0, 2.0 * np.pi, 7)

    def sweep(k):
        t = k * DT
        return q_mid + 0.8 * np.sin(1.5 * t + phase), 1.2 * np.cos(1.5 * t + phase)

    def sweep_without_velocity(k):
        return sweep(k)[0], None

    def jumping(k):
        # a new far target every 0.2 s: Ruckig recomputes, limits clip, the brake fires
        return np.where(((k // 100) % 2) == 0, limits.q_max, limits.q_min), None

    checks = dict(max_target_step=0.2, max_age={"perception": 0.1})
    return [
        ("sweep, target velocity given", checks, sweep),
        ("sweep, no target velocity", checks, sweep_without_velocity),
        ("far targets alternating every 0.2 s", dict(max_target_step=None), jumping),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    limits = lwr4plus_limits()
    rng = np.random.default_rng(args.seed)
    print(f"SafetyGate.step, 7 DoF, dt = {DT} s, {args.ticks} ticks after 1000 warm-up ticks")
    for name, kwargs, target in scenarios(limits, rng):
        q0, _ = target(0)
        gate = SafetyGate(limits, DT, np.clip(q0, limits.q_min + 0.02, limits.q_max - 0.02), **kwargs)
        durations = np.empty(args.ticks)
        statuses = {}
        for k in range(1000 + args.ticks):
            q, v = target(k)
            start = time.perf_counter_ns()
            cmd = gate.step(q, v, ages={"perception": 0.01})
            elapsed = time.perf_counter_ns() - start
            if k >= 1000:
                durations[k - 1000] = elapsed
                statuses[cmd.status] = statuses.get(cmd.status, 0) + 1
        median, p99 = np.percentile(durations, [50, 99]) / 1e3
        print(f"  {name:38s} median {median:6.1f} us   p99 {p99:6.1f} us   max {durations.max() / 1e3:7.1f} us   {statuses}")


if __name__ == "__main__":
    main()
