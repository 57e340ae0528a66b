"""Training the CONVRNN (thesis Fig. 2.6) in the thesis' three steps (section 2.3.2, Table 2.2), resumable.

The thesis' steps, in order (each starts from the weights the previous one ended with; the
schedules are ConvRNNTrainConfig's, perception/training/convrnn_config.py):

    "position"    convs + soft-argmax + BiLSTM, with a probe (a linear map R^32 -> R^2 on the
                  LSTM outputs, perception/training/probe.py) trained with them: image ->
                  normalized trash position, MSE loss; learning rate 0.001 halved every 8 epochs
    "fc"          the FC layers alone (ConvRNN.head) on (LSTM outputs of the frozen encoder, s) -> F,
                  MSE loss; learning rate 0.01 -> 0.001 -> 0.0001 switching every 20 epochs. As in the
                  thesis, the encoder's outputs are computed once and kept (here in memory, not a text file)
    "end_to_end"  the whole ConvRNN (the probe removed): image, s -> F, MSE loss, a smaller
                  learning rate: 0.0001 halved every 5 epochs

The staged, resumable loop, the split by motion and the output folder's checks are
perception/training/trainer.py's. The thesis started conv1 from VGG's first layer; we ship no VGG
weights, so conv1 starts from ConvRNN's seeded Xavier initialisation. The thesis' optional robot
inputs are not used (n_robot 0): the control loop gives a policy the clock and the camera frame only.

Files under out_dir, each written under a temporary name and renamed:
    checkpoints/<stage>.pt   model + probe + optimizer + epochs done + RNG state + history, every epoch
    <stage>.npz              the ConvRNN weights at the end of a stage (perception.weights.save_npz)
    weights.npz              the final weights
    weights.probe.npz        the probe (plain arrays): the policy's position readout of the LSTM outputs
    history.json, curves.png per-stage, per-epoch losses and validation metrics; their plot
    report.json              what `train` returns
    training.json            the settings (perception/training/trainer.py's open_training)

Metrics (validation motions): position error of the probe in pixels of a 200x200 frame
(|normalized error| * 100, horizontal and vertical means); forcing MAE per term and accuracy by
the thesis' eq. (3.2), 100 * (1 - MAE_j / mean |F_j| over the training set).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

import torch
from torch import nn

from ..coords import PIXELS_200_PER_UNIT
from ..models import ConvRNN
from ..outputs import atomic_write, write_json
from ..scoring import forcing_accuracy
from ..weights import save_npz
from .checkpoints import checkpoint_path
from .convrnn_config import STAGES, ConvRNNTrainConfig
from .data import FrameDataset, LabelFn, Sets
from .probe import make_probe, probe_path, save_probe
from .trainer import default_log, open_training, torch_threads, train_stages, with_dataset_cover


@torch.no_grad()
def encode_all(model: ConvRNN, data: FrameDataset, batch_size: int = 100,
               device: torch.device | str = "cpu") -> torch.Tensor:
    """The LSTM outputs (N, 32) of every frame of `data`, on the CPU."""
    model.eval()
    parts = [torch.zeros((0, 2 * ConvRNN.HIDDEN))]
    for start in range(0, len(data), batch_size):
        index = torch.arange(start, min(start + batch_size, len(data)))
        parts.append(model.encode(data.batch(index, device)["images"]).cpu())
    return torch.cat(parts)


@torch.no_grad()
def evaluate(model: ConvRNN, probe: nn.Linear, data: FrameDataset, batch_size: int = 100,
             device: torch.device | str = "cpu", encodings: torch.Tensor | None = None) -> dict:
    """Position error of the probe (pixels of a 200x200 frame) and forcing MAE per term on `data`.

    Keys: position_loss and forcing_loss (the MSEs the steps minimise), position_px_u,
    position_px_v, forcing_mae_F1..F3. `encodings` (from encode_all) skips the convolutions.
    """
    if len(data) == 0:
        return {}
    model.to(device)
    probe.to(device)
    enc = (encode_all(model, data, batch_size, device) if encodings is None else encodings).to(device)
    position = probe(enc).cpu()
    forcing = model.head(enc, data.s.to(device)).cpu()
    pos_err = (position - data.position).abs().double().mean(0) * PIXELS_200_PER_UNIT
    f_err = (forcing - data.forcing).abs().double().mean(0)
    return {"position_loss": float(((position - data.position) ** 2).double().mean()),
            "forcing_loss": float(((forcing - data.forcing) ** 2).double().mean()),
            "position_px_u": float(pos_err[0]), "position_px_v": float(pos_err[1]),
            "forcing_mae_F1": float(f_err[0]), "forcing_mae_F2": float(f_err[1]),
            "forcing_mae_F3": float(f_err[2])}


def term_accuracy(metrics: dict, denominators: Sequence[float]) -> list[float]:
    """Eq. (3.2) of the metrics' forcing errors (perception/scoring.py)."""
    return forcing_accuracy([metrics[f"forcing_mae_F{j + 1}"] for j in range(len(denominators))], denominators)


