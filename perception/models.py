"""The thesis' two networks: the main CNN (Fig. 2.11) and the earlier CONVRNN (Fig. 2.6).

ThesisCNN
    conv 3x3/8, 3x3/16, 3x3/32 (stride 1, SAME, ReLU) -> channel mean, eq. (2.14)
    -> spatial soft-argmax, (nu, nv) in perception.grid's convention
    -> [nu, nv, s] -> FC 32 ReLU -> FC 32 ReLU -> linear 3 (the forcing terms).
    Trainable parameters at the thesis' settings: 224 + 1168 + 4640 (convs) + 128 + 1056 + 99
    (FC) = 7315, the thesis' count; a learnable inverse temperature is one more, which the thesis
    (plain softmax) did not have, so thesis_parameter_count() leaves it out.

    Initialisation (thesis "Pretraining convolutional layers"): conv1/conv2 weights and the conv1
    bias Xavier-uniform (a bias vector's fans taken as its length, as TensorFlow does), other
    biases 0, FC weights Xavier-uniform (thesis "Pretraining fully connected layers"), and conv3
    by `conv3_init`:
      "thesis" (default): weights 1.0 plus a seeded Xavier-uniform perturbation (+-0.12). With
        exactly equal weights all 32 channels get equal gradients through the channel mean and stay
        copies of each other for ever. These positive weights make the reduced map large (tens at
        init), so they act as a sharp temperature by themselves: pair them with the thesis' plain
        softmax, inverse temperature 1.0 (the default). A start of 7.4 saturates the softmax and
        training stalls (measured on the tiny overfit problem of the tests; 3.0 stalls too).
      "xavier": Xavier-uniform weights, zero-mean; pair with an inverse temperature of about 7.4
        (an early CPU experiment with it trained in minutes).

ConvRNN
    conv 3x3/64, 5x5/64 stride 2, k x k/16 (VALID, ReLU) -> 16 soft-argmax points as a sequence
    of 16 2-D points -> bidirectional LSTM, 16 units each way -> [forward's last output, backward's
    last output (its step at t = 0), s, robot inputs] -> FC 24 tanh -> FC 24 tanh -> linear 3.
    Its soft-argmax points are coordinates on the smaller VALID feature map (same grid formula),
    features rather than exact image positions. Initialisation: Xavier-uniform weights (LSTM
    included), zero biases; the thesis started conv1 from VGG's first layer, which we do not ship.

    The thesis' 117 579 parameters: Fig. 2.6's caption says conv3 is 5x5 and "40 robot neurons",
    but the text's map sizes (198, 97, 95 for a 200x200 input) need a 3x3 conv3, and the count is
    matched exactly by conv3 3x3, TensorFlow's LSTM (one bias per gate, not PyTorch's bias_ih and
    bias_hh) and an FC input of 40 = 32 LSTM outputs + s + 7 robot inputs (the joint angles):
    1792 + 102464 + 9232 + 2 * 1216 + 984 + 600 + 75 = 117 579. The caption's reading (conv3 5x5,
    40 robot inputs) gives 134 755 TensorFlow-style. Hence the default conv3_kernel=3; n_robot is
    free (0 by default, 7 reproduces the thesis). PyTorch's own count adds 2 * 64 LSTM biases.
"""
from __future__ import annotations

import math

import torch
from torch import nn

from .softargmax import DEFAULT_INVERSE_TEMPERATURE, DEFAULT_WINDOW, SpatialSoftArgmax


def _xavier_bias_(bias: torch.Tensor, generator: torch.Generator) -> None:
    limit = math.sqrt(6.0 / (2 * bias.numel()))
    nn.init.uniform_(bias, -limit, limit, generator=generator)


def _column(s: torch.Tensor) -> torch.Tensor:
    """The clock as (N, 1), whether given as (N,) or (N, 1)."""
    return s.reshape(-1, 1).to(torch.get_default_dtype())


def _trainable(module: nn.Module, exclude: tuple[nn.Parameter, ...] = ()) -> int:
    skip = {id(p) for p in exclude}
    return sum(p.numel() for p in module.parameters() if p.requires_grad and id(p) not in skip)


