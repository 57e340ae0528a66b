"""The ConvRNN training's settings (perception/training/convrnn.py): Table 2.2's, or a 2-core CPU's."""
from __future__ import annotations

from dataclasses import dataclass

import torch

from ..models import ConvRNN
from ..preprocess import Cover
from ..softargmax import DEFAULT_INVERSE_TEMPERATURE
from .schedules import halved, stepped
from .settings import check_common, check_stage, config_dict, is_int, is_pos, need

STAGES = ("position", "fc", "end_to_end")


def check_convrnn_stage(stage: str) -> str:
    return check_stage(stage, STAGES, "CONVRNN training stage")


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
    frames: str = "disk"                 # the preprocessed frames: "disk", a file read per batch, or "memory"
    load_workers: int = 2                # processes decoding and preprocessing the motions (0: this one)
    inverse_temperature: float = DEFAULT_INVERSE_TEMPERATURE   # soft-argmax start (learned)
    conv3_kernel: int = 3                # 3 matches the thesis' map sizes and parameter count
    cover: Cover | None = None           # base-marker cover (thesis Fig. 2.4), if any

    def __post_init__(self):
        def check(ok: bool, name: str, what: str):
            need(self, ok, name, what)

        check(is_int(self.conv3_kernel) and self.conv3_kernel >= 1, "conv3_kernel", "a positive integer")
        # the VALID convolutions must leave a map of at least 1 pixel
        smallest = max(ConvRNN.smallest_input(self.conv3_kernel), 8)
        check(is_int(self.input_size) and self.input_size >= smallest, "input_size",
              f"an integer >= {smallest} (the VALID convolutions need it)")
        check(is_int(self.batch_size) and self.batch_size >= 1, "batch_size", "a positive integer")
        for name in ("position_epochs", "fc_epochs", "end_to_end_epochs"):
            check(is_int(getattr(self, name)) and getattr(self, name) >= 0, name, "a non-negative integer")
        for name in ("position_halve_every", "fc_lr_every", "end_to_end_halve_every", "frame_stride",
                     "n_validation", "threads"):
            check(is_int(getattr(self, name)) and getattr(self, name) >= 1, name, "a positive integer")
        for name in ("position_lr", "end_to_end_lr", "inverse_temperature"):
            check(is_pos(getattr(self, name)), name, "a positive finite number")
        check_common(self)

    @classmethod
    def thesis(cls, **overrides) -> ConvRNNTrainConfig:
        """Table 2.2: 200x200, batch 100, every frame, 5 validation motions, on a GPU.

        The thesis gives no epoch counts: 24 position epochs halve its rate twice, 60 FC
        epochs run its three rates 20 each, 15 end-to-end epochs halve twice.
        """
        settings = {"input_size": 200, "batch_size": 100, "position_epochs": 24, "fc_epochs": 60,
                    "end_to_end_epochs": 15, "frame_stride": 1, "n_validation": 5,
                    "device": "cuda" if torch.cuda.is_available() else "cpu"}
        settings.update(overrides)
        return cls(**settings)

    def epochs(self, stage: str) -> int:
        return {"position": self.position_epochs, "fc": self.fc_epochs,
                "end_to_end": self.end_to_end_epochs}[check_convrnn_stage(stage)]

    def learning_rate(self, stage: str, epoch: int) -> float:
        """The learning rate of 0-based `epoch` of `stage` (Table 2.2's schedules)."""
        if check_convrnn_stage(stage) == "fc":
            return stepped(self.fc_lrs, self.fc_lr_every, epoch)
        if stage == "position":
            return halved(self.position_lr, self.position_halve_every, epoch)
        return halved(self.end_to_end_lr, self.end_to_end_halve_every, epoch)

    def to_dict(self) -> dict:
        return config_dict(self)

    def _identity(self) -> dict:
        """What a checkpoint must agree on to be resumed (epoch counts, threads, device and where the
        frames are kept may change: none changes the result)."""
        d = self.to_dict()
        for name in ("position_epochs", "fc_epochs", "end_to_end_epochs", "threads", "device", "frames",
                     "load_workers"):
            d.pop(name)
        return d