class ConvRNNStages:
    """The ConvRNN's part of the training (perception/training/trainer.py's StagedModel)."""
    name = "ConvRNN"
    stages = STAGES
    titles = {"position": "convs + BiLSTM + probe (MSE on position)", "fc": "FC layers (MSE on F)",
              "end_to_end": "end to end (MSE on F)"}
    tag = "convrnn "

    def __init__(self, model: ConvRNN, probe: nn.Linear, config: ConvRNNTrainConfig, sets: Sets):
        self.model, self.probe, self.config, self.sets = model, probe, config, sets
        self.modules = {"model": model, "probe": probe}
        self._encodings: tuple[torch.Tensor, torch.Tensor] | None = None   # (training, validation) in "fc"

    def parameters(self, stage: str) -> list[nn.Parameter]:
        m = self.model
        modules = {"position": (m.conv1, m.conv2, m.conv3, m.softargmax, m.lstm, self.probe),
                   "fc": (m.fc1, m.fc2, m.out)}.get(stage, (m,))
        return [p for mod in modules for p in mod.parameters() if p.requires_grad]

    def start(self, stage: str, device: torch.device) -> None:
        # the FC step sees the frozen encoder's outputs only: computed once, as the thesis saved them
        batch = max(self.config.batch_size, 100)
        self._encodings = None if stage != "fc" else (encode_all(self.model, self.sets.train, batch, device),
                                                      encode_all(self.model, self.sets.val, batch, device))

    def batches(self, stage: str, epoch: int, device: torch.device) -> Callable[[torch.Tensor], dict]:
        def batch(index: torch.Tensor) -> dict:
            b = self.sets.train.batch(index, device, images=stage != "fc")
            if stage == "fc":
                b["encoding"] = self._encodings[0][index].to(device)
            return b
        return batch

    def loss(self, stage: str, b: dict) -> torch.Tensor:
        if stage == "position":
            return nn.functional.mse_loss(self.probe(self.model.encode(b["images"])), b["position"])
        if stage == "fc":
            return nn.functional.mse_loss(self.model.head(b["encoding"], b["s"]), b["forcing"])
        return nn.functional.mse_loss(self.model(b["images"], b["s"]), b["forcing"])

    def validate(self, stage: str, device: torch.device) -> dict:
        encodings = self._encodings[1] if stage == "fc" else None
        metrics = evaluate(self.model, self.probe, self.sets.val, max(self.config.batch_size, 100), device, encodings)
        row = {"val_loss": metrics.pop("position_loss" if stage == "position" else "forcing_loss")}
        return row | {f"val_{k}": v for k, v in metrics.items() if not k.endswith("_loss")}

    def export(self, path: Path) -> None:
        save_npz(self.model, path, self.config.cover)


