"""The CNN training's settings (perception/training/cnn.py): Table 2.3's, or ones that fit a 2-core CPU."""
from __future__ import annotations

from dataclasses import dataclass

import torch

from ..augment import AUGMENTATIONS
from ..models import ThesisCNN
from ..preprocess import Cover
from .schedules import halved, stepped
from .settings import check_common, check_stage, config_dict, is_int, is_pos, need

STAGES = ("fc", "conv", "end_to_end")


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
    frames: str = "disk"                 # the preprocessed frames: "disk", a file read per batch, or "memory"
    load_workers: int = 2                # processes decoding and preprocessing the motions (0: this one)
    inverse_temperature: float = 1.0     # ThesisCNN's start (pairs with conv3_init="thesis")
    conv3_init: str = "thesis"
    cover: Cover | None = None           # base-marker cover (thesis Fig. 2.4), if any
    augment: str = "none"                # "none", "paste" or "gallery" (see cnn.py's docstring)
    gallery: str | None = None           # "gallery": the gallery folder (perception/gallery.py)
    # "gallery" on frames without a background: the marker is inpainted over this radius around its
    # label, pixels of a 200x200 frame (the marker cube reaches 6.6 px from its centre's projection)
    marker_radius_px: float = 9.0
    # "gallery": each pasted crop's colours times a gain in [1 - j, 1 + j] and per channel [1 - j/3,
    # 1 + j/3] (the gallery's lights are not the scene's)
    gallery_gain_jitter: float = 0.15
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
        def check(ok: bool, name: str, what: str):
            need(self, ok, name, what)

        check(is_int(self.input_size) and self.input_size >= 8, "input_size", "an integer >= 8")
        check(is_int(self.batch_size) and self.batch_size >= 1, "batch_size", "a positive integer")
        for name in ("fc_epochs", "conv_epochs", "end_to_end_epochs"):
            check(is_int(getattr(self, name)) and getattr(self, name) >= 0, name, "a non-negative integer")
        for name in ("fc_lr_every", "conv_halve_every", "end_to_end_halve_every", "frame_stride",
                     "n_validation", "threads"):
            check(is_int(getattr(self, name)) and getattr(self, name) >= 1, name, "a positive integer")
        for name in ("conv_lr", "conv_lr_min", "end_to_end_lr", "end_to_end_lr_min", "inverse_temperature"):
            check(is_pos(getattr(self, name)), name, "a positive finite number")
        check(self.conv_lr_min <= self.conv_lr, "conv_lr_min", f"<= conv_lr ({self.conv_lr})")
        check(self.end_to_end_lr_min <= self.end_to_end_lr, "end_to_end_lr_min",
              f"<= end_to_end_lr ({self.end_to_end_lr})")
        check(self.conv3_init in ThesisCNN.CONV3_INITS, "conv3_init", f"one of {ThesisCNN.CONV3_INITS}")
        check(self.augment in AUGMENTATIONS, "augment", f"one of {AUGMENTATIONS}")
        check((self.gallery is not None) == (self.augment == "gallery"), "gallery",
              "a folder with augment='gallery' and None otherwise")
        check(self.gallery is None or (isinstance(self.gallery, str) and self.gallery != ""), "gallery",
              "None or a folder's path (str)")
        check(is_pos(self.marker_radius_px), "marker_radius_px", "a positive finite number")
        check(isinstance(self.gallery_gain_jitter, (int, float)) and not isinstance(self.gallery_gain_jitter, bool)
              and 0.0 <= self.gallery_gain_jitter < 1.0, "gallery_gain_jitter", "a number in [0, 1)")
        check(isinstance(self.paste_margin, (int, float)) and not isinstance(self.paste_margin, bool)
              and 0.0 <= self.paste_margin < 0.5, "paste_margin", "a number in [0, 0.5)")
        check(is_pos(self.crop_radius_px), "crop_radius_px", "a positive finite number")
        check(is_int(self.crop_threshold) and 0 <= self.crop_threshold < 255, "crop_threshold",
              "an integer in 0..254")
        for name in ("heatmap_weight", "end_to_end_position_weight"):
            check(is_pos(getattr(self, name)) or getattr(self, name) == 0, name, "a non-negative finite number")
        check(is_pos(self.heatmap_sigma_px), "heatmap_sigma_px", "a positive finite number")
        check_common(self)

    @classmethod
    def thesis(cls, **overrides) -> TrainConfig:
        """The thesis' setting (Table 2.3): 200x200, batch 100, every frame, on a GPU.

        The thesis gives no epoch counts; 60 FC epochs run its three learning rates 20 epochs
        each, 20 conv epochs reach the 0.0001 floor (at epoch 12) and stay there a while, and 10
        end-to-end epochs come down to 0.000125.
        """
        settings = {"input_size": 200, "batch_size": 100, "fc_epochs": 60, "fc_lr_every": 20, "conv_epochs": 20,
                    "end_to_end_epochs": 10, "frame_stride": 1, "heatmap_weight": 0.0,
                    "end_to_end_position_weight": 0.0,
                    "device": "cuda" if torch.cuda.is_available() else "cpu"}
        settings.update(overrides)
        return cls(**settings)

    def epochs(self, stage: str) -> int:
        return {"fc": self.fc_epochs, "conv": self.conv_epochs,
                "end_to_end": self.end_to_end_epochs}[check_stage(stage, STAGES)]

    def learning_rate(self, stage: str, epoch: int) -> float:
        """The learning rate of 0-based `epoch` of `stage`."""
        if check_stage(stage, STAGES) == "fc":
            return stepped(self.fc_lrs, self.fc_lr_every, epoch)
        if stage == "conv":
            return halved(self.conv_lr, self.conv_halve_every, epoch, self.conv_lr_min)
        return halved(self.end_to_end_lr, self.end_to_end_halve_every, epoch, self.end_to_end_lr_min)

    def to_dict(self) -> dict:
        return config_dict(self)

    def _identity(self) -> dict:
        """What a checkpoint must agree on to be resumed (epoch counts, threads, device and where the
        frames are kept may change: none changes the result)."""
        d = self.to_dict()
        for name in ("fc_epochs", "conv_epochs", "end_to_end_epochs", "threads", "device", "frames",
                     "load_workers"):
            d.pop(name)
        # settings the augmentation does not use are left out, so older checkpoints stay resumable;
        # the gallery's path too: training.json records its content (perception/gallery.py's identity)
        unused = {"none": ("augment", "paste_margin", "crop_radius_px", "crop_threshold"),
                  "paste": (), "gallery": ("crop_radius_px", "crop_threshold")}[self.augment]
        gallery_only = ("marker_radius_px", "gallery_gain_jitter") if self.augment != "gallery" else ()
        for name in unused + ("gallery",) + gallery_only:
            d.pop(name)
        if self.heatmap_weight == 0:
            d.pop("heatmap_weight")
            d.pop("heatmap_sigma_px")
        if self.end_to_end_position_weight == 0:
            d.pop("end_to_end_position_weight")
        return d
