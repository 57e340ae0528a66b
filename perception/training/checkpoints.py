"""A training step's checkpoint: the modules, the optimizer, the epochs done, the RNG states and the
history, written every epoch; what resumes it, and what passes its weights on when it is not run."""
from __future__ import annotations

import pickle
from collections.abc import Callable
from pathlib import Path

import torch
from torch import nn

from ..outputs import atomic_write, differences

CHECKPOINTS = "checkpoints"


def checkpoint_path(out_dir: Path, stage: str) -> Path:
    return out_dir / CHECKPOINTS / f"{stage}.pt"


def read_checkpoint(ckpt_path: Path) -> dict:
    """A checkpoint file's contents; a ValueError naming the file when it is not one (cut short, or
    something else under its name)."""
    try:
        ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, OSError, ValueError, pickle.UnpicklingError) as exc:
        raise ValueError(f"{ckpt_path}: not a readable checkpoint ({type(exc).__name__}); remove it to "
                         "start this stage afresh") from None
    if not isinstance(ckpt, dict) or not {"config", "parent", "history", "epoch"} <= set(ckpt):
        raise ValueError(f"{ckpt_path}: not a checkpoint of this training; remove it to start this stage afresh")
    return ckpt


def same_start(a, b) -> bool:
    """Whether two stages' `parent` records start them from the same weights: the epochs of every
    earlier stage, less those that ran none (they changed nothing)."""
    if a is None or b is None:
        return a == b
    return [s for s in a["chain"] if s[1]] == [s for s in b["chain"] if s[1]]


def resume_stage(ckpt_path: Path, identity: dict, parent, modules: dict[str, nn.Module], optimizer,
                 generator: torch.Generator, seed: int, stage: str,
                 log: Callable[[str], None]) -> tuple[list[dict], int]:
    """Load a stage's checkpoint into `modules` (by checkpoint key), the optimizer and the RNGs, and
    return its (history, epochs done); a fresh stage is seeded instead. A checkpoint of other
    settings is an error; one whose earlier stage has changed since (`parent`) restarts the stage."""
    generator.manual_seed(seed)
    if ckpt_path.is_file():
        ckpt = read_checkpoint(ckpt_path)
        if ckpt["config"] != identity:
            changed = differences(ckpt["config"], identity)
            raise ValueError(f"{ckpt_path}: written with other settings ({'; '.join(changed[:3])}"
                             f"{' and more' if len(changed) > 3 else ''}); use another output or remove it")
        if same_start(ckpt["parent"], parent):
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


def save_checkpoint(ckpt_path: Path, stage: str, epoch: int, modules: dict[str, nn.Module], optimizer,
                    generator: torch.Generator, history: list[dict], parent: dict, identity: dict) -> None:
    """The state after `epoch` epochs of `stage` (modules on the CPU), written atomically."""
    state = {"stage": stage, "epoch": epoch,
             **{key: {k: v.detach().cpu() for k, v in module.state_dict().items()} for key, module in modules.items()},
             "optimizer": optimizer.state_dict(), "generator": generator.get_state(),
             "torch_rng": torch.get_rng_state(), "history": history, "parent": parent, "config": identity}
    atomic_write(ckpt_path, lambda p: torch.save(state, p))


def pass_on(ckpt_path: Path, modules: dict[str, nn.Module], identity: dict, parent) -> list[dict] | None:
    """Load a finished checkpoint's weights into `modules` (a stage not run this call); its history.
    None, loading nothing, for a checkpoint of other settings or one that started from other weights
    of an earlier stage than this call's (`parent`): it would undo what that stage just learnt."""
    ckpt = read_checkpoint(ckpt_path)
    if ckpt["config"] != identity or not same_start(ckpt["parent"], parent):
        return None
    for key, module in modules.items():
        module.load_state_dict(ckpt[key])
    return ckpt["history"]
