"""Training ThesisCNN in the thesis' three stages (section 2.3.3, Table 2.3), resumable.

Stages, in order (each starts from the weights the previous one ended with):

    "fc"          the FC head alone: (true normalized trash position, s) -> F, MAE loss,
                  learning rate 0.01 -> 0.001 -> 0.0001 switching every 20 epochs
    "conv"        conv layers + soft-argmax alone: image -> normalized position, MSE loss
                  (plus a heatmap term, `heatmap_weight`),
                  learning rate 0.001 halved every 3 epochs down to 0.0001
    "end_to_end"  everything: image, s -> F, MSE loss (plus a position term,
                  `end_to_end_position_weight`), the same schedule as "conv"

Adam (0.9, 0.999, 1e-8), training set shuffled every epoch. The split is by motion (thesis
2.3.1): `validation_split` orders motions by their forcing-term curves and takes evenly spaced
ones, so the validation motions cover the range of shapes.

Files under out_dir:
    checkpoints/<stage>.pt   model + optimizer + epochs done + RNG state + history, every epoch
    <stage>.npz              the weights at the end of a stage (save_npz), as the thesis kept them
    weights.npz              the final weights (save_npz)
    history.json             per-stage, per-epoch losses and validation metrics
    curves.png               training / validation loss per stage
    report.json              what `train` returns
    training.json            the settings: the model, the config's identity, the data's (`data_identity`)
All written under a temporary name and renamed, so an interrupted run leaves no half file.
Calling `train` again with the same out_dir and settings skips finished stages and resumes a
partial one at its next epoch; asking for more epochs than a finished stage had continues it (and
restarts the later stages, whose starting weights have changed). Other settings or other data are
refused before any work (perception.outputs), unless `overwrite` removes the earlier training.

Validation metrics: position error in pixels of a 200x200 frame (normalized error * 100),
horizontal and vertical mean absolute; forcing-term MAE per dimension.

Augmentation (`augment`, thesis 2.3.3 "Data augmentation", perception.augment): "none" trains on the
recorded frames as they are (for several real objects: frames rendered with them in place);
"paste" trains the image stages on the motions' background frames (rendered without the trash)
with an object crop pasted on, a fresh composite per sample and epoch: at a random position in
the central square for "conv" (labels: the pasted position), at the frame's own trash position
for "end_to_end" (labels: its forcing terms). The crops are cut from the training motions' frames
by difference against their backgrounds. Validation always uses the recorded frames, so its
scores are those of real objects in place.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .coords import PIXELS_200_PER_UNIT, to_normalized
from .dataset import Motion, read_dataset
from .augment import AUGMENTATIONS, Paster, collect_crops
from .grid import coordinate_grid
from .models import ThesisCNN
from .outputs import atomic_write as _atomic_write, prepare_folder, write_json as _write_json
from .preprocess import Cover, preprocess
from .softargmax import soft_argmax
from .weights import save_npz

STAGES = ("fc", "conv", "end_to_end")
CHECKPOINTS = "checkpoints"
MANIFEST = "training.json"
# everything a training writes into its folder (both models'), temporary files included
OUTPUTS = (MANIFEST, CHECKPOINTS, "*.npz", "history.json", "curves.png", "report.json", ".*.tmp")


# ----------------------------------------------------------------------------------------------
# configuration

@dataclass(frozen=True)
class TrainConfig:
    """Training settings; the defaults fit a 2-core CPU, `TrainConfig.thesis()` is Table 2.3."""
    input_size: int = 96                 # network input S x S (thesis: 200)
    batch_size: int = 32                 # thesis: 100
    # the FC head underfits at the thesis' 20 epochs per learning rate (F3 MAE 0.12 on validation after
    # 30 epochs, 0.047 after 240 with 80 per rate, on 30 marker motions): it is seconds of training
    fc_epochs: int = 240
    conv_epochs: int = 8
    end_to_end_epochs: int = 4
    fc_lrs: tuple[float, ...] = (0.01, 0.001, 0.0001)   # switched every fc_lr_every epochs
    fc_lr_every: int = 80
    conv_lr: float = 0.001               # halved every conv_halve_every epochs, not below conv_lr_min
    conv_halve_every: int = 3
    conv_lr_min: float = 0.0001
    end_to_end_lr: float = 0.001
    end_to_end_halve_every: int = 3
    end_to_end_lr_min: float = 0.0001
    frame_stride: int = 2                # every k-th frame of each motion
    n_validation: int = 5                # validation motions (thesis: 5 of 50)
    seed: int = 1                        # thesis: numpy / TensorFlow seed 1
    threads: int = 2                     # torch.set_num_threads during training
    device: str = "cpu"
    inverse_temperature: float = 1.0     # ThesisCNN's start (pairs with conv3_init="thesis")
    conv3_init: str = "thesis"
    cover: Cover | None = None           # base-marker cover (thesis Fig. 2.4), if any
    augment: str = "none"                # "none" or "paste" (see the module docstring)
    # random pastes in [margin, 1 - margin] of the map; the thesis' [50, 150] of 200 is 0.25, but our
    # camera sees the dustpan (where every motion ends) at 0.84 of the map's height
    paste_margin: float = 0.1
    crop_radius_px: float = 24.0         # half window that must hold a whole object, pixels of a 200x200 frame
    crop_threshold: int = 12             # grey levels that count as "differs from the background"
    # loss terms beyond the thesis' (0 turns each off; thesis() does): a heatmap term in "conv" pulls
    # the whole softmax distribution onto a Gaussian at the label, so distractors elsewhere on the
    # map are pushed down (the position MSE alone is met by a spread of blobs around the label and
    # gives weak gradients far from it); a position term in "end_to_end" keeps the soft-argmax on the
    # object while F is fitted. On the four real objects the conv stage ended at 1.65 / 1.83 px with
    # the heatmap term against 3.7 / 4.6 px without, and end to end at 0.42 / 0.63 px with the
    # position term against 6.2 / 13.3 px without (docs/model_card_real.md)
    heatmap_weight: float = 0.01
    heatmap_sigma_px: float = 3.0        # the Gaussian's sigma, pixels of a 200x200 frame
    end_to_end_position_weight: float = 10.0

    def __post_init__(self):
        def need(ok: bool, name: str, what: str):
            if not ok:
                raise ValueError(f"TrainConfig.{name} must be {what}, got {getattr(self, name)!r}")

        def is_int(name: str) -> bool:
            v = getattr(self, name)
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        def is_pos(name: str) -> bool:
            v = getattr(self, name)
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0

        need(is_int("input_size") and self.input_size >= 8, "input_size", "an integer >= 8")
        need(is_int("batch_size") and self.batch_size >= 1, "batch_size", "a positive integer")
        for name in ("fc_epochs", "conv_epochs", "end_to_end_epochs"):
            need(is_int(name) and getattr(self, name) >= 0, name, "a non-negative integer")
        object.__setattr__(self, "fc_lrs", tuple(self.fc_lrs) if isinstance(self.fc_lrs, (list, tuple))
                           else self.fc_lrs)
        need(isinstance(self.fc_lrs, tuple) and len(self.fc_lrs) > 0
             and all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in self.fc_lrs),
             "fc_lrs", "a non-empty sequence of positive learning rates")
        for name in ("fc_lr_every", "conv_halve_every", "end_to_end_halve_every", "frame_stride",
                     "n_validation", "threads"):
            need(is_int(name) and getattr(self, name) >= 1, name, "a positive integer")
        for name in ("conv_lr", "conv_lr_min", "end_to_end_lr", "end_to_end_lr_min", "inverse_temperature"):
            need(is_pos(name), name, "a positive finite number")
        need(self.conv_lr_min <= self.conv_lr, "conv_lr_min", f"<= conv_lr ({self.conv_lr})")
        need(self.end_to_end_lr_min <= self.end_to_end_lr, "end_to_end_lr_min",
             f"<= end_to_end_lr ({self.end_to_end_lr})")
        need(is_int("seed") and self.seed >= 0, "seed", "a non-negative integer")
        need(self.conv3_init in ThesisCNN.CONV3_INITS, "conv3_init", f"one of {ThesisCNN.CONV3_INITS}")
        need(self.cover is None or isinstance(self.cover, Cover), "cover", "None or a perception.preprocess.Cover")
        need(self.augment in AUGMENTATIONS, "augment", f"one of {AUGMENTATIONS}")
        need(isinstance(self.paste_margin, (int, float)) and not isinstance(self.paste_margin, bool)
             and 0.0 <= self.paste_margin < 0.5, "paste_margin", "a number in [0, 0.5)")
        need(is_pos("crop_radius_px"), "crop_radius_px", "a positive finite number")
        need(is_int("crop_threshold") and 0 <= self.crop_threshold < 255, "crop_threshold", "an integer in 0..254")
        for name in ("heatmap_weight", "end_to_end_position_weight"):
            need(is_pos(name) or getattr(self, name) == 0, name, "a non-negative finite number")
        need(is_pos("heatmap_sigma_px"), "heatmap_sigma_px", "a positive finite number")
        try:
            torch.device(self.device)
        except (RuntimeError, TypeError):
            need(False, "device", "a torch device name such as 'cpu' or 'cuda'")

    @classmethod
    def thesis(cls, **overrides) -> TrainConfig:
        """The thesis' setting (Table 2.3): 200x200, batch 100, every frame, on a GPU.

        The thesis gives no epoch counts; 60 FC epochs run its three learning rates 20 epochs
        each, 20 conv and 10 end-to-end epochs reach the 0.0001 floor and stay there a while.
        """
        settings = {"input_size": 200, "batch_size": 100, "fc_epochs": 60, "fc_lr_every": 20, "conv_epochs": 20,
                    "end_to_end_epochs": 10, "frame_stride": 1, "heatmap_weight": 0.0,
                    "end_to_end_position_weight": 0.0,
                    "device": "cuda" if torch.cuda.is_available() else "cpu"}
        settings.update(overrides)
        return cls(**settings)

    def epochs(self, stage: str) -> int:
        return {"fc": self.fc_epochs, "conv": self.conv_epochs, "end_to_end": self.end_to_end_epochs}[_stage(stage)]

    def learning_rate(self, stage: str, epoch: int) -> float:
        """The learning rate of 0-based `epoch` of `stage`."""
        if _stage(stage) == "fc":
            return float(self.fc_lrs[min(epoch // self.fc_lr_every, len(self.fc_lrs) - 1)])
        if stage == "conv":
            lr, every, floor = self.conv_lr, self.conv_halve_every, self.conv_lr_min
        else:
            lr, every, floor = self.end_to_end_lr, self.end_to_end_halve_every, self.end_to_end_lr_min
        return float(max(lr * 0.5 ** (epoch // every), floor))

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["fc_lrs"] = list(self.fc_lrs)
        if self.cover is not None:
            d["cover"]["colour"] = list(self.cover.colour)
        return d

    def _identity(self) -> dict:
        """What a checkpoint must agree on to be resumed (epoch counts and threads may change)."""
        d = self.to_dict()
        for name in ("fc_epochs", "conv_epochs", "end_to_end_epochs", "threads", "device"):
            d.pop(name)
        if self.augment == "none":   # the paste settings do not matter then: older checkpoints stay resumable
            for name in ("augment", "paste_margin", "crop_radius_px", "crop_threshold"):
                d.pop(name)
        if self.heatmap_weight == 0:
            d.pop("heatmap_weight")
            d.pop("heatmap_sigma_px")
        if self.end_to_end_position_weight == 0:
            d.pop("end_to_end_position_weight")
        return d


def _stage(stage: str) -> str:
    if stage not in STAGES:
        raise ValueError(f"unknown training stage {stage!r}; known: {STAGES}")
    return stage


# ----------------------------------------------------------------------------------------------
# split and data

def forcing_summary(forcing: np.ndarray) -> np.ndarray:
    """A motion's forcing-term curves (N, 3) -> its summary: mean and spread of each term."""
    forcing = np.asarray(forcing, dtype=float)
    return np.concatenate([forcing.mean(axis=0), forcing.std(axis=0)])


