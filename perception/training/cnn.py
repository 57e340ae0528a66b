"""Training ThesisCNN in the thesis' three stages (section 2.3.3, Table 2.3), resumable.

Stages, in order (each starts from the weights the previous one ended with; the schedules and the
loss weights are TrainConfig's, perception/training/cnn_config.py):

    "fc"          the FC head alone: (true normalized trash position, s) -> F, MAE loss,
                  learning rate 0.01 -> 0.001 -> 0.0001 switching every `fc_lr_every` epochs
                  (80 by default, 20 in the thesis' setting)
    "conv"        conv layers + soft-argmax alone: image -> normalized position, MSE loss
                  (plus a heatmap term, `heatmap_weight`),
                  learning rate 0.001 halved every 3 epochs down to 0.0001
    "end_to_end"  everything: image, s -> F, MSE loss (plus a position term,
                  `end_to_end_position_weight`; with "gallery" on composites with the crops at
                  random places), the same schedule as "conv"

Where the data's camera was moved from its calibration (simulated scenes), the head is fed the
position plus the batch's "camera_shift" (training/data.py): the image position the calibrated
camera would have had, to which the forcing terms belong.

The staged, resumable loop, the split and the output folder's checks are perception/training/trainer.py's.

Files under out_dir:
    checkpoints/<stage>.pt   model + optimizer + epochs done + RNG state + history, every epoch
    <stage>.npz              the weights at the end of a stage (save_npz), as the thesis kept them
    weights.npz              the final weights (save_npz)
    history.json             per-stage, per-epoch losses and validation metrics
    curves.png               training / validation loss per stage
    report.json              what `train` returns
    training.json            the settings: the model, the config's identity, the data's (`data_identity`)
All written under a temporary name and renamed, so an interrupted run leaves no half file.

Validation metrics: position error in pixels of a 200x200 frame (normalized error * 100),
horizontal and vertical mean absolute; forcing-term MAE per dimension.

Augmentation (`augment`, thesis 2.3.3 "Data augmentation", perception/training/paste.py): "none"
trains on the recorded frames as they are (for several real objects: frames rendered with them in
place); "paste" trains the image stages on the motions' background frames (rendered without the
trash) with an object crop pasted on, a fresh composite per sample and epoch: at a random position
in the central square for "conv" (labels: the pasted position), at the frame's own trash position
for "end_to_end" (labels: its forcing terms). The crops are cut from the training motions' frames
by difference against their backgrounds. "gallery" (thesis 2.3.3 as the thesis did it, for a
dataset of the marker only) pastes the crops of a gallery folder (`gallery`, perception/gallery.py)
in the same two ways on the training frames with the marker removed: their background frames
where the dataset has them, else the frames inpainted over the marker's label (as for a real
recording); training.json records the gallery's content, so another gallery is refused on resume.
Validation always uses the recorded frames, so its scores are those of the objects in place.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import torch
from torch import nn

from ..coords import PIXELS_200_PER_UNIT
from ..gallery import gallery_identity, read_gallery
from ..grid import coordinate_grid
from ..models import ThesisCNN
from ..outputs import atomic_write, write_json
from ..softargmax import soft_argmax
from ..weights import save_npz
from .checkpoints import checkpoint_path
from .cnn_config import STAGES, TrainConfig
from .data import FrameDataset, LabelFn, Sets
from .paste import PasteAugmentation, gallery_augmentation
from .trainer import default_log, open_training, torch_threads, train_stages, with_dataset_cover


def heatmap_loss(logits: torch.Tensor, position: torch.Tensor, sigma: float) -> torch.Tensor:
    """Cross-entropy of softmax(logits) (N, 1, H, W) against a Gaussian of std `sigma` (normalized units)
    at each (nu, nv) of `position` (N, 2), minus the Gaussian's own entropy: 0 when they agree."""
    n, _, h, w = logits.shape
    nu, nv = coordinate_grid(h, w, logits.dtype, logits.device)
    d2 = (nu[None] - position[:, 0, None, None]) ** 2 + (nv[None] - position[:, 1, None, None]) ** 2
    target = torch.softmax((-d2 / (2 * sigma ** 2)).reshape(n, h * w), dim=-1)
    log_p = torch.log_softmax(logits.reshape(n, h * w), dim=-1)
    return (target * (torch.log(target.clamp_min(1e-30)) - log_p)).sum(-1).mean()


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
        forcing = model.head(position + b["camera_shift"], b["s"])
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


