"""DMP: the planar sweep's three transformation systems (x, y, yaw), eq. (1.1), fitted to a curve and replayed.

    tau^2 xdd = K (g - x) - D tau xd - K (g - x0) s + K F(s),   tau sd = -alpha s

    python examples/dmp_rollout.py
"""
import numpy as np

from dmp import DMP

dt, T = 0.002, 4.0
t = np.arange(0.0, T + dt / 2, dt)
p = 10 * (t / T) ** 3 - 15 * (t / T) ** 4 + 6 * (t / T) ** 5   # minimum jerk: at rest at both ends
# a demonstration: from (0.37, 0.40, -pi/2) round a bend to (0.75, 0.30, -pi/2), turning the blade on the way
X = np.stack([0.37 + 0.38 * p, 0.40 - 0.10 * p + 0.12 * np.sin(np.pi * p) ** 2,
              -np.pi / 2 + 0.3 * np.sin(np.pi * p)], axis=1)

dmp = DMP(3, K=100.0, tau=T, alpha=4.0, angular=[False, False, True])
s, F = dmp.fit_demo(t, X)                      # the forcing terms that reproduce the demonstration
dmp.reset(X[0], X[-1])
path = np.array([dmp.step(F[k], dt) for k in range(len(t) - 1)])
print(f"{len(path)} ticks; largest deviation from the demonstration: "
      f"{np.abs(path - X[1:]).max() * 1000:.2f} mm; end at {np.round(path[-1], 3)}")
