"""Camera frames taken at one instant and read later: the same pixels as a direct render, and the
loop's pipeline perceives each frame one camera tick after it was taken."""
import mujoco
import numpy as np
import pytest

from lwr_control.episode.frame_pipeline import FramePipeline
from lwr_control.world import SweepWorld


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
    assert np.array_equal(world.collect(), before)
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

    def render(self):
        self.capture()
        return self.collect()

    def capture(self):
        self.captured += 1
        self.pending = self.captured

    def collect(self):
        return np.array(self.pending)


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
