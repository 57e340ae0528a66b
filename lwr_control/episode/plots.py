"""forcing.png of `lwr run`: the policy's forcing terms over time beside the teacher's at the true
state (the thesis' Fig. 3.21), with the pushes of the trash marked."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.outputs import atomic_write

TERMS = ("F1 (x)", "F2 (y)", "F3 (yaw)")


def plot_forcing(log_csv: str | Path, path: str | Path, policy: str, disturbances=()) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = np.genfromtxt(log_csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    t = log["t"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, log[f"F{i + 1}"], color="tab:red", lw=1.2, label=policy)
        teacher = log[f"F{i + 1}_teacher"].astype(float)
        known = np.isfinite(teacher)  # the loop queries the teacher at the camera rate
        if known.any():
            ax.plot(t[known], teacher[known], color="black", lw=1.0, ls="--", label="teacher (true position)")
        for d in disturbances:
            ax.axvline(d[0], color="tab:blue", lw=0.8, alpha=0.6)
        ax.set_ylabel(TERMS[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("time (s)" + ("; blue: the trash was pushed" if len(disturbances) else ""))
    fig.suptitle("Forcing terms during the episode")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
