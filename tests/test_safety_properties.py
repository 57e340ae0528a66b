"""Whatever the targets, the commands stay finite, inside the bounds and within v, a, j limits.

Judged on the commanded positions by finite differences (safety.audit,
relative tolerance 1e-6: float rounding only).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safety import (FAULT_PREFIX, LIMITED, OK, STOPPED, STOPPING, SafetyGate, WorkspaceBox, WorkspaceCheck,
                    audit_commands, lwr4plus_limits)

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


def toy_fk(q):
    """A planar two-link arm on joints 0 and 1 (1 m links), lifted 0.5 m; z follows joint 1."""
    return np.array([np.cos(q[0]) + np.cos(q[0] + q[1]), np.sin(q[0]) + np.sin(q[0] + q[1]), 0.5 - 0.5 * q[1]])


def drive(seed, plan, rate_check, reset_chance=0.5, counts=None):
    """Run the plan through a gate (with a workspace box on odd seeds); the audit of its commands."""
    rng = np.random.default_rng(seed)
    margin = rng.uniform(0.0, 0.1)
    lower, upper = LIM.q_min + margin, LIM.q_max - margin
    q0 = rng.uniform(lower, upper)
    box = WorkspaceBox(np.array([-3.0, -3.0, toy_fk(q0)[2] - 0.3]), np.array([3.0, 3.0, toy_fk(q0)[2] + 0.3]))
    workspace = WorkspaceCheck(toy_fk, box) if seed % 2 else None
    gate = SafetyGate(LIM, DT, q0, margin=margin, max_target_step=0.25 if rate_check else None, workspace=workspace)
    adversary = Adversary(rng, q0)
    q = [q0]
    for kind, ticks in plan:
        adversary.start(kind, gate)
        for _ in range(ticks):
            cmd = gate.step(*adversary.target(kind, gate))
            assert cmd.status in STATUSES or cmd.status.startswith(FAULT_PREFIX)
            q.append(cmd.q)
            if counts is not None:
                counts["ticks"] += 1
                counts[kind] = counts.get(kind, 0) + 1
                status = cmd.status.split(":")[0]
                counts[status] = counts.get(status, 0) + 1
                if workspace is not None:
                    counts["workspace_ticks"] += 1
                    counts["workspace_violations"] += int(not box.contains(toy_fk(cmd.q)))
            if gate.standstill and rng.random() < reset_chance:
                assert gate.reset()
    if workspace is not None:
        assert all(box.contains(toy_fk(x)) for x in q), "a command left the workspace box"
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
    """The worst v/a/j ratio over seeded random plans; prints the counts it checked."""
    worst = 0.0
    counts = {"ticks": 0, "workspace_ticks": 0, "workspace_violations": 0}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        _, report = drive(seed, random_plan(rng, ticks), rate_check=bool(seed % 3 == 0), counts=counts)
        assert report.ok, (seed, report)
        worst = max(worst, report.velocity_ratio, report.acceleration_ratio, report.jerk_ratio)
    print(f"\nsafety sweep: {counts}, position/velocity/acceleration/jerk violations 0, exceptions 0, "
          f"worst v/a/j ratio {worst:.9f}")
    return worst


def test_randomized_sweep():
    assert sweep(range(4), 5_000) <= 1.0 + 1e-6  # 2 * 10^4 ticks


@pytest.mark.slow
def test_randomized_sweep_a_million_ticks():
    assert sweep(range(100, 150), 20_000) <= 1.0 + 1e-6  # 10^6 ticks
