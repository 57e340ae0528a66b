"""Spatial soft-argmax, thesis eq. (2.5), (2.12)-(2.13), with a temperature and a window.

For a map F (H x W) and inverse temperature beta

    P = softmax(beta * F)            (over all H * W pixels)
    nu = sum_kl P_kl * NU_kl,        nv = sum_kl P_kl * NV_kl

where (NU, NV) is perception.grid's coordinate grid (horizontal from the column, vertical from
the row). Without a large beta the expectation over 40 000 background pixels pulls the result
towards the map centre; beta is therefore learnable (kept positive as exp(log_beta)) or fixed.

Inference ("Filtering", thesis 2.3.3): the same expectation restricted to a window x window
square centred on the arg-max (clipped at the map border), renormalized inside it, which removes
the pull. Its confidence is the probability mass of the full-map P inside that window, in [0, 1]:
near 1 for a single sharp blob, at most window^2 / (H W) (0.042 for 41x41 of 200x200) for a flat
map. The windowed position is exact for a peak with a unique maximum pixel and a symmetric
neighbourhood; a window clipped at the map border, or centred on the first pixel of a plateau,
is asymmetric, and a weak peak is then pulled a little towards the window's inside.
"""
from __future__ import annotations

import math

import torch
from torch import nn

from .grid import coordinate_grid, map_to_normalized

DEFAULT_INVERSE_TEMPERATURE = math.exp(2.0)  # 7.4, a start that trained well in an early CPU experiment
DEFAULT_WINDOW = 41


def _expectation(probabilities: torch.Tensor) -> torch.Tensor:
    """(N, C, H, W) distributions -> (N, C, 2) expected (nu, nv)."""
    h, w = probabilities.shape[-2:]
    nu, nv = coordinate_grid(h, w, probabilities.dtype, probabilities.device)
    return torch.stack([(probabilities * nu).sum((-2, -1)), (probabilities * nv).sum((-2, -1))], dim=-1)


def soft_argmax(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, C, H, W) logits -> expected positions (N, C, 2) and the distributions (N, C, H, W)."""
    n, c, h, w = logits.shape
    probabilities = torch.softmax(logits.reshape(n, c, h * w), dim=-1).reshape(n, c, h, w)
    return _expectation(probabilities), probabilities


def windowed_soft_argmax(logits: torch.Tensor, window: int = DEFAULT_WINDOW) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, C, H, W) logits -> windowed positions (N, C, 2) and confidences (N, C).

    Only the window x window square around each map's arg-max is read (gathered, the part beyond
    the border left out), and the confidence is its share of the full softmax, exp(lse(window) -
    lse(map)): the full map is passed over twice (arg-max, log-sum-exp), not masked and softmaxed.
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be a positive odd number of pixels, got {window}")
    n, c, h, w = logits.shape
    flat = logits.reshape(n, c, h * w)
    peak = flat.argmax(dim=-1)
    offsets = torch.arange(window, device=logits.device) - window // 2
    rows, cols = (peak // w)[..., None] + offsets, (peak % w)[..., None] + offsets    # (N, C, window)
    inside = ((rows >= 0) & (rows < h))[..., :, None] & ((cols >= 0) & (cols < w))[..., None, :]
    index = rows.clamp(0, h - 1)[..., :, None] * w + cols.clamp(0, w - 1)[..., None, :]
    patch = flat.gather(-1, index.reshape(n, c, -1)).reshape(index.shape).masked_fill(~inside, float("-inf"))
    lse = torch.logsumexp(patch.reshape(n, c, -1), dim=-1)
    probabilities = torch.exp(patch - lse[..., None, None])
    nu, nv = map_to_normalized(cols, w).to(logits.dtype), map_to_normalized(rows, h).to(logits.dtype)
    positions = torch.stack([(probabilities.sum(-2) * nu).sum(-1), (probabilities.sum(-1) * nv).sum(-1)], dim=-1)
    return positions, torch.exp(lse - torch.logsumexp(flat, dim=-1))


class SpatialSoftArgmax(nn.Module):
    """Soft-argmax of each channel at inverse temperature beta, learnable or fixed."""

    def __init__(self, inverse_temperature: float = DEFAULT_INVERSE_TEMPERATURE, learnable: bool = True):
        super().__init__()
        if inverse_temperature <= 0:
            raise ValueError(f"inverse_temperature must be positive, got {inverse_temperature}")
        log_beta = torch.tensor(math.log(inverse_temperature))
        if learnable:
            self.log_beta = nn.Parameter(log_beta)
        else:
            self.register_buffer("log_beta", log_beta)

    @property
    def inverse_temperature(self) -> torch.Tensor:
        return self.log_beta.exp()

    def logits(self, features: torch.Tensor) -> torch.Tensor:
        """beta * F, what the softmax takes."""
        return features * self.inverse_temperature

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, C, H, W) -> positions (N, C, 2) as (nu, nv), distributions (N, C, H, W)."""
        return soft_argmax(self.logits(features))

    def windowed(self, features: torch.Tensor, window: int = DEFAULT_WINDOW) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, C, H, W) -> windowed positions (N, C, 2) and confidences (N, C); see the module docstring."""
        return windowed_soft_argmax(self.logits(features), window)
