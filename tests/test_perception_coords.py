import numpy as np

from perception import from_normalized, to_normalized
from perception.coords import PIXELS_200_PER_UNIT


def test_crop_corners_map_to_the_half_open_unit_square():
    n = to_normalized([[160, 0], [639, 479], [400, 240]])
    assert np.allclose(n[0], [-1, -1])
    assert np.all(n[1] < 1) and np.allclose(n[1], [479 / 240 - 1] * 2)
    assert np.allclose(n[2], [0, 0])


def test_round_trip_and_units():
    uv = np.random.default_rng(0).uniform([160, 0], [640, 480], size=(50, 2))
    assert np.allclose(from_normalized(to_normalized(uv)), uv)
    # 2.4 full-frame pixels is one pixel of the 200x200 network input
    assert np.isclose(np.diff(to_normalized([[300.0, 10.0], [302.4, 10.0]])[:, 0])[0] * PIXELS_200_PER_UNIT, 1.0)