def validation_split(forcing_curves: Sequence[np.ndarray], n_validation: int) -> list[int]:
    """Indices of validation motions, evenly spread over the range of forcing-term shapes.

    Each motion is summarised by the mean and spread of F1..F3; the summaries are standardised
    and projected on their first principal component (sign fixed so the largest loading is
    positive), motions are ordered along it (ties by index), and the motions at the centres of
    n_validation equal parts of that order are taken: for 50 motions and 5, ranks 5, 15, ..., 45.
    Deterministic, and no extreme shape is left out of training.
    """
    n = len(forcing_curves)
    if not 1 <= n_validation < n:
        raise ValueError(f"validation_split: need 1 <= n_validation < number of motions ({n}), got {n_validation}")
    summary = np.stack([forcing_summary(f) for f in forcing_curves])
    scale = summary.std(axis=0)
    z = (summary - summary.mean(axis=0)) / np.where(scale > 1e-12, scale, 1.0)
    _, _, vt = np.linalg.svd(z, full_matrices=False)
    component = vt[0] * np.sign(vt[0][np.argmax(np.abs(vt[0]))] or 1.0)
    score = np.round(z @ component, 12)
    order = np.lexsort((np.arange(n), score))
    ranks = [int((i + 0.5) * n / n_validation) for i in range(n_validation)]
    return sorted(int(order[r]) for r in ranks)


