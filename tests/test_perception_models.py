import numpy as np
import pytest
import torch

from perception.grid import map_to_normalized
from perception.models import ConvRNN, ThesisCNN
from perception.weights import load_npz, save_npz


def test_thesis_cnn_has_the_thesis_7315_parameters_plus_the_temperature():
    learned, fixed = ThesisCNN(), ThesisCNN(learn_temperature=False)
    assert learned.thesis_parameter_count() == fixed.thesis_parameter_count() == 7315
    assert sum(p.numel() for p in learned.parameters()) == 7316
    assert sum(p.numel() for p in fixed.parameters()) == 7315


@pytest.mark.parametrize("n, size", [(2, 200), (1, 64), (5, 64), (3, (40, 56))])
def test_thesis_cnn_shapes_at_any_input_size(n, size):
    h, w = (size, size) if isinstance(size, int) else size
    model = ThesisCNN(input_size=h)
    images, s = torch.randn(n, 3, h, w), torch.rand(n)
    with torch.no_grad():
        forces, position = model(images, s), model.position(images)
        windowed, confidence = model.position_windowed(images)
    assert forces.shape == (n, 3) and position.shape == windowed.shape == (n, 2) and confidence.shape == (n,)
    assert torch.allclose(forces, model.head(position, s[:, None]))
    assert (position.abs() <= 1.01).all() and ((confidence > 0) & (confidence <= 1)).all()


def test_initialisation_is_seeded_and_breaks_conv3_symmetry():
    a, b, c = ThesisCNN(seed=3), ThesisCNN(seed=3), ThesisCNN(seed=4)
    assert all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values(), strict=True))
    assert not torch.equal(a.conv1.weight, c.conv1.weight)
    w = a.conv3.weight
    assert abs(w.mean().item() - 1.0) < 0.01 and w.std() > 0.01 and (a.conv3.bias == 0).all()
    assert a.conv1.bias.abs().sum() > 0 and (a.conv2.bias == 0).all()
    assert abs(ThesisCNN(conv3_init="xavier").conv3.weight.mean().item()) < 0.01
    with pytest.raises(ValueError, match="conv3_init"):
        ThesisCNN(conv3_init="ones")


def hand_built_red_detector(beta=200.0):
    """conv1 passes red + 1 into its channel 0, conv2 and conv3 copy it: the reduced map is red + 1."""
    model = ThesisCNN(inverse_temperature=beta, learn_temperature=False)
    with torch.no_grad():
        for conv in (model.conv1, model.conv2, model.conv3):
            conv.weight.zero_()
            conv.bias.zero_()
        model.conv1.weight[0, 0, 1, 1] = 1.0     # channel 0 = red + 1 >= 0, untouched by the ReLU
        model.conv1.bias[0] = 1.0
        model.conv2.weight[:, 0, 1, 1] = 1.0
        model.conv3.weight[:, 0, 1, 1] = 1.0
    return model


def test_hand_built_network_finds_the_red_pixel_on_a_non_square_image():
    model = hand_built_red_detector()
    images = -torch.ones(2, 3, 40, 60)
    images[0, 0, 7, 51] = 1.0
    images[1, 0, 33, 2] = 1.0
    images[1, 1, 10, 10] = 1.0      # green must not count
    want = np.array([[map_to_normalized(51, 60), map_to_normalized(7, 40)],
                     [map_to_normalized(2, 60), map_to_normalized(33, 40)]])
    with torch.no_grad():
        assert torch.allclose(model.reduced_map(images)[0, 0, 7, 51], torch.tensor(2.0))
        assert np.abs(model.position(images).numpy() - want).max() < 1e-3
        windowed, confidence = model.position_windowed(images)
    assert np.allclose(windowed.numpy(), want, atol=1e-6) and (confidence > 0.99).all()


def squares(seed, n=8, size=32, half=3):
    rng = np.random.default_rng(seed)
    images = rng.uniform(-0.7, -0.3, (n, 3, size, size)).astype(np.float32)
    targets = []
    for k, (row, col) in enumerate(rng.integers(half + 2, size - half - 2, (n, 2))):
        images[k, :, row - half:row + half + 1, col - half:col + half + 1] = 1.0
        targets.append([map_to_normalized(col, size), map_to_normalized(row, size)])
    return torch.from_numpy(images), torch.tensor(np.array(targets), dtype=torch.float32)


@pytest.mark.parametrize("conv3_init, beta", [("thesis", 1.0), ("xavier", 7.4)])
def test_position_overfits_a_few_bright_squares(conv3_init, beta):
    images, targets = squares(seed=1)
    model = ThesisCNN(input_size=32, inverse_temperature=beta, conv3_init=conv3_init, seed=1)
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(40):
        loss = ((model.position(images) - targets) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0] / 20, losses[::10]


