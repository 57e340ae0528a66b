"""Safety: every command passes the gate; a NaN or a jump of the target latches a controlled stop.

    python examples/gate_clamps_bad_targets.py
"""
import numpy as np

from safety import SafetyGate, lwr4plus_limits

dt = 0.002
q0 = np.zeros(7)
gate = SafetyGate(lwr4plus_limits(), dt, q0)
for k in range(200):                                 # a smooth target: the gate follows it
    cmd = gate.step(q0 + 0.2 * np.sin(np.pi * k * dt))
print("after 0.4 s of a smooth target:", cmd.status, np.round(cmd.q[:2], 4))
cmd = gate.step(np.full(7, np.nan))                  # a broken target
print("a NaN target:", cmd.status, cmd.reasons)
while not gate.standstill:                           # braking within the limits, then holding
    cmd = gate.step(q0)
print(f"standstill after {gate.last_stop.duration:.3f} s, {gate.last_stop.max_distance:.4f} rad travelled")