LabelFn = Callable[[Motion], np.ndarray]


class FrameDataset:
    """Preprocessed frames of some motions in memory, with their labels.

    images   (N, 3, S, S) uint8: preprocess()'s output before its normalisation (exact), so
             `batch()` gives exactly preprocess()'s floats at a quarter of the memory
    s        (N,) clock; position (N, 2) normalized trash position; forcing (N, 3); motion (N,) index
    Labels come from the sidecar's "trash_pixels" (simulation); for recordings without one pass
    `labels`, a function motion -> (N, 2) full-frame trash pixels (e.g. a marker detector).
    With `backgrounds`, also `backgrounds` (N, 3, S, S) uint8: the same frames without the trash.
    """

    def __init__(self, motions: Sequence[Motion], input_size: int, frame_stride: int = 1,
                 cover: Cover | None = None, labels: LabelFn | None = None, progress: bool = False,
                 backgrounds: bool = False):
        if backgrounds:
            missing = [m.name for m in motions if not m.has_backgrounds]
            if missing:
                raise ValueError(f"{motions[0].path.parent}: motions without background frames ({', '.join(missing)}); "
                                 "record them with 'lwr dataset generate --backgrounds'")
        images, backs, s, position, forcing, owner = [], [], [], [], [], []
        frames = [(k, i) for k, m in enumerate(motions) for i in range(0, len(m), frame_stride)]
        pixels = {}
        for k, m in enumerate(motions):
            uv = labels(m) if labels is not None else m.trash_pixels
            if uv is None:
                raise ValueError(f"{m.path}: no trash pixel labels (its motion.json has no 'trash_pixels'); "
                                 "real recordings need labels: pass labels=<function motion -> (N, 2) pixels>")
            uv = np.asarray(uv, dtype=float)
            if uv.shape != (len(m), 2):
                raise ValueError(f"{m.path}: trash pixel labels have shape {uv.shape}, expected ({len(m)}, 2)")
            pixels[k] = to_normalized(uv)
        iterator = frames
        if progress:
            from tqdm import tqdm
            iterator = tqdm(frames, desc="loading frames", unit="frame", leave=False)
        for k, i in iterator:
            m = motions[k]
            images.append(_as_stored(preprocess(m.image(i), input_size, cover)))
            if backgrounds:
                backs.append(_as_stored(preprocess(m.background(i), input_size, cover)))
            s.append(m.s[i])
            position.append(pixels[k][i])
            forcing.append(m.forcing[i])
            owner.append(k)
        self.names = [m.name for m in motions]
        self.input_size = input_size
        empty = torch.zeros((0, 3, input_size, input_size), dtype=torch.uint8)
        self.images = torch.from_numpy(np.stack(images)) if images else empty
        self.backgrounds = (torch.from_numpy(np.stack(backs)) if backs else empty) if backgrounds else None
        self.s = torch.tensor(np.asarray(s, dtype=np.float32))
        self.position = torch.tensor(np.asarray(position, dtype=np.float32).reshape(-1, 2))
        self.forcing = torch.tensor(np.asarray(forcing, dtype=np.float32).reshape(-1, 3))
        self.motion = torch.tensor(np.asarray(owner, dtype=np.int64))

    def __len__(self) -> int:
        return self.s.shape[0]

    def batch(self, index: torch.Tensor, device: torch.device | str = "cpu", images: bool = True) -> dict:
        """Samples `index` as float tensors on `device`; images normalised with eq. (2.16)."""
        out = {"s": self.s[index].to(device), "position": self.position[index].to(device),
               "forcing": self.forcing[index].to(device)}
        if images:
            out["images"] = _normalise(self.images[index].to(device))
        return out


