"""Camera frames taken at one instant and read later: the same pixels as a direct render, and the
loop's pipeline perceives each frame one camera tick after it was taken. A crop rendered on its own
shows the frame's square."""
import cv2
import mujoco
import numpy as np
import pytest

from lwr_control.episode.frame_pipeline import FramePipeline
from lwr_control.world import SweepWorld
from lwr_control.world.camera import Crop
from lwr_control.world.frames import Shot
from perception.imaging import Effects
from lwr_control.world.scenery import Scenery


@pytest.fixture(scope="module")
def world():
    w = SweepWorld("marker")
    w.reset(np.zeros(7) + 0.3, (0.55, -0.1))
    yield w
    w.close()


def test_a_captured_frame_has_the_pixels_of_mujocos_own_renderer(world):
    reference = mujoco.Renderer(world._model, world.camera.height, world.camera.width)
    reference.update_scene(world._data, camera=world._camera_id)
    expected = reference.render()
    reference.close()
    assert np.array_equal(world.render(), expected)


def test_a_frame_shows_the_instant_of_its_capture_not_of_its_collection(world):
    world.place_trash((0.55, -0.1))
    before = world.render()
    world.capture()
    world.move_trash(0.05, 0.0)
    assert np.array_equal(world.collect().frame, before)
    assert not np.array_equal(world.render(), before)
    world.move_trash(-0.05, 0.0)


def test_collect_without_a_capture_is_an_error(world):
    world.render()
    with pytest.raises(RuntimeError, match="no frame captured"):
        world.collect()


class _CountingWorld:
    """Frames are the number of the capture that took them."""

    def __init__(self):
        self.captured = self.pending = 0

    def capture(self, frame=True, crop=None):
        self.captured += 1
        self.pending = self.captured

    def collect(self):
        return Shot(np.array(self.pending), None)


def test_pipelined_frames_are_perceived_one_camera_tick_late_and_the_first_is_waited_for():
    camera = FramePipeline(_CountingWorld(), pipelined=True)
    world = camera.world
    got = []
    for t in (0.0, 1.0, 2.0, 3.0):
        got.append(camera.shoot(t, np.array([t, 0.0, 0.0])))
        assert world.captured == max(1, int(t))  # nothing is being rendered while the network runs
        camera.take_next()  # after the perception of what shoot returned
    assert int(got[0].image) == 1 and got[0].t == 0.0   # waited for: perception answers before the arm moves
    assert got[1] is None                               # taken now, read at the next camera tick
    assert [(int(f.image), f.t, f.trash[0]) for f in got[2:]] == [(2, 1.0, 1.0), (3, 2.0, 2.0)]
    last = camera.flush()
    assert (int(last.image), last.t) == (4, 3.0) and camera.flush() is None


def test_unpipelined_frames_are_read_at_their_own_tick():
    camera = FramePipeline(_CountingWorld(), pipelined=False)
    frames = []
    for t in (0.0, 1.0, 2.0):
        frames.append(camera.shoot(t, np.zeros(3)))
        camera.take_next()
    assert [(int(f.image), f.t) for f in frames] == [(1, 0.0), (2, 1.0), (3, 2.0)]
    assert camera.flush() is None


def _square(frame: np.ndarray, crop: Crop) -> np.ndarray:
    square = frame[crop.top:crop.top + crop.size, crop.left:crop.left + crop.size]
    return cv2.resize(square, (crop.resolution,) * 2, interpolation=cv2.INTER_AREA)


@pytest.mark.parametrize("crop", [Crop(160, 0, 480, 192), Crop(250, 120, 300, 100), Crop(0, 0, 480, 480)])
def test_a_crop_rendered_on_its_own_shows_the_frames_square(world, crop):
    world.place_trash((0.55, -0.1))
    frame = world.render()
    world.capture(frame=False, crop=crop)
    shot = world.collect()
    assert shot.frame is None and shot.crop.shape == (crop.resolution, crop.resolution, 3)
    expected = _square(frame, crop)
    # the same view: only the edges differ (the frame's square is averaged down, the crop is not);
    # a principal point off by one crop pixel, or flipped, differs by 10 or more
    assert np.abs(shot.crop.astype(int) - expected).mean() < 2.0
    shift, _ = cv2.phaseCorrelate(*(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(float) for im in (expected, shot.crop)))
    assert np.hypot(*shift) < 0.25


def test_the_frame_and_a_crop_taken_together_are_those_taken_alone(world):
    crop = Crop(160, 0, 480, 192)
    world.place_trash((0.6, -0.2))
    frame = world.render()
    world.capture(frame=False, crop=crop)
    alone = world.collect().crop
    world.capture(crop=crop)
    both = world.collect()
    assert np.array_equal(both.frame, frame) and np.array_equal(both.crop, alone)


def test_image_effects_on_a_crop_come_at_its_scale_and_repeat_after_a_reset():
    effects = Effects(noise=8.0, blur=1.0, jpeg_quality=80)
    assert effects.scaled(0.4) == Effects(noise=3.2, blur=0.4, jpeg_quality=80)
    w = SweepWorld("marker", scenery=Scenery(effects=effects))
    try:
        crop, shots = Crop(160, 0, 480, 192), []
        for _ in range(2):
            w.reset(np.zeros(7) + 0.3, (0.55, -0.1))
            w.capture(frame=False, crop=crop)
            first = w.collect().crop
            w.capture(crop=crop)   # the frame's effects draw from a generator of their own
            shots.append((first, w.collect().crop))
        assert np.array_equal(shots[0][0], shots[1][0]) and np.array_equal(shots[0][1], shots[1][1])
        assert not np.array_equal(shots[0][0], shots[0][1])   # fresh noise at every capture
    finally:
        w.close()


def test_a_capture_of_nothing_is_an_error(world):
    with pytest.raises(ValueError, match="neither the frame nor a crop"):
        world.capture(frame=False)