def train(data_dir, out_dir, config: ConvRNNTrainConfig | None = None, stages: Sequence[str] = STAGES,
          progress: bool = True, labels: LabelFn | None = None, log: Callable[[str], None] | None = None,
          overwrite: bool = False) -> dict:
    """Train a ConvRNN on the motions in data_dir; files go to out_dir (see the module docstring).

    `stages` picks which of "position", "fc", "end_to_end" run this call; one left out still
    passes on the weights of its checkpoint, if out_dir has one. `overwrite` removes an earlier
    training of other settings or data from out_dir (else it is refused). Returns a report:
    {"model": "ConvRNN", "stages": {stage: {"epochs", "epochs_run", "seconds", "seconds_this_run", "last"}},
     "metrics": validation metrics of the final model, "training_metrics": the same on the training
     frames, "forcing_accuracy": {"training", "validation"} (eq. 3.2), "split", "samples", "paths", "config"}.
    """
    config = config or ConvRNNTrainConfig()
    log = default_log(progress, log)
    out_dir = Path(out_dir)
    motions = open_training(data_dir, out_dir, config, STAGES, stages, "ConvRNN", overwrite,
                            "CONVRNN training stage")
    config = with_dataset_cover(config, motions)
    t_total = time.perf_counter()
    with torch_threads(config.threads):
        sets = Sets.load(motions, config, labels, progress, folder=out_dir)
        log(sets.summary())
        model = ConvRNN(conv3_kernel=config.conv3_kernel, input_size=config.input_size,
                        inverse_temperature=config.inverse_temperature, seed=config.seed)
        probe = make_probe(config.seed)
        report_stages, _ = train_stages(ConvRNNStages(model, probe, config, sets), config, out_dir, stages,
                                        progress, log)
        weights = out_dir / "weights.npz"
        atomic_write(weights, lambda p: save_npz(model, p, config.cover))
        save_probe(probe, probe_path(weights))
        report = _report(model, probe, config, sets, report_stages, out_dir, weights, t_total)
        write_json(out_dir / "report.json", report)
        return report


def _report(model: ConvRNN, probe: nn.Linear, config: ConvRNNTrainConfig, sets: Sets, report_stages: dict,
            out_dir: Path, weights: Path, t_total: float) -> dict:
    """`train`'s report (`t_total` the perf_counter at its start): the final scores on both sets, eq. (3.2)'s accuracies, the files."""
    batch = max(config.batch_size, 100)
    val_metrics = evaluate(model, probe, sets.val, batch, config.device)
    train_metrics = evaluate(model, probe, sets.train, batch, config.device)
    model.cpu()
    probe.cpu()
    for m in (val_metrics, train_metrics):
        m.pop("position_loss", None)
        m.pop("forcing_loss", None)
    denominators = sets.train.forcing.abs().double().mean(0).tolist()
    return {
        "model": "ConvRNN",
        "parameters": {"pytorch": model.parameter_count(), "thesis_style": model.thesis_style_parameter_count()},
        "stages": report_stages,
        "metrics": val_metrics,
        "training_metrics": train_metrics,
        "forcing_accuracy": {"denominators": denominators,
                             "training": term_accuracy(train_metrics, denominators) if train_metrics else None,
                             "validation": term_accuracy(val_metrics, denominators) if val_metrics else None},
        "split": sets.split(),
        "samples": {"train": len(sets.train), "validation": len(sets.val), "load_seconds": sets.load_seconds},
        "seconds_this_run": time.perf_counter() - t_total,
        "paths": {"out_dir": str(out_dir), "weights": str(weights), "probe": str(probe_path(weights)),
                  "history": str(out_dir / "history.json"), "curves": str(out_dir / "curves.png"),
                  "checkpoints": {s: str(checkpoint_path(out_dir, s)) for s in report_stages}},
        "config": config.to_dict(),
    }