def _as_stored(x: np.ndarray) -> np.ndarray:
    """preprocess()'s floats -> the uint8 they came from (exact: they are (k - 128) / 128)."""
    return np.rint(x * 128.0 + 128.0).astype(np.uint8)


def _normalise(images: torch.Tensor) -> torch.Tensor:
    """Stored uint8 maps -> network input, eq. (2.16): (x - 128) / 128."""
    return (images.float() - 128.0) / 128.0


class PasteAugmentation:
    """The "paste" augmentation of a training set: crops cut from it, pasted on its backgrounds."""

    def __init__(self, data: FrameDataset, config: TrainConfig):
        if data.backgrounds is None:
            raise ValueError("PasteAugmentation: the training set was loaded without background frames")
        crops = collect_crops(data.images.numpy(), data.backgrounds.numpy(), data.position.numpy(),
                              config.crop_radius_px, config.crop_threshold,
                              [f"{data.names[int(k)]}:{i}" for i, k in enumerate(data.motion.tolist())])
        self.data, self.seed = data, config.seed
        self.paster = Paster(crops, data.input_size, config.paste_margin)

    def __len__(self) -> int:
        return len(self.paster.crops)

    def rng(self, stage: str, epoch: int) -> np.random.Generator:
        """One stream per stage and epoch, so a resumed run pastes what an uninterrupted one would."""
        return np.random.default_rng([self.seed, STAGES.index(stage), epoch])

    def apply(self, b: dict, index: torch.Tensor, stage: str, rng: np.random.Generator, device) -> dict:
        """Replace the batch's images (and, for "conv", positions) by composites."""
        at = None if stage == "conv" else b["position"].cpu().numpy()
        images, labels = self.paster.batch(self.data.backgrounds[index].numpy(), rng, at)
        b["images"] = _normalise(torch.from_numpy(images).to(device))
        b["position"] = torch.as_tensor(labels, dtype=torch.float32, device=device)
        return b


