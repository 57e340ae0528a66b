import numpy as np
import pytest
import torch

from perception.grid import map_to_normalized
from perception.softargmax import (
    SpatialSoftArgmax,
    soft_argmax,
    windowed_soft_argmax,
)

H, W = 50, 80   # non-square, so a swap of x and y cannot pass


def expected(row, col, h=H, w=W):
    return np.array([map_to_normalized(col, w), map_to_normalized(row, h)])


def delta(row, col, logit, h=H, w=W):
    x = torch.zeros(1, 1, h, w)
    x[0, 0, row, col] = logit
    return x


def blob(row, col, height, h=200, w=200, sigma=2.0):
    """A Gaussian bump with its single maximum on pixel (row, col)."""
    r, c = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    return (height * torch.exp(-((r - row) ** 2 + (c - col) ** 2) / (2 * sigma ** 2)))[None, None]


@pytest.mark.parametrize("row, col", [(13, 61), (0, 0), (49, 79), (25, 3)])
def test_delta_gives_that_pixel_as_column_then_row(row, col):
    position, probabilities = soft_argmax(delta(row, col, 50.0))
    assert position.shape == (1, 1, 2) and probabilities.shape == (1, 1, H, W)
    assert np.abs(position[0, 0].numpy() - expected(row, col)).max() < 1e-3
    windowed, confidence = windowed_soft_argmax(delta(row, col, 30.0), window=5)
    assert np.allclose(windowed[0, 0].numpy(), expected(row, col), atol=1e-6)
    assert confidence.item() > 0.99


def test_window_centred_on_a_weak_peak_is_exact_away_from_the_border():
    windowed, confidence = windowed_soft_argmax(delta(13, 61, 1.0), window=5)
    assert np.allclose(windowed[0, 0].numpy(), expected(13, 61), atol=1e-6)
    assert np.isclose(confidence.item(), (np.e + 24) / (np.e + H * W - 1), rtol=1e-5)


def test_channels_and_batch_are_independent():
    x = torch.cat([torch.cat([delta(3, 4, 60.0), delta(40, 70, 60.0)], 1),
                   torch.cat([delta(20, 10, 60.0), delta(1, 78, 60.0)], 1)])
    position, _ = soft_argmax(x)
    want = [[expected(3, 4), expected(40, 70)], [expected(20, 10), expected(1, 78)]]
    assert np.abs(position.numpy() - np.array(want)).max() < 1e-3


def test_whole_map_is_pulled_to_the_centre_and_the_window_fixes_it():
    # shared/facts.md: a blob 5 logits above 40 000 background pixels misses by tens of pixels
    row, col = 30, 170
    full, _ = soft_argmax(blob(row, col, 5.0))
    windowed, _ = windowed_soft_argmax(blob(row, col, 5.0), window=41)
    miss = np.abs(full[0, 0].numpy() - expected(row, col, 200, 200)).max() * 100
    assert miss > 20
    assert np.allclose(windowed[0, 0].numpy(), expected(row, col, 200, 200), atol=1e-5)


def test_inverse_temperature_sharpens_the_softmax():
    row, col = 30, 170
    want = expected(row, col, 200, 200)
    miss = {beta: np.abs(SpatialSoftArgmax(beta, learnable=False)(blob(row, col, 1.0))[0][0, 0].numpy() - want).max()
            for beta in (1.0, 7.4, 30.0)}
    assert miss[1.0] > 0.5 and miss[7.4] > miss[30.0] and miss[30.0] < 1e-3   # normalized: 0.5 = 50 pixels


def test_confidence_is_window_mass():
    sharp = windowed_soft_argmax(blob(100, 100, 30.0), window=41)[1]
    flat = windowed_soft_argmax(torch.zeros(1, 1, 200, 200), window=41)[1]
    assert sharp.item() > 0.99
    # the arg-max of a flat map is pixel (0, 0), where the window is clipped to 21 x 21
    assert np.isclose(flat.item(), 21 * 21 / 200 ** 2, rtol=1e-5)


def test_window_is_clipped_at_the_border():
    # a corner peak: the 7x7 window keeps its 4x4 part on the map, so the mass there is 16 pixels'
    _, confidence = windowed_soft_argmax(delta(0, 79, 1.0), window=7)
    assert np.isclose(confidence.item(), (np.e + 15) / (np.e + H * W - 1), rtol=1e-5)
    with pytest.raises(ValueError, match="odd"):
        windowed_soft_argmax(delta(0, 0, 1.0), window=4)


def test_the_window_matches_a_masked_softmax_over_the_whole_map():
    """The gathered window gives what restricting the full map's softmax to the square would."""
    x = torch.randn(2, 3, 37, 53) * 4
    positions, confidence = windowed_soft_argmax(x, window=9)
    flat = x.reshape(2, 3, -1)
    peak = flat.argmax(-1)
    rows, cols = torch.meshgrid(torch.arange(37), torch.arange(53), indexing="ij")
    mask = (((rows - (peak // 53)[..., None, None]).abs() <= 4) & ((cols - (peak % 53)[..., None, None]).abs() <= 4))
    want, full = soft_argmax(x.masked_fill(~mask, float("-inf")))[0], soft_argmax(x)[1]
    torch.testing.assert_close(positions, want, atol=1e-6, rtol=0)
    torch.testing.assert_close(confidence, (full * mask).sum((-2, -1)), atol=1e-6, rtol=0)


def test_gradients_reach_the_features_and_the_temperature():
    layer = SpatialSoftArgmax()
    features = torch.rand(2, 3, 20, 30, requires_grad=True)
    position, _ = layer(features)
    position.sum().backward()
    assert features.grad.abs().sum() > 0 and layer.log_beta.grad is not None and layer.log_beta.grad != 0
    assert np.isclose(layer.inverse_temperature.item(), np.exp(2.0))


def test_fixed_temperature_is_a_buffer():
    layer = SpatialSoftArgmax(3.0, learnable=False)
    assert list(layer.parameters()) == [] and "log_beta" in layer.state_dict()
    with pytest.raises(ValueError, match="positive"):
        SpatialSoftArgmax(0.0)
