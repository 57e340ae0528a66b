"""The simulated world: one robot description, objects, camera projection, pushing, determinism."""
import mujoco
import numpy as np
import pytest

from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.episode.task import home_configuration, trash_start
from lwr_control.world import Layout, SweepWorld
from lwr_control.world.layout import OUTSIDE_SPAN
from lwr_control.world.camera import Camera
from perception.coords import CROP_LEFT, CROP_SIZE
from lwr_control.world.trash import OBJECTS


@pytest.fixture(scope="module")
def world():
    w = SweepWorld("marker")
    yield w
    w.close()


def test_pinocchio_and_mujoco_agree_on_the_tool_frame(world, lwr_ik):
    rng = np.random.default_rng(7)
    model, data = world.physics.model.ptr, world.physics.data.ptr
    for _ in range(200):
        q = rng.uniform(lwr_ik.q_min, lwr_ik.q_max)
        data.qpos[world._arm_qpos] = q
        mujoco.mj_kinematics(model, data)
        T_mj, T_pin = world.tool_pose(), lwr_ik.forward(q)
        assert np.abs(T_mj[:3, 3] - T_pin[:3, 3]).max() < 1e-9
        assert np.abs(T_mj[:3, :3] - T_pin[:3, :3]).max() < 1e-9


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_every_object_rests_where_it_is_placed(name, lwr_ik):
    w = SweepWorld(name)
    layout = w.layout
    q_home = home_configuration(lwr_ik, layout)
    xy = layout.region_point(0.3, 0.7)
    w.reset(q_home, xy)
    for _ in range(250):  # 0.5 s holding the home pose
        w.step(q_home)
    p = w.trash_position()
    assert np.hypot(*(p[:2] - xy)) < 2e-3
    assert abs(p[2] - OBJECTS[name].half_height) < 3e-3  # on the table, not in it
    assert np.abs(w.q - q_home).max() < 1e-3              # the arm holds its pose
    w.close()


def test_moving_the_trash_displaces_it(world, lwr_ik):
    q_home = home_configuration(lwr_ik, world.layout)
    world.reset(q_home, (0.6, 0.0))
    world.move_trash(0.05, -0.03)
    assert np.allclose(world.trash_position()[:2], (0.65, -0.03), atol=1e-9)


def test_projected_centre_of_each_object_lies_on_its_pixels(lwr_ik):
    rng = np.random.default_rng(3)
    for name in sorted(OBJECTS):
        w = SweepWorld(name)
        q_home = home_configuration(lwr_ik, w.layout)
        seg = mujoco.Renderer(w.physics.model.ptr, w.camera.height, w.camera.width)
        seg.enable_segmentation_rendering()
        for _ in range(3):
            w.reset(q_home, w.layout.region_point(*rng.uniform(0, 1, 2)))
            u, v = np.rint(w.project(w.trash_position())).astype(int)
            seg.update_scene(w.physics.data.ptr, camera=w.camera.name)
            ids = seg.render()[..., 0]
            assert ids[v, u] in w._trash_geoms, f"{name}: projected centre misses the object"
            # and the colour changes there when the object is not drawn
            with_obj, without = w.render(), w.render(with_trash=False)
            assert np.abs(with_obj[v, u].astype(int) - without[v, u].astype(int)).sum() > 30
        seg.close()
        w.close()


def test_projection_matches_the_rendered_image_to_a_pixel(lwr_ik):
    """The object's pixel footprint is centred on the projection of its centre (an exact camera model)."""
    w = SweepWorld("marker")
    q_home = home_configuration(lwr_ik, w.layout)
    seg = mujoco.Renderer(w.physics.model.ptr, w.camera.height, w.camera.width)
    seg.enable_segmentation_rendering()
    for xy in [w.layout.region_point(0.0, 0.1), w.layout.region_point(0.85, 1.0), w.layout.region_point(-1.1, 0.45)]:
        w.reset(q_home, xy)
        seg.update_scene(w.physics.data.ptr, camera=w.camera.name)
        mask = np.isin(seg.render()[..., 0], w._trash_geoms)
        rows, cols = np.nonzero(mask)
        # the cube's silhouette centre is the projection of its centre up to perspective (< 1 px here)
        assert abs(cols.mean() - w.project(w.trash_position())[0]) < 1.0
        assert abs(rows.mean() - w.project(w.trash_position())[1]) < 1.5
    seg.close()
    w.close()