class CNNStages:
    """ThesisCNN's part of the training (perception/training/trainer.py's StagedModel)."""
    name = "ThesisCNN"
    stages = STAGES
    titles = {"fc": "FC head (MAE on F)", "conv": "conv + soft-argmax (MSE on position)",
              "end_to_end": "end to end (MSE on F)"}
    tag = ""

    def __init__(self, model: ThesisCNN, config: TrainConfig, sets: Sets,
                 augmentation: PasteAugmentation | None = None):
        self.model, self.config, self.sets, self.augmentation = model, config, sets, augmentation
        self.modules = {"model": model}

    def parameters(self, stage: str) -> list[nn.Parameter]:
        m = self.model
        modules = {"fc": (m.fc1, m.fc2, m.out), "conv": (m.conv1, m.conv2, m.conv3, m.softargmax)}.get(stage, (m,))
        return [p for mod in modules for p in mod.parameters() if p.requires_grad]

    def start(self, stage: str, device: torch.device) -> None:
        """Nothing to prepare: every CNN stage reads its batches from the frames (or pastes) directly."""

    def batches(self, stage: str, epoch: int, device: torch.device) -> Callable[[torch.Tensor], dict]:
        paste = self.augmentation if stage != "fc" else None
        rng = paste.rng(stage, epoch) if paste is not None else None

        def batch(index: torch.Tensor) -> dict:
            b = self.sets.train.batch(index, device, images=stage != "fc" and paste is None)
            return paste.apply(b, index, stage, rng, device) if paste is not None else b
        return batch

    def loss(self, stage: str, b: dict) -> torch.Tensor:
        model, config = self.model, self.config
        if stage == "fc":
            return nn.functional.l1_loss(model.head(b["position"] + b["camera_shift"], b["s"]), b["forcing"])
        logits = model.softargmax.logits(model.reduced_map(b["images"]))
        position = soft_argmax(logits)[0][:, 0]   # model.position, keeping the logits for the heatmap term
        if stage == "conv":
            loss = nn.functional.mse_loss(position, b["position"])
            if config.heatmap_weight:
                sigma = config.heatmap_sigma_px / PIXELS_200_PER_UNIT
                loss = loss + config.heatmap_weight * heatmap_loss(logits, b["position"], sigma)
            return loss
        loss = nn.functional.mse_loss(model.head(position + b["camera_shift"], b["s"]), b["forcing"])
        if config.end_to_end_position_weight:
            target = b["position"]
            if "free_images" in b:   # the gallery's crops at random places (training/paste.py)
                position, target = model.position(b["free_images"]), b["free_position"]
            loss = loss + config.end_to_end_position_weight * nn.functional.mse_loss(position, target)
        return loss

    def validate(self, stage: str, device: torch.device) -> dict:
        metrics = evaluate(self.model, self.sets.val, stage, max(self.config.batch_size, 100), device)
        if not metrics:
            return {}
        return {"val_loss": metrics.pop("loss"), **{f"val_{k}": v for k, v in metrics.items()}}

    def export(self, path: Path) -> None:
        save_npz(self.model, path, self.config.cover)


def _images(stages: Sequence[str]) -> bool:
    """Whether `stages` hold an image stage (every one but the FC head's, which sees no frame)."""
    return any(s != "fc" for s in stages)


def _pastes(config: TrainConfig, stages: Sequence[str]) -> bool:
    """Whether the image stages among `stages` paste crops cut from the dataset's own frames."""
    return config.augment == "paste" and _images(stages)


def _load(motions, config: TrainConfig, stages: Sequence[str], labels: LabelFn | None, progress: bool,
          gallery, folder: Path) -> tuple[Sets, PasteAugmentation | None]:
    """The split frames (config.frames "disk": in `folder`) and the augmentation of the image stages,
    if any (with `gallery`, its crops). "gallery" loads the background frames where every motion has
    them (else it inpaints)."""
    paste, pasting_gallery = _pastes(config, stages), _images(stages) and gallery is not None
    backgrounds = paste or (pasting_gallery and all(m.has_backgrounds for m in motions))
    sets = Sets.load(motions, config, labels, progress, backgrounds=backgrounds, folder=folder)
    if paste:
        return sets, PasteAugmentation(sets.train, config)
    return sets, gallery_augmentation(sets.train, config, gallery) if pasting_gallery else None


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
    log = default_log(progress, log)
    out_dir = Path(out_dir)
    gallery = read_gallery(config.gallery, config.input_size) if config.augment == "gallery" else None
    inputs = {"gallery": gallery_identity(config.gallery)} if gallery is not None else None
    motions = open_training(data_dir, out_dir, config, STAGES, stages, "ThesisCNN", overwrite, inputs=inputs,
                            backgrounds=_pastes(config, stages))
    config = with_dataset_cover(config, motions)
    with torch_threads(config.threads):
        sets, augmentation = _load(motions, config, stages, labels, progress, gallery, out_dir)
        log(sets.summary() + (f"; {len(augmentation)} object crops to paste" if augmentation else ""))
        model = ThesisCNN(config.input_size, config.inverse_temperature, True, config.conv3_init, config.seed)
        report_stages, _ = train_stages(CNNStages(model, config, sets, augmentation), config, out_dir, stages,
                                        progress, log)
        weights = out_dir / "weights.npz"
        atomic_write(weights, lambda p: save_npz(model, p, config.cover))
        metrics = evaluate(model, sets.val, "end_to_end", max(config.batch_size, 100), torch.device("cpu"))
        metrics.pop("loss", None)
        report = {
            "stages": report_stages,
            "metrics": metrics,
            "split": sets.split(),
            "samples": {"train": len(sets.train), "validation": len(sets.val), "load_seconds": sets.load_seconds,
                        "crops": len(augmentation) if augmentation else 0},
            "paths": {"out_dir": str(out_dir), "weights": str(weights), "history": str(out_dir / "history.json"),
                      "curves": str(out_dir / "curves.png"),
                      "checkpoints": {s: str(checkpoint_path(out_dir, s)) for s in report_stages},
                      "stage_weights": {s: str(out_dir / f"{s}.npz") for s in report_stages
                                        if (out_dir / f"{s}.npz").is_file()}},
            "config": config.to_dict(),
        }
        write_json(out_dir / "report.json", report)
        return report
