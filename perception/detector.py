"""Several objects at once: one reduced map per object kind, with presence (the sort task, issue 14).

The thesis' CNN (models.py ThesisCNN) reduces its 32 conv3 channels to one map by their mean and
reads one position from it with a spatial soft-argmax. The detector keeps those three conv layers
and replaces the mean by a learned 1x1 convolution to K maps M_k, one per object kind. For each
kind k the distribution over the map's H x W pixels and one more outcome, "absent", is

    P_k = softmax([M_k (H W logits), a_k])        a_k a learned logit of the kind's absence

so present_k = 1 - P_k[absent] = sigmoid(lse(M_k) - a_k), and its position is the windowed
soft-argmax of M_k (softargmax.py), its confidence the window's share of the map's mass. (No
temperature: the cross-entropy training, perception/training/detector.py, scales M_k itself.)

Why one map per kind rather than per class: each kind is on the table at most once, so each map has
at most one peak and its soft-argmax stays well-posed (two objects of one class in one map would be
averaged); and which kinds make up which class stays configuration (the [sort] table), changed
without training again. The 1x1 layer costs 32 K multiply-adds a pixel beside conv3's 4608, so a
frame costs about what the one-object network's does (lwr bench's detector line measures it).
"""
from __future__ import annotations

import torch
from torch import nn

from .models import _trainable
from .softargmax import windowed_soft_argmax


class ObjectDetector(nn.Module):
    """Image -> per kind: map logits (N, K, H, W) and absence logits (N, K)."""

    def __init__(self, kinds=("paper_ball", "cardboard", "bottle_cap", "sponge", "marker"), input_size: int = 96,
                 seed: int = 0):
        super().__init__()
        kinds = tuple(str(k) for k in kinds)
        if not kinds or len(set(kinds)) != len(kinds):
            raise ValueError(f"ObjectDetector: kinds must be distinct names, at least one, got {kinds}")
        self.kinds, self.input_size = kinds, input_size
        self.conv1 = nn.Conv2d(3, 8, 3, padding=1)
        self.conv2 = nn.Conv2d(8, 16, 3, padding=1)
        self.conv3 = nn.Conv2d(16, 32, 3, padding=1)
        self.maps_out = nn.Conv2d(32, len(kinds), 1)
        self.absent = nn.Parameter(torch.zeros(len(kinds)))
        self._config = {"kinds": list(kinds), "input_size": input_size, "seed": seed}
        g = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            for layer in (self.conv1, self.conv2, self.conv3, self.maps_out):
                nn.init.xavier_uniform_(layer.weight, generator=g)
                layer.bias.zero_()

    def config(self) -> dict:
        return dict(self._config)

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, 3, H, W) -> map logits (N, K, H, W) and absence logits (N, K)."""
        x = torch.relu(self.conv1(images))
        x = torch.relu(self.conv2(x))
        x = torch.relu(self.conv3(x))
        return self.maps_out(x), self.absent.expand(images.shape[0], -1)

    def locate(self, images: torch.Tensor, window: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(N, 3, H, W) -> windowed positions (N, K, 2) as (nu, nv), their confidences (N, K) and the
        probabilities that each kind is in view (N, K)."""
        logits, absent = self(images)
        positions, confidence = windowed_soft_argmax(logits, window)
        present = torch.sigmoid(torch.logsumexp(logits.flatten(2), dim=-1) - absent)
        return positions, confidence, present

    def parameter_count(self) -> int:
        return _trainable(self)