class ThesisCNN(nn.Module):
    """Image + clock -> forcing terms, through one soft-argmax position (Fig. 2.11)."""

    CONV3_INITS = ("thesis", "xavier")

    def __init__(self, input_size: int = 200, inverse_temperature: float = 1.0, learn_temperature: bool = True,
                 conv3_init: str = "thesis", seed: int = 0):
        super().__init__()
        if conv3_init not in self.CONV3_INITS:
            raise ValueError(f"ThesisCNN: conv3_init must be one of {self.CONV3_INITS}, got {conv3_init!r}")
        # input_size is the resolution the model is trained for; the layers accept any H x W
        self.input_size = input_size
        self.conv1 = nn.Conv2d(3, 8, 3, padding=1)
        self.conv2 = nn.Conv2d(8, 16, 3, padding=1)
        self.conv3 = nn.Conv2d(16, 32, 3, padding=1)
        self.softargmax = SpatialSoftArgmax(inverse_temperature, learn_temperature)
        self.fc1 = nn.Linear(3, 32)
        self.fc2 = nn.Linear(32, 32)
        self.out = nn.Linear(32, 3)
        self._config = {"input_size": input_size, "inverse_temperature": inverse_temperature,
                        "learn_temperature": learn_temperature, "conv3_init": conv3_init, "seed": seed}
        self._initialise(conv3_init, seed)

    def _initialise(self, conv3_init: str, seed: int) -> None:
        g = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            nn.init.xavier_uniform_(self.conv1.weight, generator=g)
            _xavier_bias_(self.conv1.bias, g)
            nn.init.xavier_uniform_(self.conv2.weight, generator=g)
            nn.init.xavier_uniform_(self.conv3.weight, generator=g)
            if conv3_init == "thesis":
                self.conv3.weight.add_(1.0)
            for layer in (self.fc1, self.fc2, self.out):
                nn.init.xavier_uniform_(layer.weight, generator=g)
            for layer in (self.conv2, self.conv3, self.fc1, self.fc2, self.out):
                layer.bias.zero_()

    def config(self) -> dict:
        return dict(self._config)

    def reduced_map(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) -> the channel-mean map (N, 1, H, W), eq. (2.14)."""
        x = torch.relu(self.conv1(images))
        x = torch.relu(self.conv2(x))
        x = torch.relu(self.conv3(x))
        return x.mean(dim=1, keepdim=True)

    def position(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) -> soft-argmax (nu, nv) over the whole map, (N, 2); differentiable."""
        return self.softargmax(self.reduced_map(images))[0][:, 0]

    def position_windowed(self, images: torch.Tensor,
                          window: int = DEFAULT_WINDOW) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, 3, H, W) -> inference position (N, 2) in a window around the arg-max, and confidence (N,)."""
        positions, confidence = self.softargmax.windowed(self.reduced_map(images), window)
        return positions[:, 0], confidence[:, 0]

    def head(self, position: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        """(N, 2) positions and (N,) or (N, 1) clock -> forcing terms (N, 3): the FC layers alone."""
        x = torch.cat([position, _column(s)], dim=1)
        x = torch.relu(self.fc1(x))
        x = torch.relu(self.fc2(x))
        return self.out(x)

    def forward(self, images: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        return self.head(self.position(images), s)

    def thesis_parameter_count(self) -> int:
        """Trainable parameters as the thesis counted them: without the inverse temperature."""
        return _trainable(self, (self.softargmax.log_beta,))


class ConvRNN(nn.Module):
    """Image + clock (+ robot inputs) -> forcing terms through 16 feature points and a BiLSTM (Fig. 2.6)."""

    N_POINTS = 16
    HIDDEN = 16

    def __init__(self, n_robot: int = 0, conv3_kernel: int = 3, input_size: int = 200,
                 inverse_temperature: float = DEFAULT_INVERSE_TEMPERATURE, learn_temperature: bool = True,
                 seed: int = 0):
        super().__init__()
        self.n_robot = n_robot
        self.input_size = input_size
        self.conv1 = nn.Conv2d(3, 64, 3)
        self.conv2 = nn.Conv2d(64, 64, 5, stride=2)
        self.conv3 = nn.Conv2d(64, self.N_POINTS, conv3_kernel)
        self.softargmax = SpatialSoftArgmax(inverse_temperature, learn_temperature)
        self.lstm = nn.LSTM(2, self.HIDDEN, batch_first=True, bidirectional=True)
        self.fc1 = nn.Linear(2 * self.HIDDEN + 1 + n_robot, 24)
        self.fc2 = nn.Linear(24, 24)
        self.out = nn.Linear(24, 3)
        self._config = {"n_robot": n_robot, "conv3_kernel": conv3_kernel, "input_size": input_size,
                        "inverse_temperature": inverse_temperature, "learn_temperature": learn_temperature,
                        "seed": seed}
        self._initialise(seed)

    def _initialise(self, seed: int) -> None:
        g = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            for name, p in self.named_parameters():
                if name == "softargmax.log_beta":
                    continue
                if p.dim() > 1:
                    nn.init.xavier_uniform_(p, generator=g)
                else:
                    p.zero_()

    def config(self) -> dict:
        return dict(self._config)

    @staticmethod
    def map_size_for(input_size: int, conv3_kernel: int) -> int:
        """The side of the conv3 maps for an input_size x input_size image: conv1 3x3 and conv2 5x5
        stride 2 and conv3 k x k, all VALID (the thesis' 198, 97, 95 for 200 and k = 3)."""
        return (input_size - 2 - 5) // 2 + 1 - conv3_kernel + 1

    @staticmethod
    def smallest_input(conv3_kernel: int) -> int:
        """The least input side whose conv3 maps are at least 1 pixel (map_size_for's inverse at 1)."""
        return 2 * (conv3_kernel - 1) + 5 + 2

    @property
    def map_size(self) -> int:
        """The side of the conv3 maps at the trained input size."""
        return self.map_size_for(self.input_size, self.conv3.kernel_size[0])

    def feature_maps(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) -> the 16 conv3 maps (N, 16, h, w) that the soft-argmax reads."""
        x = torch.relu(self.conv1(images))
        x = torch.relu(self.conv2(x))
        return torch.relu(self.conv3(x))

    def feature_points(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) -> (N, 16, 2) soft-argmax points of the conv3 maps."""
        return self.softargmax(self.feature_maps(images))[0]

    def encode_maps(self, maps: torch.Tensor) -> torch.Tensor:
        """conv3 maps (N, 16, h, w) -> (N, 32): forward LSTM's last output, backward LSTM's last (t = 0) output."""
        outputs, _ = self.lstm(self.softargmax(maps)[0])
        return torch.cat([outputs[:, -1, :self.HIDDEN], outputs[:, 0, self.HIDDEN:]], dim=1)

    def encode(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) -> the LSTM outputs (N, 32), as encode_maps."""
        return self.encode_maps(self.feature_maps(images))

    def head(self, encoding: torch.Tensor, s: torch.Tensor, robot: torch.Tensor | None = None) -> torch.Tensor:
        """The FC layers alone: LSTM outputs (N, 32), clock (N,) or (N, 1) (and robot inputs) -> F (N, 3)."""
        parts = [encoding, _column(s)]
        if self.n_robot:
            if robot is None or robot.shape[-1] != self.n_robot:
                raise ValueError(f"ConvRNN: expected robot inputs of width {self.n_robot}, "
                                 f"got {None if robot is None else tuple(robot.shape)}")
            parts.append(robot.to(parts[0].dtype))
        x = torch.tanh(self.fc1(torch.cat(parts, dim=1)))
        x = torch.tanh(self.fc2(x))
        return self.out(x)

    def forward(self, images: torch.Tensor, s: torch.Tensor, robot: torch.Tensor | None = None) -> torch.Tensor:
        return self.head(self.encode(images), s, robot)

    def parameter_count(self) -> int:
        """PyTorch's trainable parameters (LSTM with bias_ih and bias_hh, the temperature if learned)."""
        return _trainable(self)

    def thesis_style_parameter_count(self) -> int:
        """Counted as TensorFlow would: one LSTM bias per gate, no inverse temperature."""
        bias_hh = tuple(p for name, p in self.lstm.named_parameters() if name.startswith("bias_hh"))
        return _trainable(self, bias_hh + (self.softargmax.log_beta,))
