"""The staged, resumable trainer that both networks' trainings use (perception/training/cnn.py,
perception/training/convrnn.py); what differs per network is a `StagedModel`.

Each stage trains some of the parameters (Adam 0.9, 0.999, 1e-8) with the config's learning-rate
schedule, the training set shuffled every epoch from the seed, and starts from the weights the
previous stage ended with. After every epoch its checkpoint (perception/training/checkpoints.py)
and history.json are written, so calling again with the same folder and settings skips finished
stages and resumes a partial one at its next epoch; more epochs for a finished stage continue it
and restart the later ones, whose starting weights have changed. A stage left out of `stages`
passes on the weights of its checkpoint, if there is one that started where this call's earlier
stages ended.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Protocol

import torch
from torch import nn

from ..dataset import Motion, read_dataset
from ..outputs import atomic_write, prepare_folder, write_json
from .checkpoints import CHECKPOINTS, checkpoint_path, pass_on, resume_stage, save_checkpoint
from .curves import plot_curves
from .data import Sets, check_backgrounds, data_identity
from .settings import check_stage

MANIFEST = "training.json"
# everything a training writes into its folder (both models'), the partial files of a write cut
# short included (outputs.atomic_write's names)
OUTPUTS = (MANIFEST, CHECKPOINTS, "*.npz", "history.json", "curves.png", "report.json", ".*.partial.*")
Log = Callable[[str], None]


class StagedModel(Protocol):
    """One network's part of a training: its stages and what each trains, computes and reports."""
    name: str                          # the network's class name, recorded in training.json
    stages: tuple[str, ...]            # in training order
    titles: dict[str, str]             # stage -> its panel's title in curves.png
    tag: str                           # what starts its log lines
    sets: Sets
    modules: dict[str, nn.Module]      # what a checkpoint holds, by key

    def parameters(self, stage: str) -> list[nn.Parameter]:
        """The parameters `stage` trains (the others are frozen during it)."""

    def start(self, stage: str, device: torch.device) -> None:
        """Before the first epoch `stage` runs in this call (e.g. features it keeps)."""

    def batches(self, stage: str, epoch: int, device: torch.device) -> Callable[[torch.Tensor], dict]:
        """The function training-set indices -> the batch `loss` takes, for this epoch."""

    def loss(self, stage: str, batch: dict) -> torch.Tensor:
        """The batch's mean loss of `stage`."""

    def validate(self, stage: str, device: torch.device) -> dict:
        """The epoch's validation entries of the history: val_loss and val_<metric>, or {}."""

    def export(self, path: Path) -> None:
        """Write the network's weights to `path` (perception/weights.py's save_npz)."""


def default_log(progress: bool, log: Log | None) -> Log:
    if log is not None:
        return log
    return (lambda msg: None) if not progress else (lambda msg: print(msg, flush=True))


def open_training(data_dir, out_dir: Path, config, all_stages: tuple[str, ...], stages: Sequence[str],
                  model_name: str, overwrite: bool, what: str = "training stage",
                  inputs: dict | None = None, backgrounds: bool = False) -> list[Motion]:
    """Check `stages`, read the motions and make out_dir ready (perception/outputs.py: other settings
    or data refused unless `overwrite`) before any work; the motions. `inputs`: the identities of
    further inputs (e.g. {"gallery": ...}), recorded and checked like the data's; `backgrounds`:
    every motion must have its background frames."""
    for stage in stages:
        check_stage(stage, all_stages, what)
    motions = read_dataset(data_dir)
    if config.n_validation >= len(motions):
        raise ValueError(f"{data_dir}: {len(motions)} motions, too few for n_validation={config.n_validation}")
    if backgrounds:
        check_backgrounds(motions)
    prepare_folder(out_dir, OUTPUTS, overwrite, "training", MANIFEST,
                   {"model": model_name, "config": config._identity(), "data": data_identity(motions), **(inputs or {})})
    (out_dir / CHECKPOINTS).mkdir(exist_ok=True)
    return motions