# ----------------------------------------------------------------------------------------------
# stages

def _stage_parameters(model: ThesisCNN, stage: str) -> list[nn.Parameter]:
    if stage == "fc":
        modules = (model.fc1, model.fc2, model.out)
    elif stage == "conv":
        modules = (model.conv1, model.conv2, model.conv3, model.softargmax)
    else:
        modules = (model,)
    return [p for mod in modules for p in mod.parameters() if p.requires_grad]


def heatmap_loss(logits: torch.Tensor, position: torch.Tensor, sigma: float) -> torch.Tensor:
    """Cross-entropy of softmax(logits) (N, 1, H, W) against a Gaussian of std `sigma` (normalized units)
    at each (nu, nv) of `position` (N, 2), minus the Gaussian's own entropy: 0 when they agree."""
    n, _, h, w = logits.shape
    nu, nv = coordinate_grid(h, w, logits.dtype, logits.device)
    d2 = (nu[None] - position[:, 0, None, None]) ** 2 + (nv[None] - position[:, 1, None, None]) ** 2
    target = torch.softmax((-d2 / (2 * sigma ** 2)).reshape(n, h * w), dim=-1)
    log_p = torch.log_softmax(logits.reshape(n, h * w), dim=-1)
    return (target * (torch.log(target.clamp_min(1e-30)) - log_p)).sum(-1).mean()


def _stage_loss(model: ThesisCNN, stage: str, b: dict, config: TrainConfig) -> torch.Tensor:
    if stage == "fc":
        return nn.functional.l1_loss(model.head(b["position"], b["s"]), b["forcing"])
    logits = model.softargmax.logits(model.reduced_map(b["images"]))
    position = soft_argmax(logits)[0][:, 0]   # model.position, keeping the logits for the heatmap term
    if stage == "conv":
        loss = nn.functional.mse_loss(position, b["position"])
        if config.heatmap_weight:
            sigma = config.heatmap_sigma_px / PIXELS_200_PER_UNIT
            loss = loss + config.heatmap_weight * heatmap_loss(logits, b["position"], sigma)
        return loss
    loss = nn.functional.mse_loss(model.head(position, b["s"]), b["forcing"])
    if config.end_to_end_position_weight:
        loss = loss + config.end_to_end_position_weight * nn.functional.mse_loss(position, b["position"])
    return loss


