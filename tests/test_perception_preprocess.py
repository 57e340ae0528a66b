import numpy as np
import pytest
import torch

from perception import to_normalized
from perception.grid import coordinate_grid, map_to_normalized, normalized_to_map
from perception.preprocess import Cover, apply_cover, preprocess, preprocess_batch
from perception.softargmax import windowed_soft_argmax


def frame(value=0):
    return np.full((480, 640, 3), value, np.uint8)


def test_crop_resize_normalise_values_and_channel_order():
    f = frame(7)
    f[:, 160:] = (0, 128, 255)     # the crop; the 160 columns left of it must not leak in
    x = preprocess(f, size=200)
    assert x.shape == (3, 200, 200) and x.dtype == np.float32
    assert np.allclose(x[0], -1.0) and np.allclose(x[1], 0.0) and np.allclose(x[2], 127 / 128)


def test_resize_averages_areas():
    f = frame(0)
    f[:, 160:400] = 255           # left half of the crop
    x = preprocess(f, size=100)
    assert np.allclose(x[:, :, :50], 127 / 128) and np.allclose(x[:, :, 50:], -1.0)


def test_full_resolution_keeps_pixels():
    f = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    x = preprocess(f, size=480)
    assert np.allclose(x, (f[:, 160:].transpose(2, 0, 1) - 128.0) / 128.0)


def test_cover_fills_a_full_frame_rectangle_clipped_to_the_frame():
    covered = apply_cover(frame(0), Cover(left=630, top=-5, width=20, height=15, colour=(10, 20, 30)))
    assert (covered[:10, 630:] == (10, 20, 30)).all() and (covered[10:] == 0).all() and (covered[:, :630] == 0).all()
    x = preprocess(frame(0), size=480, cover=Cover(300, 100, 4, 2, (255, 255, 255)))
    assert np.allclose(x[:, 100:102, 140:144], 127 / 128) and np.isclose(x.sum(), -3 * 480 * 480 + 3 * 8 * 255 / 128)


def test_invalid_input_and_cover_are_refused():
    with pytest.raises(ValueError, match="uint8 frame"):
        preprocess(np.zeros((480, 480, 3), np.uint8))
    with pytest.raises(ValueError, match="width and height"):
        Cover(0, 0, 0, 5, (0, 0, 0))
    with pytest.raises(ValueError, match="colour"):
        Cover(0, 0, 5, 5, (0, 0, 256))


def test_batch_is_a_torch_tensor_of_single_frames():
    frames = np.random.default_rng(1).integers(0, 256, (3, 480, 640, 3), dtype=np.uint8)
    batch = preprocess_batch(frames, size=64)
    assert batch.shape == (3, 3, 64, 64) and batch.dtype == torch.float32
    assert np.allclose(batch[2].numpy(), preprocess(frames[2], size=64))


@pytest.mark.parametrize("size", [480, 200, 96, 64])
def test_grid_agrees_with_coords_at_pixel_centres(size):
    j = np.arange(480.0)
    n_crop = to_normalized(np.stack([j + 160, j], axis=1))
    assert np.allclose(map_to_normalized(j, 480), n_crop[:, 0]) and np.allclose(map_to_normalized(j, 480), n_crop[:, 1])
    # crop pixel centre j sits at map coordinate (j + 0.5) * S / 480 - 0.5 after an area resize
    assert np.allclose(map_to_normalized((j + 0.5) * size / 480 - 0.5, size), n_crop[:, 0])
    assert np.allclose(normalized_to_map(map_to_normalized(j, size), size), j)


def test_grid_is_column_then_row_on_a_non_square_map():
    nu, nv = coordinate_grid(50, 80)
    assert nu.shape == nv.shape == (50, 80)
    assert torch.allclose(nu[7, 61], torch.tensor(map_to_normalized(61, 80), dtype=torch.float32))
    assert torch.allclose(nv[7, 61], torch.tensor(map_to_normalized(7, 50), dtype=torch.float32))


@pytest.mark.parametrize("size", [200, 480, 120])
def test_a_bright_spot_comes_back_at_its_coords_position(size):
    rng = np.random.default_rng(size)
    for u, v in rng.integers([200, 40], [600, 440], size=(5, 2)):
        f = frame(0)
        f[v - 6:v + 7, u - 6:u + 7] = 255     # 13x13 full-frame pixels centred on (u, v)
        x = torch.from_numpy(preprocess(f, size=size)).sum(0)[None, None]
        position, _ = windowed_soft_argmax(20.0 * x, window=41)
        assert np.abs(position[0, 0].numpy() - to_normalized((u, v))).max() < 0.005, (u, v)


@pytest.mark.parametrize("size, block", [(200, 12), (120, 4), (96, 5), (64, 15), (480, 3)])
def test_a_block_on_map_pixel_boundaries_comes_back_exactly(size, block):
    # block crop pixels span a whole number of map pixels, so the resized block is a symmetric
    # plateau and any error is the convention's: the thesis' (i - 100) / 100 grid is 0.0029 off
    rng = np.random.default_rng(size)
    for start_u, start_v in block * rng.integers(2, 480 // block - 2, size=(4, 2)):
        f = frame(0)
        f[start_v:start_v + block, 160 + start_u:160 + start_u + block] = 255
        x = torch.from_numpy(preprocess(f, size=size)).sum(0)[None, None]
        position, _ = windowed_soft_argmax(20.0 * x, window=41)
        centre = (160 + start_u + (block - 1) / 2, start_v + (block - 1) / 2)
        assert np.abs(position[0, 0].numpy() - to_normalized(centre)).max() < 1e-4, centre


def test_a_crop_rendered_on_its_own_is_covered_and_resized_as_the_frames_square():
    from perception.preprocess import crop_view, network_view

    rng = np.random.default_rng(0)
    f = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    cover = Cover(100, 300, 120, 50, (10, 20, 30))   # straddles the square's left edge
    assert np.array_equal(crop_view(f[:, 160:], 96, cover), network_view(f, 96, cover))


def test_a_cover_in_a_smaller_crop_hides_every_crop_pixel_it_touches():
    from perception.preprocess import crop_cover

    scaled = crop_cover(Cover(171, 301, 20, 10, (1, 2, 3)), 0.3)  # frame columns 171..190 -> crop 3.3..9.3
    assert (scaled.left, scaled.top, scaled.width, scaled.height) == (3, 90, 7, 4) and scaled.colour == (1, 2, 3)
    assert crop_cover(Cover(170, 300, 30, 60, (0, 0, 0)), 1.0) == Cover(10, 300, 30, 60, (0, 0, 0))


def test_a_crop_that_is_not_square_or_smaller_than_the_input_is_refused():
    from perception.preprocess import crop_view

    with pytest.raises(ValueError, match="square uint8 crop of at least 96"):
        crop_view(np.zeros((480, 640, 3), np.uint8), 96)
    with pytest.raises(ValueError, match="at least 96"):
        crop_view(np.zeros((64, 64, 3), np.uint8), 96)
