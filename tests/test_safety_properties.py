"""Whatever the targets, the commands stay finite, inside the bounds and within v, a, j limits.

Judged on the commanded positions by finite differences (safety.audit,
relative tolerance 1e-6: float rounding only).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safety import FAULT_PREFIX, LIMITED, OK, STOPPED, STOPPING, SafetyGate, audit_commands, lwr4plus_limits

LIM = lwr4plus_limits()
DT = 0.002
STATUSES = {OK, LIMITED, STOPPING, STOPPED}
KINDS = ["hold", "random", "far", "nan", "inf", "jump", "sweep", "limit", "velocity", "stop"]


class Adversary:
    """Target streams of one kind at a time, every value from a seeded generator."""

    def __init__(self, rng, q0):
        self.rng = rng
        self.held = q0.copy()
        self.phase = 0.0

    def start(self, kind, gate):
        """Values held for a whole block of one kind."""
        rng = self.rng
        inside = rng.uniform(0.0, 0.2, 7)
        self.near_bound = np.where(rng.random(7) < 0.5, gate.lower + inside, gate.upper - inside)
        self.near_state = gate.state.q + rng.uniform(-0.05, 0.05, 7)
        self.speed = rng.uniform(-1.0, 1.0, 7) * LIM.v_max

    def target(self, kind, gate):
        rng = self.rng
        v = None
        if kind == "hold":
            q = self.held
        elif kind == "random":
            q = rng.uniform(LIM.q_min - 0.5, LIM.q_max + 0.5)
        elif kind == "far":
            q = rng.choice([-1e6, 1e6, -1e300], size=7)
        elif kind == "nan":
            q = np.where(rng.random(7) < 0.5, np.nan, self.held)
        elif kind == "inf":
            q = np.where(rng.random(7) < 0.5, np.inf * rng.choice([-1, 1], 7), self.held)
        elif kind == "jump":
            self.held = np.clip(gate.state.q + rng.uniform(-4.0, 4.0, 7), LIM.q_min, LIM.q_max)
            q = self.held
        elif kind == "sweep":
            self.phase += DT
            q = 3.0 * np.sin(5.0 * self.phase + np.arange(7))
            v = 15.0 * np.cos(5.0 * self.phase + np.arange(7))
        elif kind == "limit":
            # just inside a bound, passing it at speed: the time-optimal way
            # there often takes a run-up through the bound behind
            q, v = self.near_bound, self.speed
        elif kind == "velocity":
            q, v = self.near_state, self.speed
        else:
            gate.stop("adversary")
            q = self.held
        return q, v


def drive(seed, plan, rate_check, reset_chance=0.5):
    rng = np.random.default_rng(seed)
    margin = rng.uniform(0.0, 0.1)
    lower, upper = LIM.q_min + margin, LIM.q_max - margin
    q0 = rng.uniform(lower, upper)
    gate = SafetyGate(LIM, DT, q0, margin=margin, max_target_step=0.3 if rate_check else None)
    adversary = Adversary(rng, q0)
    q = [q0]
    for kind, ticks in plan:
        adversary.start(kind, gate)
        for _ in range(ticks):
            cmd = gate.step(*adversary.target(kind, gate))
            assert cmd.status in STATUSES or cmd.status.startswith(FAULT_PREFIX)
            q.append(cmd.q)
            if gate.standstill and rng.random() < reset_chance:
                assert gate.reset()
    return gate, audit_commands(np.array(q), DT, LIM, gate.lower, gate.upper)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**32 - 1),
    plan=st.lists(st.tuples(st.sampled_from(KINDS), st.integers(1, 120)), min_size=1, max_size=10),
    rate_check=st.booleans(),
)
def test_adversarial_targets_give_safe_commands(seed, plan, rate_check):
    _, report = drive(seed, plan, rate_check)
    assert report.ok, report


WEIGHTS = {
    "hold": 0.15,
    "random": 0.08,
    "far": 0.05,
    "nan": 0.02,
    "inf": 0.02,
    "jump": 0.1,
    "sweep": 0.2,
    "limit": 0.15,
    "velocity": 0.22,
    "stop": 0.01,
}


def random_plan(rng, ticks):
    kinds, weights = list(WEIGHTS), np.array(list(WEIGHTS.values()))
    plan = []
    while ticks > 0:
        kind = kinds[rng.choice(len(kinds), p=weights / weights.sum())]
        length = int(min(ticks, rng.integers(1, 4 if kind in ("nan", "inf", "stop") else 400)))
        plan.append((kind, length))
        ticks -= length
    return plan


def sweep(seeds, ticks):
    worst = 0.0
    for seed in seeds:
        rng = np.random.default_rng(seed)
        _, report = drive(seed, random_plan(rng, ticks), rate_check=bool(seed % 2))
        assert report.ok, (seed, report)
        worst = max(worst, report.velocity_ratio, report.acceleration_ratio, report.jerk_ratio)
    return worst


def test_randomized_sweep():
    assert sweep(range(4), 5_000) <= 1.0 + 1e-6  # 2 * 10^4 ticks


@pytest.mark.slow
def test_randomized_sweep_a_million_ticks():
    assert sweep(range(100, 150), 20_000) <= 1.0 + 1e-6  # 10^6 ticks