@torch.no_grad()
def evaluate(model: ThesisCNN, data: FrameDataset, stage: str = "end_to_end", batch_size: int = 100,
             device: torch.device | str = "cpu") -> dict:
    """The stage's loss and metrics on `data`.

    fc: forcing MAE of the head on the true positions. conv, end_to_end: position error in
    pixels of a 200x200 frame (mean |error| * 100, horizontal and vertical) and forcing MAE of
    the whole model (the head fed the predicted position).
    """
    model.eval()
    n = len(data)
    if n == 0:
        return {}
    loss_sum, pos_err, f_err = 0.0, torch.zeros(2, dtype=torch.float64), torch.zeros(3, dtype=torch.float64)
    use_images = stage != "fc"
    for start in range(0, n, batch_size):
        index = torch.arange(start, min(start + batch_size, n))
        b = data.batch(index, device, images=use_images)
        if use_images:
            position = model.position(b["images"])
            pos_err += (position - b["position"]).abs().sum(0).double().cpu()
        else:
            position = b["position"]
        forcing = model.head(position, b["s"])
        f_err += (forcing - b["forcing"]).abs().sum(0).double().cpu()
        if stage == "fc":
            loss = nn.functional.l1_loss(forcing, b["forcing"], reduction="sum") / 3
        elif stage == "conv":
            loss = nn.functional.mse_loss(position, b["position"], reduction="sum") / 2
        else:
            loss = nn.functional.mse_loss(forcing, b["forcing"], reduction="sum") / 3
        loss_sum += float(loss)
    metrics = {"loss": loss_sum / n}
    if use_images:
        px = (pos_err / n * PIXELS_200_PER_UNIT).tolist()
        metrics.update(position_px_u=px[0], position_px_v=px[1])
    mae = (f_err / n).tolist()
    metrics.update(forcing_mae_F1=mae[0], forcing_mae_F2=mae[1], forcing_mae_F3=mae[2])
    return metrics


