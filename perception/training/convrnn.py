"""Training the CONVRNN (thesis Fig. 2.6) in the thesis' three steps (section 2.3.2, Table 2.2), resumable.

The thesis' steps, in order (each starts from the weights the previous one ended with):

    "position"    convs + soft-argmax + BiLSTM, with a probe (a linear map R^32 -> R^2 on the
                  LSTM outputs) trained with them: image -> normalized trash position,
                  MSE loss; learning rate 0.001 halved every 8 epochs
    "fc"          the FC layers alone on (LSTM outputs of the frozen encoder, s) -> F, MSE loss;
                  learning rate 0.01 -> 0.001 -> 0.0001 switching every 20 epochs. As in the thesis,
                  the encoder's outputs are computed once and kept (here in memory, not a text file)
    "end_to_end"  the whole ConvRNN (the probe removed): image, s -> F, MSE loss, a smaller
                  learning rate: 0.0001 halved every 5 epochs

Adam (0.9, 0.999, 1e-8), the training set shuffled every epoch from the seed. The split is by
motion, with perception.training.validation_split (the range of forcing-term shapes covered).
The thesis started conv1 from VGG's first layer; we ship no VGG weights, so conv1 starts from
ConvRNN's seeded Xavier initialisation. The thesis' optional robot inputs are not used (n_robot 0):
the control loop gives a policy the clock and the camera frame only.

Files under out_dir, each written under a temporary name and renamed:
    checkpoints/<stage>.pt   model + probe + optimizer + epochs done + RNG state + history, every epoch
    <stage>.npz              the ConvRNN weights at the end of a stage (perception.weights.save_npz)
    weights.npz              the final weights
    weights.probe.npz        the probe (plain arrays): the policy's position readout of the LSTM outputs
    history.json, curves.png per-stage, per-epoch losses and validation metrics; their plot
    report.json              what `train` returns
    training.json            the settings, as perception.training writes them
Calling `train` again with the same out_dir and settings skips finished steps and resumes a partial
one at its next epoch; more epochs for a finished step continue it and restart the later ones.
Other settings or other data are refused before any work, unless `overwrite`.

Metrics (validation motions): position error of the probe in pixels of a 200x200 frame
(|normalized error| * 100, horizontal and vertical means); forcing MAE per term and accuracy by
the thesis' eq. (3.2), 100 * (1 - MAE_j / mean |F_j| over the training set).
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .coords import PIXELS_200_PER_UNIT
from .dataset import read_dataset
from .models import ConvRNN
from .preprocess import Cover
from .softargmax import DEFAULT_INVERSE_TEMPERATURE
from .outputs import prepare_folder
from .training import (MANIFEST, OUTPUTS, FrameDataset, LabelFn, _atomic_write, _write_json, data_identity,
                       resume_stage, validation_split)
from .weights import save_npz

STAGES = ("position", "fc", "end_to_end")
CHECKPOINTS = "checkpoints"


@dataclass(frozen=True)
class ConvRNNTrainConfig:
    """Settings; the defaults train in minutes on a 2-core CPU, `thesis()` is Table 2.2 at 200x200."""
    input_size: int = 64                 # network input S x S (thesis: 200)
    batch_size: int = 32                 # thesis: 100
    position_epochs: int = 6
    fc_epochs: int = 100                 # cheap: the encoder's outputs are computed once
    end_to_end_epochs: int = 3
    position_lr: float = 0.001           # halved every position_halve_every epochs
    position_halve_every: int = 8
    fc_lrs: tuple[float, ...] = (0.01, 0.001, 0.0001)   # switched every fc_lr_every epochs
    fc_lr_every: int = 20
    end_to_end_lr: float = 0.0001        # halved every end_to_end_halve_every epochs
    end_to_end_halve_every: int = 5
    frame_stride: int = 3                # every k-th frame of each motion
    n_validation: int = 3                # validation motions (thesis: 5 of 50)
    seed: int = 1                        # thesis: numpy / TensorFlow seed 1
    threads: int = 2                     # torch.set_num_threads during training
    device: str = "cpu"
    inverse_temperature: float = DEFAULT_INVERSE_TEMPERATURE   # soft-argmax start (learned)
    conv3_kernel: int = 3                # 3 matches the thesis' map sizes and parameter count
    cover: Cover | None = None           # base-marker cover (thesis Fig. 2.4), if any

    def __post_init__(self):
        def need(ok: bool, name: str, what: str):
            if not ok:
                raise ValueError(f"ConvRNNTrainConfig.{name} must be {what}, got {getattr(self, name)!r}")

        def is_int(v) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        def is_pos(v) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0

        # conv1 (3, VALID), conv2 (5, stride 2) and conv3 must leave a map of at least 1 pixel
        smallest = 2 * (self.conv3_kernel - 1) + 5 + 2 if is_int(self.conv3_kernel) else 0
        need(is_int(self.conv3_kernel) and self.conv3_kernel >= 1, "conv3_kernel", "a positive integer")
        need(is_int(self.input_size) and self.input_size >= max(smallest, 8), "input_size",
             f"an integer >= {max(smallest, 8)} (the VALID convolutions need it)")
        need(is_int(self.batch_size) and self.batch_size >= 1, "batch_size", "a positive integer")
        for name in ("position_epochs", "fc_epochs", "end_to_end_epochs"):
            need(is_int(getattr(self, name)) and getattr(self, name) >= 0, name, "a non-negative integer")
        if isinstance(self.fc_lrs, list):
            object.__setattr__(self, "fc_lrs", tuple(self.fc_lrs))
        need(isinstance(self.fc_lrs, tuple) and len(self.fc_lrs) > 0 and all(is_pos(v) for v in self.fc_lrs),
             "fc_lrs", "a non-empty sequence of positive learning rates")
        for name in ("position_halve_every", "fc_lr_every", "end_to_end_halve_every", "frame_stride",
                     "n_validation", "threads"):
            need(is_int(getattr(self, name)) and getattr(self, name) >= 1, name, "a positive integer")
        for name in ("position_lr", "end_to_end_lr", "inverse_temperature"):
            need(is_pos(getattr(self, name)), name, "a positive finite number")
        need(is_int(self.seed) and self.seed >= 0, "seed", "a non-negative integer")
        need(self.cover is None or isinstance(self.cover, Cover), "cover", "None or a perception.preprocess.Cover")
        try:
            torch.device(self.device)
        except (RuntimeError, TypeError):
            need(False, "device", "a torch device name such as 'cpu' or 'cuda'")

    @classmethod
    def thesis(cls, **overrides) -> ConvRNNTrainConfig:
        """Table 2.2: 200x200, batch 100, every frame, 5 validation motions, on a GPU.

        The thesis gives no epoch counts: 24 position epochs halve its rate three times, 60 FC
        epochs run its three rates 20 each, 15 end-to-end epochs halve twice.
        """
        settings = {"input_size": 200, "batch_size": 100, "position_epochs": 24, "fc_epochs": 60,
                    "end_to_end_epochs": 15, "frame_stride": 1, "n_validation": 5,
                    "device": "cuda" if torch.cuda.is_available() else "cpu"}
        settings.update(overrides)
        return cls(**settings)

    def epochs(self, stage: str) -> int:
        return {"position": self.position_epochs, "fc": self.fc_epochs,
                "end_to_end": self.end_to_end_epochs}[_stage(stage)]

    def learning_rate(self, stage: str, epoch: int) -> float:
        """The learning rate of 0-based `epoch` of `stage` (Table 2.2's schedules)."""
        if _stage(stage) == "fc":
            return float(self.fc_lrs[min(epoch // self.fc_lr_every, len(self.fc_lrs) - 1)])
        if stage == "position":
            return float(self.position_lr * 0.5 ** (epoch // self.position_halve_every))
        return float(self.end_to_end_lr * 0.5 ** (epoch // self.end_to_end_halve_every))

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["fc_lrs"] = list(self.fc_lrs)
        if self.cover is not None:
            d["cover"]["colour"] = list(self.cover.colour)
        return d

    def _identity(self) -> dict:
        """What a checkpoint must agree on to be resumed (epoch counts, threads and device may change)."""
        d = self.to_dict()
        for name in ("position_epochs", "fc_epochs", "end_to_end_epochs", "threads", "device"):
            d.pop(name)
        return d


def _stage(stage: str) -> str:
    if stage not in STAGES:
        raise ValueError(f"unknown CONVRNN training stage {stage!r}; known: {STAGES}")
    return stage


def head(model: ConvRNN, encoding: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
    """The FC layers alone: F = out(tanh(fc2(tanh(fc1([encoding, s]))))), as in ConvRNN.forward (n_robot 0)."""
    x = torch.cat([encoding, s.reshape(-1, 1).to(encoding.dtype)], dim=1)
    return model.out(torch.tanh(model.fc2(torch.tanh(model.fc1(x)))))


def probe_path(weights) -> Path:
    """Where the probe of a weights file lies: beside it, `<name>.probe.npz`."""
    weights = Path(weights)
    return weights.with_name(weights.name.removesuffix(".npz") + ".probe.npz")


def save_probe(probe: nn.Linear, path) -> None:
    """The probe's weight (2, 32) and bias (2,) as plain arrays (.npz, no pickle), written atomically."""
    arrays = {"weight": probe.weight.detach().cpu().double().numpy(), "bias": probe.bias.detach().cpu().double().numpy()}

    def write(p: Path):
        with open(p, "wb") as f:
            np.savez(f, **arrays)
    _atomic_write(Path(path), write)


def load_probe(path) -> tuple[np.ndarray, np.ndarray]:
    """(weight (2, 32), bias (2,)) from save_probe's file; nu, nv = weight @ encoding + bias."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"probe file not found: {path} (lwr train --model convrnn writes it beside the weights)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            weight, bias = archive["weight"].astype(float), archive["bias"].astype(float)
    except (OSError, EOFError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable probe file ({type(exc).__name__}: {exc})") from exc
    if weight.shape != (2, 2 * ConvRNN.HIDDEN) or bias.shape != (2,):
        raise ValueError(f"{path}: probe weight {weight.shape} and bias {bias.shape}, "
                         f"expected (2, {2 * ConvRNN.HIDDEN}) and (2,)")
    return weight, bias


def make_probe(seed: int) -> nn.Linear:
    """The position step's extra layer, R^32 -> R^2 (LSTM outputs -> normalized position), seeded."""
    probe = nn.Linear(2 * ConvRNN.HIDDEN, 2)
    g = torch.Generator().manual_seed(seed + 7919)
    with torch.no_grad():
        nn.init.xavier_uniform_(probe.weight, generator=g)
        probe.bias.zero_()
    return probe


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
    forcing = head(model, enc, data.s.to(device)).cpu()
    pos_err = (position - data.position).abs().double().mean(0) * PIXELS_200_PER_UNIT
    f_err = (forcing - data.forcing).abs().double().mean(0)
    return {"position_loss": float(((position - data.position) ** 2).double().mean()),
            "forcing_loss": float(((forcing - data.forcing) ** 2).double().mean()),
            "position_px_u": float(pos_err[0]), "position_px_v": float(pos_err[1]),
            "forcing_mae_F1": float(f_err[0]), "forcing_mae_F2": float(f_err[1]),
            "forcing_mae_F3": float(f_err[2])}


def forcing_accuracy(metrics: dict, denominators: Sequence[float]) -> list[float]:
    """Eq. (3.2) per term: 100 * (1 - MAE_j / D_j), D_j the mean |F_j| of the training set."""
    return [100.0 * (1.0 - metrics[f"forcing_mae_F{j + 1}"] / d) for j, d in enumerate(denominators)]


def _stage_parameters(model: ConvRNN, probe: nn.Linear, stage: str) -> list[nn.Parameter]:
    if stage == "position":
        modules = (model.conv1, model.conv2, model.conv3, model.softargmax, model.lstm, probe)
    elif stage == "fc":
        modules = (model.fc1, model.fc2, model.out)
    else:
        modules = (model,)
    return [p for m in modules for p in m.parameters() if p.requires_grad]


def _batch_loss(model: ConvRNN, probe: nn.Linear, stage: str, b: dict) -> torch.Tensor:
    if stage == "position":
        return nn.functional.mse_loss(probe(model.encode(b["images"])), b["position"])
    if stage == "fc":
        return nn.functional.mse_loss(head(model, b["encoding"], b["s"]), b["forcing"])
    return nn.functional.mse_loss(model(b["images"], b["s"]), b["forcing"])


def plot_curves(history: dict, path: Path) -> None:
    """Training and validation loss per step, one panel each, log scale; written atomically."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    titles = {"position": "convs + BiLSTM + probe (MSE on position)", "fc": "FC layers (MSE on F)",
              "end_to_end": "end to end (MSE on F)"}
    stages = [s for s in STAGES if history.get(s)]
    fig, axes = plt.subplots(1, max(len(stages), 1), figsize=(4.5 * max(len(stages), 1), 3.5), squeeze=False)
    for ax, stage in zip(axes[0], stages):
        rows = history[stage]
        epochs = [r["epoch"] for r in rows]
        ax.plot(epochs, [r["train_loss"] for r in rows], "o-", label="training")
        ax.plot(epochs, [r["val_loss"] for r in rows], "s-", label="validation")
        ax.set_title(titles[stage], fontsize=9)
        ax.set_xlabel("epoch")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("loss")
        if all(v > 0 for r in rows for v in (r["train_loss"], r["val_loss"])):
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


@dataclass
class _Sets:
    train: FrameDataset
    val: FrameDataset


def _run_stage(stage: str, model: ConvRNN, probe: nn.Linear, config: ConvRNNTrainConfig, sets: _Sets,
               ckpt_path: Path, parent: dict, history_all: dict, out_dir: Path, progress: bool,
               log: Callable[[str], None]) -> dict:
    """Train (or resume) one step; returns {"epochs_run", "seconds_this_run"}; model and probe end trained."""
    device = torch.device(config.device)
    target = config.epochs(stage)
    # on the device before the optimizer loads its state: Adam puts its moments where the parameters are
    model.to(device)
    probe.to(device)
    params = _stage_parameters(model, probe, stage)
    optimizer = torch.optim.Adam(params, lr=config.learning_rate(stage, 0), betas=(0.9, 0.999), eps=1e-8)
    generator = torch.Generator()
    history, done = resume_stage(ckpt_path, config._identity(), parent, {"model": model, "probe": probe},
                                 optimizer, generator, config.seed * 1000 + STAGES.index(stage), stage, log)
    history_all[stage] = history
    if done >= target:
        model.cpu()
        probe.cpu()
        return {"epochs_run": 0, "seconds_this_run": 0.0}
    t_stage = time.perf_counter()
    # the FC step sees the frozen encoder's outputs only: computed once, as the thesis saved them
    enc_train = enc_val = None
    if stage == "fc":
        enc_train = encode_all(model, sets.train, max(config.batch_size, 100), device)
        enc_val = encode_all(model, sets.val, max(config.batch_size, 100), device)
    for p in list(model.parameters()) + list(probe.parameters()):
        p.requires_grad_(False)
    for p in params:
        p.requires_grad_(True)
    n = len(sets.train)
    epochs_run = 0
    try:
        for epoch in range(done, target):
            t0 = time.perf_counter()
            lr = config.learning_rate(stage, epoch)
            for group in optimizer.param_groups:
                group["lr"] = lr
            model.train()
            order = torch.randperm(n, generator=generator)
            starts = range(0, n, config.batch_size)
            bar = None
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(starts), desc=f"{stage} {epoch + 1}/{target}", unit="batch", leave=False)
            loss_sum = 0.0
            for start in starts:
                index = order[start:start + config.batch_size]
                b = sets.train.batch(index, device, images=stage != "fc")
                if stage == "fc":
                    b["encoding"] = enc_train[index].to(device)
                optimizer.zero_grad(set_to_none=True)
                loss = _batch_loss(model, probe, stage, b)
                loss.backward()
                optimizer.step()
                loss_sum += float(loss.detach()) * len(index)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(loss=f"{float(loss.detach()):.4g}")
            if bar is not None:
                bar.close()
            row = {"epoch": epoch + 1, "lr": lr, "train_loss": loss_sum / max(n, 1)}
            metrics = evaluate(model, probe, sets.val, max(config.batch_size, 100), device, enc_val)
            row["val_loss"] = metrics.pop("position_loss" if stage == "position" else "forcing_loss")
            row.update({f"val_{k}": v for k, v in metrics.items() if not k.endswith("_loss")})
            row["seconds"] = time.perf_counter() - t0
            history.append(row)
            epochs_run += 1
            _atomic_write(ckpt_path, lambda p: torch.save({
                "stage": stage, "epoch": epoch + 1,
                "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
                "probe": {k: v.detach().cpu() for k, v in probe.state_dict().items()},
                "optimizer": optimizer.state_dict(), "generator": generator.get_state(),
                "torch_rng": torch.get_rng_state(), "history": history, "parent": parent,
                "config": config._identity()}, p))
            _write_json(out_dir / "history.json", history_all)
            log(f"convrnn {stage} epoch {epoch + 1}/{target}: " + ", ".join(
                f"{k} {v:.4g}" for k, v in row.items() if k != "epoch"))
    finally:
        for p in list(model.parameters()) + list(probe.parameters()):
            p.requires_grad_(True)
        model.cpu()
        probe.cpu()
    return {"epochs_run": epochs_run, "seconds_this_run": time.perf_counter() - t_stage}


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
    for stage in stages:
        _stage(stage)
    if log is None:
        log = (lambda msg: None) if not progress else (lambda msg: print(msg, flush=True))
    out_dir = Path(out_dir)
    motions = read_dataset(data_dir)
    if config.n_validation >= len(motions):
        raise ValueError(f"{data_dir}: {len(motions)} motions, too few for n_validation={config.n_validation}")
    prepare_folder(out_dir, OUTPUTS, overwrite, "training", MANIFEST,
                   {"model": "ConvRNN", "config": config._identity(), "data": data_identity(motions)})
    (out_dir / CHECKPOINTS).mkdir(exist_ok=True)
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    t_total = time.perf_counter()
    try:
        val_index = validation_split([m.forcing for m in motions], config.n_validation)
        train_motions = [m for i, m in enumerate(motions) if i not in val_index]
        val_motions = [motions[i] for i in val_index]
        t_load = time.perf_counter()
        sets = _Sets(*(FrameDataset(ms, config.input_size, config.frame_stride, config.cover, labels, progress)
                       for ms in (train_motions, val_motions)))
        load_seconds = time.perf_counter() - t_load
        log(f"{len(sets.train)} training frames from {len(train_motions)} motions, {len(sets.val)} validation "
            f"frames from {len(val_motions)} ({', '.join(m.name for m in val_motions)}); loaded in {load_seconds:.1f} s")

        model = ConvRNN(conv3_kernel=config.conv3_kernel, input_size=config.input_size,
                        inverse_temperature=config.inverse_temperature, seed=config.seed)
        probe = make_probe(config.seed)
        history_all: dict = {}
        report_stages = {}
        parent: dict = {"chain": []}    # the epochs of every earlier step this one starts from
        for stage in STAGES:
            ckpt_path = out_dir / CHECKPOINTS / f"{stage}.pt"
            if stage in stages:
                run = _run_stage(stage, model, probe, config, sets, ckpt_path, parent, history_all, out_dir,
                                 progress, log)
                if run["epochs_run"]:
                    _atomic_write(out_dir / f"{stage}.npz", lambda p: save_npz(model, p))
            elif ckpt_path.is_file():   # not trained now: pass its weights on
                ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=True)
                model.load_state_dict(ckpt["model"])
                probe.load_state_dict(ckpt["probe"])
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
        _atomic_write(weights, lambda p: save_npz(model, p))
        save_probe(probe, probe_path(weights))
        batch = max(config.batch_size, 100)
        val_metrics = evaluate(model, probe, sets.val, batch, config.device)
        train_metrics = evaluate(model, probe, sets.train, batch, config.device)
        model.cpu()
        probe.cpu()
        for m in (val_metrics, train_metrics):
            m.pop("position_loss", None)
            m.pop("forcing_loss", None)
        denominators = sets.train.forcing.abs().double().mean(0).tolist()
        report = {
            "model": "ConvRNN",
            "parameters": {"pytorch": model.parameter_count(), "thesis_style": model.thesis_style_parameter_count()},
            "stages": report_stages,
            "metrics": val_metrics,
            "training_metrics": train_metrics,
            "forcing_accuracy": {"denominators": denominators,
                                 "training": forcing_accuracy(train_metrics, denominators) if train_metrics else None,
                                 "validation": forcing_accuracy(val_metrics, denominators) if val_metrics else None},
            "split": {"train": [m.name for m in train_motions], "validation": [m.name for m in val_motions]},
            "samples": {"train": len(sets.train), "validation": len(sets.val), "load_seconds": load_seconds},
            "seconds_this_run": time.perf_counter() - t_total,
            "paths": {"out_dir": str(out_dir), "weights": str(weights), "probe": str(probe_path(weights)), "history": str(out_dir / "history.json"),
                      "curves": str(out_dir / "curves.png"),
                      "checkpoints": {s: str(out_dir / CHECKPOINTS / f"{s}.pt") for s in report_stages}},
            "config": config.to_dict(),
        }
        _write_json(out_dir / "report.json", report)
        return report
    finally:
        torch.set_num_threads(previous_threads)
