"""Augmentation: crops cut by difference against the background, pasted where the label says."""
import numpy as np
import pytest

from perception.augment import Crop, Paster, collect_crops, cut_crop, paste, radius_in_map
from perception.grid import map_to_normalized, normalized_to_map

SIZE = 48


def scene(seed=0):
    """A speckled table map and the same map with a 5x3 object (two colours) at rows 20-22, columns 30-34."""
    rng = np.random.default_rng(seed)
    background = rng.integers(100, 140, size=(3, SIZE, SIZE), dtype=np.uint8)
    frame = background.copy()
    frame[:, 20:23, 30:35] = np.array([250, 200, 10], dtype=np.uint8)[:, None, None]
    frame[:, 21, 32] = (10, 10, 240)
    return frame, background


def test_the_mask_is_what_differs_from_the_background_and_the_centre_follows_the_label():
    frame, background = scene()
    crop = cut_crop(frame, background, (32.0, 21.25), radius=5)
    assert crop.mask.shape == (3, 5) and crop.mask.all()
    assert np.array_equal(crop.pixels, frame[:, 20:23, 30:35])
    assert np.allclose(crop.centre, (2.0, 1.25))  # label (32, 21.25) minus the crop's corner (30, 20)


def test_no_crop_when_the_object_is_hidden_cut_by_the_window_or_near_the_edge():
    frame, background = scene()
    assert cut_crop(background, background, (32.0, 21.0), radius=5) is None        # nothing differs
    assert cut_crop(frame, background, (32.0, 21.0), radius=2) is None             # larger than the window
    assert cut_crop(frame, background, (45.0, 21.0), radius=5) is None             # window leaves the map


def test_pasted_object_lands_on_the_label_at_sub_pixel_precision():
    frame, background = scene()
    crop = cut_crop(frame, background, (32.0, 21.25), radius=5)
    image, label = paste(background, crop, at=(10.4, 30.0))
    # offset rounded to whole pixels; the label is where the object's labelled point went
    assert np.allclose(label, (10.0, 30.25))
    top, left = 30 - 1, 10 - 2
    assert np.array_equal(image[:, top:top + 3, left:left + 5], crop.pixels)
    # everything else is the background, untouched
    rest = np.ones((SIZE, SIZE), bool)
    rest[top:top + 3, left:left + 5] = False
    assert np.array_equal(image[:, rest], background[:, rest])


def test_only_masked_pixels_are_pasted_and_edges_clip():
    pixels = np.full((3, 3, 3), 255, np.uint8)
    mask = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], bool)
    crop = Crop(pixels, mask, np.array([1.0, 1.0]))
    background = np.zeros((3, 8, 8), np.uint8)
    image, label = paste(background, crop, at=(0.0, 7.0))  # half of the cross beyond the map
    assert np.allclose(label, (0.0, 7.0))
    assert image[0].sum() == 255 * 3 and image[0, 7, 0] == 255 and image[0, 6, 0] == 255 and image[0, 7, 1] == 255


def test_random_pastes_stay_in_the_central_square_and_repeat_with_the_seed():
    frame, background = scene()
    crops = collect_crops(frame[None], background[None], map_to_normalized(np.array([[32.0, 21.0]]), SIZE),
                          radius_px200=25.0)
    assert len(crops) == 1
    paster = Paster(crops, SIZE, margin=0.25)
    backs = np.repeat(background[None], 64, axis=0)
    images, labels = paster.batch(backs, np.random.default_rng(7))
    again, labels_again = paster.batch(backs, np.random.default_rng(7))
    assert np.array_equal(images, again) and np.array_equal(labels, labels_again)
    other, _ = paster.batch(backs, np.random.default_rng(8))
    assert not np.array_equal(images, other)
    at = normalized_to_map(labels, SIZE)
    assert at.min() >= 0.25 * SIZE - 0.5 and at.max() <= 0.75 * SIZE - 0.5
    # the object's yellow sits at every label
    for image, (u, v) in zip(images, at):
        assert tuple(image[:, int(round(v)), int(round(u)) - 1]) == (250, 200, 10)


def test_labelled_pastes_go_to_the_given_positions():
    frame, background = scene()
    crop = cut_crop(frame, background, (32.0, 21.0), radius=5)
    paster = Paster([crop], SIZE)
    targets = map_to_normalized(np.array([[5.0, 6.0], [40.0, 41.0]]), SIZE)
    images, labels = paster.batch(np.stack([background, background]), np.random.default_rng(0), targets)
    assert np.allclose(labels, targets)
    assert tuple(images[1][:, 41, 40]) == (10, 10, 240)


def test_radius_converts_from_pixels_of_a_200_frame():
    assert radius_in_map(20.0, 200) == 20 and radius_in_map(20.0, 96) == 10 and radius_in_map(0.1, 96) == 1


def test_bad_inputs_name_the_problem():
    with pytest.raises(ValueError, match="no crops"):
        Paster([], SIZE)
    frame, background = scene()
    crop = cut_crop(frame, background, (32.0, 21.0), radius=5)
    with pytest.raises(ValueError, match="uint8 backgrounds"):
        Paster([crop], SIZE).batch(np.zeros((2, 3, 10, 10), np.uint8), np.random.default_rng(0))
    with pytest.raises(ValueError, match="margin"):
        Paster([crop], SIZE, margin=0.5)
