"""A training's curves: training and validation loss per stage, one panel each."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..outputs import atomic_write


def plot_curves(history: dict, path: Path, titles: dict[str, str]) -> None:
    """One panel per stage of `titles` (in its order) with epochs in `history`, log scale when every
    loss is positive; written atomically as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    stages = [s for s in titles if history.get(s)]
    fig, axes = plt.subplots(1, max(len(stages), 1), figsize=(4.5 * max(len(stages), 1), 3.5), squeeze=False)
    for ax, stage in zip(axes[0], stages):
        rows = history[stage]
        epochs = [r["epoch"] for r in rows]
        ax.plot(epochs, [r["train_loss"] for r in rows], "o-", label="training")
        val = [r.get("val_loss") for r in rows]
        if any(v is not None for v in val):
            ax.plot(epochs, [np.nan if v is None else v for v in val], "s-", label="validation")
        ax.set_title(titles[stage], fontsize=9)
        ax.set_xlabel("epoch")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("loss")
        if all(v is not None and v > 0 for v in [r["train_loss"] for r in rows] + val):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if not stages:
        axes[0][0].text(0.5, 0.5, "no epochs yet", ha="center", va="center")
    fig.tight_layout()

    def save(p: Path):
        with open(p, "wb") as f:
            fig.savefig(f, format="png", dpi=100)
    try:
        atomic_write(path, save)
    finally:
        plt.close(fig)