def test_conv_rnn_reproduces_the_thesis_117579_parameters_tensorflow_style():
    model = ConvRNN(n_robot=7, conv3_kernel=3)
    assert model.thesis_style_parameter_count() == 117579
    # PyTorch's LSTM has bias_ih and bias_hh: 4 * 16 more per direction; plus the temperature
    assert model.parameter_count() == 117579 + 2 * 64 + 1


def test_conv_rnn_with_40_robot_inputs_and_the_captions_5x5_conv3_differs_from_the_thesis():
    caption = ConvRNN(n_robot=40, conv3_kernel=5).thesis_style_parameter_count()
    assert caption - 117579 == 17176, f"caption reading: {caption}, {caption - 117579} more than the thesis"
    three = ConvRNN(n_robot=40).thesis_style_parameter_count()
    assert three - 117579 == 33 * 24, f"40 robot inputs on top of s and the LSTM outputs: {three}"


def test_conv_rnn_shapes_and_robot_inputs():
    model = ConvRNN(n_robot=4)
    images, s, robot = torch.randn(3, 3, 64, 64), torch.rand(3), torch.randn(3, 4)
    with torch.no_grad():
        assert model(images, s, robot).shape == (3, 3)
        points = model.feature_points(images)
        assert points.shape == (3, 16, 2) and (points.abs() <= 1.01).all()
        assert model.encode(images).shape == (3, 32)
    with pytest.raises(ValueError, match="robot inputs of width 4"):
        model(images, s)
    assert ConvRNN()(images, s).shape == (3, 3)


def test_conv_rnn_backward_half_is_the_backward_lstm_at_step_zero():
    model = ConvRNN()
    images = torch.randn(2, 3, 48, 48)
    with torch.no_grad():
        points = model.feature_points(images)
        reversed_points = torch.flip(points, dims=[1])
        backward = torch.nn.LSTM(2, 16, batch_first=True)
        backward.load_state_dict({k.replace("_reverse", ""): v for k, v in model.lstm.state_dict().items()
                                  if k.endswith("_reverse")})
        out, _ = backward(reversed_points)
        assert torch.allclose(model.encode(images)[:, 16:], out[:, -1], atol=1e-6)


def test_conv_rnn_map_size_is_the_conv3_maps_side():
    # the thesis' 198, 97, 95 for a 200x200 input and a 3x3 conv3
    assert ConvRNN(input_size=200).map_size == 95
    for size, kernel in ((24, 3), (64, 3), (31, 5)):
        model = ConvRNN(conv3_kernel=kernel, input_size=size)
        with torch.no_grad():
            maps = model.feature_maps(torch.zeros(1, 3, size, size))
        assert maps.shape == (1, 16, model.map_size, model.map_size)
    for kernel in (1, 3, 5):
        smallest = ConvRNN.smallest_input(kernel)
        assert ConvRNN.map_size_for(smallest, kernel) == 1 and ConvRNN.map_size_for(smallest - 1, kernel) < 1


def test_conv_rnn_head_needs_its_robot_inputs_and_maps_the_encoding():
    model = ConvRNN(n_robot=2, seed=1)
    encoding, s, robot = torch.randn(4, 32), torch.rand(4), torch.randn(4, 2)
    with torch.no_grad():
        out = model.head(encoding, s, robot)
        assert out.shape == (4, 3)
        assert not torch.allclose(out, model.head(encoding, s, robot + 1.0))
    with pytest.raises(ValueError, match="robot inputs of width 2"):
        model.head(encoding, s)


@pytest.mark.parametrize("make", [lambda: ThesisCNN(input_size=64, inverse_temperature=2.0, seed=5),
                                  lambda: ThesisCNN(learn_temperature=False, conv3_init="xavier"),
                                  lambda: ConvRNN(n_robot=3, conv3_kernel=5, seed=2)])
def test_npz_round_trip_rebuilds_the_model(make, tmp_path):
    model = make()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.01)      # differ from any fresh initialisation
    path = tmp_path / "weights.npz"
    save_npz(model, path)
    loaded = load_npz(path)
    assert type(loaded) is type(model) and loaded.config() == model.config()
    for key, value in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[key], value), key
    with np.load(path, allow_pickle=False) as archive:
        assert "__model__" in archive.files


def test_npz_refuses_foreign_files(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, w=np.zeros(3))
    with pytest.raises(ValueError, match="__model__"):
        load_npz(path)
    with pytest.raises(ValueError, match="unsupported model class"):
        save_npz(torch.nn.Linear(2, 2), tmp_path / "x.npz")