def with_dataset_cover(config, motions: Sequence[Motion]):
    """The config with the cover its motions' frames carry (motion.json "cover"), where it names none:
    the network learns on frames with the base marker hidden, and its weights record the rectangle."""
    if config.cover is not None:
        return config
    covers = {m.name: m.cover for m in motions}
    distinct = set(covers.values())
    if len(distinct) > 1:
        names = ", ".join(f"{name}: {cover}" for name, cover in covers.items())
        raise ValueError(f"the motions' covers differ (one network hides one rectangle): {names}")
    return dataclasses.replace(config, cover=distinct.pop()) if distinct else config


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """torch.set_num_threads(n) for the block, restored after."""
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def train_stages(model: StagedModel, config, out_dir: Path, stages: Sequence[str], progress: bool,
                 log: Log) -> tuple[dict, dict]:
    """Run (or pass on) every stage in order; writes <stage>.npz after a stage that ran, history.json
    and curves.png. Returns (the report's stages, the history), the model's modules trained, on the CPU."""
    history: dict = {}
    report = {}
    parent: dict = {"chain": []}    # the epochs of every earlier stage this one starts from
    for stage in model.stages:
        ckpt_path = checkpoint_path(out_dir, stage)
        if stage in stages:
            run = run_stage(model, stage, config, ckpt_path, parent, history, out_dir, progress, log)
            weights = out_dir / f"{stage}.npz"
            # or a run was cut off between the stage's last checkpoint and its weights
            if run["epochs_run"] or (history[stage] and not weights.is_file()):
                atomic_write(weights, model.export)
        elif ckpt_path.is_file():
            rows = pass_on(ckpt_path, model.modules, config._identity(), parent)
            if rows is None:   # and so are the later stages' checkpoints, which started from this one
                log(f"{model.tag}{stage}: its checkpoint starts from other weights than this run's earlier stages; "
                    f"not passed on (train it again with its stage in --stages)")
                (out_dir / f"{stage}.npz").unlink(missing_ok=True)   # an earlier run's, of those other weights
                continue
            history[stage] = rows
            run = {"epochs_run": 0, "seconds_this_run": 0.0}
        else:
            continue
        rows = history.get(stage, [])
        report[stage] = {"epochs": len(rows), "epochs_run": run["epochs_run"],
                         "seconds": float(sum(r["seconds"] for r in rows)),
                         "seconds_this_run": run["seconds_this_run"], "last": rows[-1] if rows else None}
        parent = {"chain": parent["chain"] + [[stage, len(rows)]]}
    write_json(out_dir / "history.json", history)
    plot_curves(history, out_dir / "curves.png", model.titles)
    return report, history


def run_stage(model: StagedModel, stage: str, config, ckpt_path: Path, parent: dict, history_all: dict,
              out_dir: Path, progress: bool, log: Log) -> dict:
    """Train (or resume) one stage; returns {"epochs_run", "seconds_this_run"}; the modules end trained."""
    device = torch.device(config.device)
    target = config.epochs(stage)
    # on the device before the optimizer loads its state: Adam puts its moments where the parameters are
    for module in model.modules.values():
        module.to(device)
    params = model.parameters(stage)
    optimizer = torch.optim.Adam(params, lr=config.learning_rate(stage, 0), betas=(0.9, 0.999), eps=1e-8)
    generator = torch.Generator()
    identity = config._identity()
    history, done = resume_stage(ckpt_path, identity, parent, model.modules, optimizer, generator,
                                 config.seed * 1000 + model.stages.index(stage), stage, log)
    history_all[stage] = history
    t_stage = time.perf_counter()
    epochs_run = 0
    try:
        if done < target:
            model.start(stage, device)
            _train_only(model, params)
        for epoch in range(done, target):
            row = _epoch(model, stage, epoch, target, config, optimizer, generator, device, progress)
            history.append(row)
            epochs_run += 1
            save_checkpoint(ckpt_path, stage, epoch + 1, model.modules, optimizer, generator, history, parent,
                            identity)
            write_json(out_dir / "history.json", history_all)
            log(f"{model.tag}{stage} epoch {epoch + 1}/{target}: " + ", ".join(
                f"{k} {v:.4g}" for k, v in row.items() if k != "epoch"))
    finally:
        for module in model.modules.values():
            module.requires_grad_(True)
            module.cpu()
    return {"epochs_run": epochs_run, "seconds_this_run": time.perf_counter() - t_stage if epochs_run else 0.0}


def _train_only(model: StagedModel, params: list[nn.Parameter]) -> None:
    for module in model.modules.values():
        module.requires_grad_(False)
    for p in params:
        p.requires_grad_(True)


def _epoch(model: StagedModel, stage: str, epoch: int, target: int, config, optimizer, generator: torch.Generator,
           device: torch.device, progress: bool) -> dict:
    """One epoch of `stage` over the shuffled training set, then validation; its history row."""
    t0 = time.perf_counter()
    lr = config.learning_rate(stage, epoch)
    for group in optimizer.param_groups:
        group["lr"] = lr
    for module in model.modules.values():
        module.train()
    n = len(model.sets.train)
    order = torch.randperm(n, generator=generator)
    batch = model.batches(stage, epoch, device)
    starts = range(0, n, config.batch_size)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(starts), desc=f"{stage} {epoch + 1}/{target}", unit="batch", leave=False)
    loss_sum = 0.0
    for start in starts:
        index = order[start:start + config.batch_size]
        b = batch(index)
        optimizer.zero_grad(set_to_none=True)
        loss = model.loss(stage, b)
        loss.backward()
        optimizer.step()
        loss_sum += float(loss.detach()) * len(index)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(loss.detach()):.4g}")
    if bar is not None:
        bar.close()
    row = {"epoch": epoch + 1, "lr": lr, "train_loss": loss_sum / max(n, 1)}
    row.update(model.validate(stage, device))
    row["seconds"] = time.perf_counter() - t0
    return row