def plot_curves(history: dict, path: Path) -> None:
    """Training and validation loss per stage, one panel each, log scale; written atomically."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    stages = [s for s in STAGES if history.get(s)]
    fig, axes = plt.subplots(1, max(len(stages), 1), figsize=(4.5 * max(len(stages), 1), 3.5), squeeze=False)
    for ax, stage in zip(axes[0], stages):
        rows = history[stage]
        epochs = [r["epoch"] for r in rows]
        ax.plot(epochs, [r["train_loss"] for r in rows], "o-", label="training")
        val = [r.get("val_loss") for r in rows]
        if any(v is not None for v in val):
            ax.plot(epochs, [np.nan if v is None else v for v in val], "s-", label="validation")
        ax.set_title({"fc": "FC head (MAE on F)", "conv": "conv + soft-argmax (MSE on position)",
                      "end_to_end": "end to end (MSE on F)"}[stage], fontsize=9)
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
        _atomic_write(path, save)
    finally:
        plt.close(fig)


def resume_stage(ckpt_path: Path, identity: dict, parent, modules: dict, optimizer, generator: torch.Generator,
                 seed: int, stage: str, log: Callable[[str], None]) -> tuple[list[dict], int]:
    """Load a stage's checkpoint into `modules` (by checkpoint key), the optimizer and the RNGs, and
    return its (history, epochs done); a fresh stage is seeded instead. A checkpoint of other
    settings is an error; one whose earlier stage has changed since (`parent`) restarts the stage."""
    generator.manual_seed(seed)
    if ckpt_path.is_file():
        ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        if ckpt["config"] != identity:
            raise ValueError(f"{ckpt_path}: written with other settings ({ckpt['config']}); "
                             "use another output folder or remove it")
        if ckpt["parent"] == parent:
            for key, module in modules.items():
                module.load_state_dict(ckpt[key])
            optimizer.load_state_dict(ckpt["optimizer"])
            generator.set_state(ckpt["generator"])
            torch.set_rng_state(ckpt["torch_rng"])
            if ckpt["epoch"]:
                return ckpt["history"], ckpt["epoch"]
        else:
            log(f"{stage}: the previous stage changed since this checkpoint; restarting {stage}")
    torch.manual_seed(seed)
    return [], 0


def _save_checkpoint(path: Path, state: dict) -> None:
    _atomic_write(path, lambda p: torch.save(state, p))


def _run_stage(stage: str, model: ThesisCNN, config: TrainConfig, train_set: FrameDataset,
               val_set: FrameDataset, ckpt_path: Path, parent: dict, history_all: dict,
               out_dir: Path, progress: bool, log: Callable[[str], None],
               augmentation: PasteAugmentation | None = None) -> dict:
    """Train (or resume) one stage; returns {"epochs_run", "seconds_this_run"}; `model` ends trained."""
    device = torch.device(config.device)
    target = config.epochs(stage)
    model.to(device)
    params = _stage_parameters(model, stage)
    optimizer = torch.optim.Adam(params, lr=config.learning_rate(stage, 0), betas=(0.9, 0.999), eps=1e-8)
    generator = torch.Generator()
    history, done = resume_stage(ckpt_path, config._identity(), parent, {"model": model}, optimizer, generator,
                                 config.seed * 1000 + STAGES.index(stage), stage, log)
    history_all[stage] = history
    if done >= target:
        model.cpu()
        return {"epochs_run": 0, "seconds_this_run": 0.0}
    for p in model.parameters():
        p.requires_grad_(False)
    for p in params:
        p.requires_grad_(True)
    use_images = stage != "fc"
    if not use_images:
        augmentation = None
    n = len(train_set)
    t_stage = time.perf_counter()
    epochs_run = 0
    try:
        for epoch in range(done, target):
            t0 = time.perf_counter()
            lr = config.learning_rate(stage, epoch)
            for group in optimizer.param_groups:
                group["lr"] = lr
            model.train()
            order = torch.randperm(n, generator=generator)
            paste_rng = augmentation.rng(stage, epoch) if augmentation is not None else None
            starts = range(0, n, config.batch_size)
            bar = None
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(starts), desc=f"{stage} {epoch + 1}/{target}", unit="batch", leave=False)
            loss_sum = 0.0
            for start in starts:
                index = order[start:start + config.batch_size]
                b = train_set.batch(index, device, images=use_images and augmentation is None)
                if augmentation is not None:
                    b = augmentation.apply(b, index, stage, paste_rng, device)
                optimizer.zero_grad(set_to_none=True)
                loss = _stage_loss(model, stage, b, config)
                loss.backward()
                optimizer.step()
                loss_sum += float(loss.detach()) * len(index)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(loss=f"{float(loss.detach()):.4g}")
            if bar is not None:
                bar.close()
            row = {"epoch": epoch + 1, "lr": lr, "train_loss": loss_sum / max(n, 1)}
            metrics = evaluate(model, val_set, stage, max(config.batch_size, 100), device)
            if metrics:
                row["val_loss"] = metrics.pop("loss")
                row.update({f"val_{k}": v for k, v in metrics.items()})
            row["seconds"] = time.perf_counter() - t0
            history.append(row)
            epochs_run += 1
            _save_checkpoint(ckpt_path, {
                "stage": stage, "epoch": epoch + 1, "model": {k: v.detach().cpu() for k, v in
                                                              model.state_dict().items()},
                "optimizer": optimizer.state_dict(), "generator": generator.get_state(),
                "torch_rng": torch.get_rng_state(), "history": history, "parent": parent,
                "config": config._identity()})
            _write_json(out_dir / "history.json", history_all)
            log(f"{stage} epoch {epoch + 1}/{target}: " + ", ".join(
                f"{k} {v:.4g}" for k, v in row.items() if k not in ("epoch",)))
    finally:
        for p in model.parameters():
            p.requires_grad_(True)
        model.cpu()
    return {"epochs_run": epochs_run, "seconds_this_run": time.perf_counter() - t_stage}


def data_identity(motions: Sequence[Motion]) -> dict:
    """What a training folder records of its data: the motion count and a digest of every motion's
    name, data.txt rows and sidecar (the frames follow from them in a generated dataset)."""
    digest = hashlib.sha256()
    for m in motions:
        digest.update(m.name.encode())
        digest.update(np.ascontiguousarray(m.data, dtype=np.float64).tobytes())
        digest.update(json.dumps(m.sidecar, sort_keys=True).encode())
    return {"motions": len(motions), "sha256": digest.hexdigest()[:16]}


def train(data_dir, out_dir, config: TrainConfig | None = None, stages: Sequence[str] = STAGES,
          progress: bool = True, labels: LabelFn | None = None, log: Callable[[str], None] | None = None,
          overwrite: bool = False) -> dict:
    """Train ThesisCNN on the motions in data_dir; files go to out_dir (see the module docstring).

    `stages` picks which of "fc", "conv", "end_to_end" to train this call; a stage left out
    still passes on the weights of its checkpoint, if out_dir has one. `overwrite` removes an
    earlier training of other settings or data from out_dir (else it is refused). Returns a report:
    {"stages": {stage: {"epochs", "epochs_run", "seconds", "seconds_this_run", "last"}},
     "metrics": validation metrics of the final model, "split": motion names, "samples",
     "paths": {...}, "config": {...}}.
    """
    config = config or TrainConfig()
    for stage in stages:
        _stage(stage)
    if log is None:
        log = (lambda msg: None) if not progress else (lambda msg: print(msg, flush=True))
    out_dir = Path(out_dir)
    motions = read_dataset(data_dir)
    if config.n_validation >= len(motions):
        raise ValueError(f"{data_dir}: {len(motions)} motions, too few for n_validation={config.n_validation}")
    prepare_folder(out_dir, OUTPUTS, overwrite, "training", MANIFEST,
                   {"model": "ThesisCNN", "config": config._identity(), "data": data_identity(motions)})
    (out_dir / CHECKPOINTS).mkdir(exist_ok=True)
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    try:
        val_index = validation_split([m.forcing for m in motions], config.n_validation)
        train_motions = [m for i, m in enumerate(motions) if i not in val_index]
        val_motions = [motions[i] for i in val_index]
        t_load = time.perf_counter()
        paste = config.augment == "paste" and any(s != "fc" for s in stages)
        train_set = FrameDataset(train_motions, config.input_size, config.frame_stride, config.cover, labels, progress,
                                 backgrounds=paste)
        val_set = FrameDataset(val_motions, config.input_size, config.frame_stride, config.cover, labels, progress)
        augmentation = PasteAugmentation(train_set, config) if paste else None
        load_seconds = time.perf_counter() - t_load
        log(f"{len(train_set)} training frames from {len(train_motions)} motions, {len(val_set)} validation "
            f"frames from {len(val_motions)} ({', '.join(m.name for m in val_motions)}); loaded in {load_seconds:.1f} s"
            + (f"; {len(augmentation)} object crops to paste" if augmentation else ""))

        model = ThesisCNN(config.input_size, config.inverse_temperature, True, config.conv3_init, config.seed)
        history_all: dict = {}
        report_stages = {}
        parent: dict = {"chain": []}    # the epochs of every earlier stage this one starts from
        for stage in STAGES:
            ckpt_path = out_dir / CHECKPOINTS / f"{stage}.pt"
            if stage in stages:
                run = _run_stage(stage, model, config, train_set, val_set, ckpt_path, parent, history_all,
                                 out_dir, progress, log, augmentation)
                if run["epochs_run"]:
                    save_npz(model, out_dir / f".{stage}.npz.tmp")
                    os.replace(out_dir / f".{stage}.npz.tmp", out_dir / f"{stage}.npz")
            elif ckpt_path.is_file():   # not trained now: pass its weights on
                ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=True)
                model.load_state_dict(ckpt["model"])
                history_all[stage] = ckpt["history"]
                run = {"epochs_run": 0, "seconds_this_run": 0.0}
            else:
                continue
            rows = history_all.get(stage, [])
            report_stages[stage] = {"epochs": len(rows), "epochs_run": run["epochs_run"],
                                    "seconds": float(sum(r["seconds"] for r in rows)),
                                    "seconds_this_run": run["seconds_this_run"],
                                    "last": rows[-1] if rows else None}
            parent = {"chain": parent["chain"] + [[stage, len(rows)]]}

        _write_json(out_dir / "history.json", history_all)
        plot_curves(history_all, out_dir / "curves.png")
        weights = out_dir / "weights.npz"
        save_npz(model, out_dir / ".weights.npz.tmp")
        os.replace(out_dir / ".weights.npz.tmp", weights)
        metrics = evaluate(model, val_set, "end_to_end", max(config.batch_size, 100), torch.device("cpu"))
        metrics.pop("loss", None)
        report = {
            "stages": report_stages,
            "metrics": metrics,
            "split": {"train": [m.name for m in train_motions], "validation": [m.name for m in val_motions]},
            "samples": {"train": len(train_set), "validation": len(val_set), "load_seconds": load_seconds,
                        "crops": len(augmentation) if augmentation else 0},
            "paths": {"out_dir": str(out_dir), "weights": str(weights), "history": str(out_dir / "history.json"),
                      "curves": str(out_dir / "curves.png"),
                      "checkpoints": {s: str(out_dir / CHECKPOINTS / f"{s}.pt") for s in report_stages},
                      "stage_weights": {s: str(out_dir / f"{s}.npz") for s in report_stages
                                        if (out_dir / f"{s}.npz").is_file()}},
            "config": config.to_dict(),
        }
        _write_json(out_dir / "report.json", report)
        return report
    finally:
        torch.set_num_threads(previous_threads)