def test_render_is_an_rgb_image_of_the_camera_size(world):
    img = world.render()
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8


def test_bad_placement_and_unknown_objects_are_reported(world):
    with pytest.raises(ValueError, match="off the table"):
        world.place_trash((2.0, 0.0))
    with pytest.raises(ValueError, match="unknown object 'banana'"):
        SweepWorld("banana")
    with pytest.raises(ValueError, match="whole multiple"):
        SweepWorld("marker", timestep=0.003, control_dt=0.002)


def test_relative_start_positions_span_the_region():
    layout = Layout()
    assert np.allclose(layout.region_point(0, 0), layout.region_min)
    assert np.allclose(layout.region_point(1, 1), layout.region_max)
    assert layout.in_region(*layout.region_point(0.5, 0.5))
    assert not layout.in_region(*layout.region_point(1.2, 0.5))
    rng = np.random.default_rng(0)
    assert np.allclose(trash_start(layout, rng, trash_rel=(0.5, 0.5)), layout.region_point(0.5, 0.5))
    with pytest.raises(ValueError, match="not both"):
        trash_start(layout, rng, trash_xy=(0.6, 0), trash_rel=(0.5, 0.5))


def test_the_cameras_crop_shows_home_every_start_and_the_dustpan():
    """The camera is placed by hand, apart from the layout: a layout that moves must move it too."""
    layout, camera = Layout(), Camera()
    ring = [-OUTSIDE_SPAN, 1.0 + OUTSIDE_SPAN]
    points = [(*layout.region_point(a, b), 0.0) for a in ring for b in ring]
    points += [(*layout.home[:2], 0.0), (*layout.goal[:2], 0.0), (*layout.dustpan_center, 0.0)]
    u, v = camera.project(np.array(points)).T
    margin = 40  # pixels of the 480x480 crop: an object at a start point is seen whole
    assert np.all((CROP_LEFT + margin <= u) & (u <= CROP_LEFT + CROP_SIZE - margin)), u
    assert np.all((margin <= v) & (v <= CROP_SIZE - margin)), v


def test_the_straight_line_misses_the_start_region():
    """With zero forcing the blade passes inside the region's near edge: the motion must adapt."""
    layout = Layout()
    hx, gx = layout.home[0], layout.goal[0]
    blade_half_width = 0.08
    nearest_trash_edge = layout.region_min[0] - 0.02
    assert max(hx, gx) + blade_half_width < nearest_trash_edge


SHORT = SweepConfig(duration=10.0, video=False)


def test_the_blade_pushes_trash_on_its_path_into_the_dustpan():
    summary = Stack(SHORT).run("straight", "marker", (0.46, 0.05))
    assert summary["success"], summary
    assert summary["goal_error_m"] < 0.005


def test_trash_off_the_straight_path_stays_where_it_was():
    summary = Stack(SHORT).run("straight", "marker", Layout().region_point(0.5, 0.5))
    assert not summary["success"]
    assert np.allclose(summary["trash_start"], summary["trash_final"], atol=1e-3)


def test_the_same_episode_twice_is_identical_bit_for_bit(tmp_path):
    stack = Stack(SweepConfig(duration=2.0, video=False))
    a = stack.run("teacher", "sponge", stack.layout.region_point(0.33, 0.68), out_dir=tmp_path / "a")
    b = stack.run("teacher", "sponge", stack.layout.region_point(0.33, 0.68), out_dir=tmp_path / "b")
    assert (tmp_path / "a" / "log.csv").read_bytes() == (tmp_path / "b" / "log.csv").read_bytes()
    assert a["trash_final"] == b["trash_final"]


def test_the_seed_draws_the_start_position():
    layout = Layout()
    a = trash_start(layout, np.random.default_rng(5))
    assert np.array_equal(a, trash_start(layout, np.random.default_rng(5)))
    assert not np.array_equal(a, trash_start(layout, np.random.default_rng(6)))
    assert layout.in_region(*a)
