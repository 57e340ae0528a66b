"""The CNN training's paste augmentations (thesis 2.3.3 "Data augmentation"; perception/augment.py
does the cutting and pasting): "paste", object crops cut from the training frames, pasted on their
backgrounds; "gallery", a gallery's crops (perception/gallery.py) pasted on the training frames
with their object removed."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from ..augment import Crop, Paster, collect_crops, remove_objects
from .cnn_config import STAGES, TrainConfig
from .data import FrameDataset, normalise
from .frame_store import chunks, transformed


class PasteAugmentation:
    """The "paste" augmentation of a training set: crops cut from it, pasted on its backgrounds."""

    def __init__(self, data: FrameDataset, config: TrainConfig, crops: Sequence[Crop] | None = None,
                 backgrounds=None):
        """`crops` and `backgrounds` (a store of (N, 3, S, S) uint8, training/frame_store.py) default to
        the ones cut from and stored with `data`."""
        if backgrounds is None and data.backgrounds is None:
            raise ValueError("PasteAugmentation: the training set was loaded without background frames")
        if crops is None:
            sources = [f"{data.names[int(k)]}:{i}" for i, k in enumerate(data.motion.tolist())]
            crops = []
            for index, maps in chunks(data.images):   # chunk by chunk: the frames may be on disk
                crops += collect_crops(maps, data.backgrounds[index].numpy(), data.position[index].numpy(),
                                       config.crop_radius_px, config.crop_threshold,
                                       sources[int(index[0]):int(index[-1]) + 1])
        self.data, self.seed = data, config.seed
        self.backgrounds = data.backgrounds if backgrounds is None else backgrounds
        jitter = config.gallery_gain_jitter if config.augment == "gallery" else 0.0
        self.paster = Paster(crops, data.input_size, config.paste_margin, jitter)
        # a gallery's crops pasted at the marker's place sit where the blade pushes it, in front of
        # the blade: with the position term on those alone, the end-to-end stage taught the conv
        # layers to answer just in front of the blade (docs/model_card_real.md); random places do not
        self.free_pastes = config.augment == "gallery"

    def __len__(self) -> int:
        return len(self.paster.crops)

    def rng(self, stage: str, epoch: int) -> np.random.Generator:
        """One stream per stage and epoch, so a resumed run pastes what an uninterrupted one would."""
        return np.random.default_rng([self.seed, STAGES.index(stage), epoch])

    def apply(self, b: dict, index: torch.Tensor, stage: str, rng: np.random.Generator, device) -> dict:
        """Replace the batch's images (and, for "conv", positions) by composites; with `free_pastes`,
        "end_to_end" also gets composites with the crops at random places ("free_images",
        "free_position") for its position term."""
        backgrounds = self.backgrounds[index].numpy()
        at = None if stage == "conv" else b["position"].cpu().numpy()
        images, labels = self.paster.batch(backgrounds, rng, at)
        b["images"] = normalise(torch.from_numpy(images).to(device))
        b["position"] = torch.as_tensor(labels, dtype=torch.float32, device=device)
        if self.free_pastes and stage == "end_to_end":
            images, labels = self.paster.batch(backgrounds, rng)
            b["free_images"] = normalise(torch.from_numpy(images).to(device))
            b["free_position"] = torch.as_tensor(labels, dtype=torch.float32, device=device)
        return b


def gallery_augmentation(data: FrameDataset, config: TrainConfig, crops: Sequence[Crop]) -> PasteAugmentation:
    """The "gallery" augmentation: `crops` pasted on the training frames with their marker removed,
    by their frames without it where the set has them, else by inpainting over the label."""
    if data.backgrounds is not None:
        clean = data.backgrounds
    else:
        clean = transformed(data.images, lambda index, maps: remove_objects(maps, data.position[index].numpy(),
                                                                            config.marker_radius_px))
    return PasteAugmentation(data, config, crops, clean)
