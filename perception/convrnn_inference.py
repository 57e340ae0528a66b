"""On-line inference of the thesis' first network (Fig. 2.6, the ConvRNN) on camera frames.

At every new camera frame (`locate`) the convolutions, the 16 soft-argmax feature points and the
BiLSTM give the 32 LSTM outputs e, and the frame's part of the first FC layer is computed once:

    z = W1[:, :32] e + b1

At every control tick (`head`) only the clock's part and the rest of the head remain, in numpy (a
torch call per 2 ms tick costs more than these layers):

    F = W3 tanh(W2 tanh(z + W1[:, 32] s) + b2) + b3

The network's own path to F does not go through an image position; the position `locate` gives is
the probe of the training's position step, (nu, nv) = P e + p (for the log, the video and the pixel
error), and its confidence the mean over the 16 maps of the soft-argmax mass inside a window around
each map's arg-max (the CNN's window, scaled to the map). As in the thesis, F is unfiltered.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .inference import window_for
from .models import ConvRNN
from .preprocess import preprocess
from .training.probe import load_probe, probe_path
from .weights import load_weights, weights_cover


class ConvRNNPredictor:
    """A ConvRNN's weights (n_robot 0: the clock and the frame only) and its position probe."""

    def __init__(self, weights: str | Path):
        weights = Path(weights)
        model = load_weights(weights, ConvRNN,
                             f"weights file not found: {weights} (train one with 'lwr train --model convrnn')")
        if model.n_robot:
            raise ValueError(f"{weights}: a ConvRNN with {model.n_robot} robot inputs; the control loop gives "
                             "the policy the clock and the camera frame only (train with n_robot 0)")
        if model.map_size < 1:
            raise ValueError(f"{weights}: recorded input size {model.input_size} is too small for the ConvRNN's "
                             "convolutions (they leave no feature map)")
        self._probe = load_probe(probe_path(weights))
        self.cover = weights_cover(weights)
        torch.set_num_threads(1)  # evaluation runs one episode per core
        self.model = model.eval()
        self.size = int(model.input_size)
        # the window covers on the conv3 map what the CNN's 41 pixels cover on a 200x200 map
        self._window = window_for(model.map_size)
        w1 = model.fc1.weight.detach().double().numpy()
        n_enc = 2 * ConvRNN.HIDDEN
        self._w1_encoding, self._w1_s = w1[:, :n_enc], w1[:, n_enc]
        self._b1 = model.fc1.bias.detach().double().numpy()
        self._rest = [(layer.weight.detach().double().numpy(), layer.bias.detach().double().numpy())
                      for layer in (model.fc2, model.out)]
        self.encoding: np.ndarray | None = None
        self._z = None

    def locate(self, image: np.ndarray) -> tuple[np.ndarray, float]:
        """One camera frame (HxWx3 uint8 RGB) -> the probe's position (normalized) and the maps' confidence."""
        x = torch.from_numpy(preprocess(image, self.size, self.cover))[None]
        m = self.model
        with torch.no_grad():
            maps = m.feature_maps(x)
            _, confidence = m.softargmax.windowed(maps, self._window)
            encoding = m.encode_maps(maps)[0].double().numpy()
        if not np.all(np.isfinite(encoding)):
            raise ValueError("non-finite LSTM outputs")
        weight, bias = self._probe
        self.encoding = encoding
        self._z = self._w1_encoding @ encoding + self._b1
        return weight @ encoding + bias, float(confidence.mean())

    def head(self, s: float) -> np.ndarray:
        """The forcing terms at clock s for the last frame located."""
        if self._z is None:
            raise ValueError("no camera frame perceived yet")
        (w2, b2), (w3, b3) = self._rest
        x = np.tanh(self._z + self._w1_s * s)
        return w3 @ np.tanh(w2 @ x + b2) + b3
