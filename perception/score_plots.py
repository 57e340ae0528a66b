"""The figures of `lwr score`: true against predicted forcing terms (thesis Figs. 3.15/3.16) and the
network's feature maps for one frame (Figs. 3.13/3.14)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from .coords import from_normalized
from .grid import normalized_to_map
from .inference import Predictor
from .outputs import atomic_write
from .preprocess import preprocess

TERMS = ("F1 (x)", "F2 (y)", "F3 (yaw)")


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))


def plot_forcing_fit(predictions: Sequence, path: Path, title: str) -> None:
    """One row per motion, one column per forcing term: the recorded F and the network's, over s."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = len(predictions)
    fig, axes = plt.subplots(rows, 3, figsize=(11, 2.1 * rows + 0.6), squeeze=False, sharex=True)
    for r, p in enumerate(predictions):
        # over the frame index: the clock s decays exponentially, and over s the push and the turn
        # at the motion's end would crowd into the last few percent of the axis
        for i in range(3):
            ax = axes[r, i]
            ax.plot(p.frames, p.true_forcing[:, i], color="black", lw=1.4, label="recorded (teacher)")
            ax.plot(p.frames, p.forcing[:, i], color="tab:red", lw=1.0, ls="--", label="CNN")
            if r == 0:
                ax.set_title(TERMS[i])
            if i == 0:
                ax.set_ylabel(p.motion.name, fontsize=8)
            if r == rows - 1:
                ax.set_xlabel("frame")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Forcing terms, recorded vs predicted: {title}")
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.4 / fig.get_figheight()))  # room for the title above the columns
    _save(fig, path)
    plt.close(fig)


def plot_feature_maps(predictor: Predictor, prediction, path: Path) -> None:
    """The input crop, the 32 maps of the last conv layer and their channel mean with the position."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    index = int(prediction.frames[len(prediction.frames) // 2])
    frame = prediction.motion.image(index)
    prediction.motion.close()
    model = predictor.model
    x = torch.from_numpy(preprocess(frame, predictor.input_size, predictor.cover))[None]
    with torch.no_grad():
        maps = torch.relu(model.conv3(torch.relu(model.conv2(torch.relu(model.conv1(x))))))[0].numpy()
    reduced = maps.mean(axis=0)
    k = int(np.searchsorted(prediction.frames, index))
    size = predictor.input_size

    fig = plt.figure(figsize=(13, 6.2))
    grid = fig.add_gridspec(4, 12)
    ax = fig.add_subplot(grid[:2, :4])
    ax.imshow(frame)
    u, v = from_normalized(prediction.position[k])
    ax.plot([u], [v], "o", mfc="none", mec="red", ms=12, label="predicted")
    ax.axvline(159.5, color="white", lw=0.6)
    ax.set_title(f"{prediction.motion.name}, frame {index} (the net sees the right 480x480)", fontsize=9)
    ax.axis("off")
    ax = fig.add_subplot(grid[2:, :4])
    ax.imshow(reduced, cmap="viridis")
    pu, pv = normalized_to_map(prediction.position[k], size)
    ax.plot([pu], [pv], "o", mfc="none", mec="red", ms=10, label="predicted")
    if prediction.true_position is not None:
        tu, tv = normalized_to_map(prediction.true_position[k], size)
        ax.plot([tu], [tv], "+", color="white", ms=10, label="true")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(f"reduced map (channel mean), {size}x{size}", fontsize=9)
    ax.axis("off")
    for c in range(maps.shape[0]):
        ax = fig.add_subplot(grid[c // 8, 4 + c % 8])
        ax.imshow(maps[c], cmap="gray")
        ax.set_xticks([]), ax.set_yticks([])
    fig.suptitle("Feature maps of the last conv layer (32) and their reduced map")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
