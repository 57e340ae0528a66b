"""Scene variation: seed 0 is the first releases' scene, other seeds draw table, lights, camera,
image effects and clutter, reproducibly; table images from files; the scene options of the CLI."""
import json
import pickle
import subprocess
import struct
import sys
import zlib

import cv2
import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from lwr_control.cli import main
from lwr_control.episode import Stack
from lwr_control.world import Layout, SweepWorld
from lwr_control.world import distractors as clutter
from lwr_control.world.layout import OUTSIDE_SPAN
from perception import imaging
from lwr_control.world.arena import build_arena
from lwr_control.world.camera import Camera
from lwr_control.world.frames import FrameRenderer
from perception.imaging import Effects
from lwr_control.world.scenery import SceneOptions, Scenery, TableLook, draw_scenery
from lwr_control.world.textures import FAMILIES, load_image, make_texture
from perception.coords import CROP_LEFT, CROP_SIZE

START = (0.56, 0.01)


@pytest.fixture(scope="module")
def stack():
    s = Stack()
    yield s
    s.close()


def _frame(world, q_home, start=START, with_trash=True):
    world.reset(q_home, start)
    return world.render(with_trash)


def test_seed_zero_is_the_first_releases_scene(stack):
    assert draw_scenery(0, Layout()) == Scenery()
    world = SweepWorld("marker", scenery=draw_scenery(0, Layout()))
    plain = SweepWorld("marker")
    try:
        assert np.array_equal(_frame(world, stack.q_home), _frame(plain, stack.q_home))
        root = world.mjcf_model
        assert [(l.name, list(l.pos), list(l.diffuse)) for l in root.worldbody.find_all("light")][:2] == [
            ("key", [0.5, 0.3, 2.2], [0.6, 0.6, 0.6]), ("fill", [1.6, -0.6, 1.6], [0.3, 0.3, 0.3])]
        texture = root.asset.find("texture", "tabletop")
        assert texture.builtin == "flat" and list(root.asset.find("material", "tabletop").texrepeat) == [8, 8]
        assert world.camera == Camera() and world.scenery.effects.identity
    finally:
        world.close()
        plain.close()


def test_a_scene_seed_repeats_bit_for_bit_and_another_differs(stack):
    scenery = draw_scenery(3, Layout(), distractors=2)
    assert scenery == draw_scenery(3, Layout(), distractors=2) != draw_scenery(4, Layout(), distractors=2)
    assert Scenery.from_dict(json.loads(json.dumps(scenery.as_dict()))) == scenery
    first = stack.world("marker", scenery)
    a = _frame(first, stack.q_home)
    assert np.array_equal(a, _frame(first, stack.q_home))  # the effects' noise restarts at every reset
    other = stack.world("marker", draw_scenery(4, Layout(), distractors=2))
    assert first._renderer is None  # the old world was closed with its GL context
    assert np.mean(np.abs(_frame(other, stack.q_home).astype(int) - a)) > 5
    again = stack.world("marker", draw_scenery(3, Layout(), distractors=2))
    assert again is not first and np.array_equal(_frame(again, stack.q_home), a)
    assert stack.world("marker") is again


def _table_pixels(look: TableLook) -> np.ndarray:
    """The camera's view of the bare table (the arena alone) in a look: its pixels below the horizon."""
    root = build_arena(Layout(), Camera(), 0.002, Scenery(table=look))
    physics = mjcf.Physics.from_mjcf_model(root)
    renderer = FrameRenderer(physics.model.ptr, 480, 640)
    try:
        camera_id = mujoco.mj_name2id(physics.model.ptr, mujoco.mjtObj.mjOBJ_CAMERA, "kinect")
        renderer.capture(physics.data.ptr, [(camera_id, 480, 640, 0)])
        return renderer.collect()[0][300:470, 200:600]
    finally:
        renderer.close()


def test_every_texture_family_is_seeded_and_renders_in_its_colour():
    colour = (0.7, 0.45, 0.25)
    for family in FAMILIES:
        image = make_texture(family, colour, 0.01 if family != "laminate" else 0.12, seed=5)
        assert image.shape == (1024, 1024, 3) and image.dtype == np.uint8
        assert np.array_equal(image, make_texture(family, colour, 0.01 if family != "laminate" else 0.12, seed=5))
        assert image.std() > 1.0, family  # not flat
        mean = image.reshape(-1, 3).mean(axis=0) / 255
        assert mean[0] > mean[1] > mean[2], (family, mean)
    seen = {family: _table_pixels(TableLook(family, colour, 0.05, 1)).reshape(-1, 3).mean(axis=0)
            for family in ("wood", "plain")}
    blue = _table_pixels(TableLook("plain", (0.2, 0.3, 0.8), 0.05, 1)).reshape(-1, 3).mean(axis=0)
    assert all(s[0] > s[2] for s in seen.values()) and blue[2] > blue[0] + 40, (seen, blue)


def test_png_and_jpeg_images_load_and_cover_the_table(tmp_path):
    image = np.zeros((60, 80, 3), np.uint8)
    image[:] = (20, 40, 230)  # BGR: red
    cv2.imwrite(str(tmp_path / "desk.png"), image)
    cv2.imwrite(str(tmp_path / "desk.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    for name in ("desk.png", "desk.jpg"):
        rgb = load_image(tmp_path / name)
        assert rgb.shape == (60, 80, 3) and abs(int(rgb[30, 40, 0]) - 230) < 6
    seen = _table_pixels(TableLook("file", path=str(tmp_path / "desk.jpg"))).reshape(-1, 3).mean(axis=0)
    assert seen[0] > 2 * seen[1] and seen[0] > 2 * seen[2], seen



def test_an_image_whose_header_claims_too_many_pixels_is_named(tmp_path):
    ok, data = cv2.imencode(".png", np.zeros((20, 20, 3), np.uint8))
    png = bytearray(data.tobytes())
    png[16:24] = struct.pack(">II", 100000, 100000)            # IHDR width, height
    png[29:33] = struct.pack(">I", zlib.crc32(png[12:29]))     # the chunk's CRC over type and data
    (tmp_path / "huge.png").write_bytes(png)
    with pytest.raises(ValueError, match="huge.png: not a readable image"):
        load_image(tmp_path / "huge.png")

def _lwr(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "lwr_control.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_bad_scene_options_get_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("not an image\n")
    tiny = tmp_path / "tiny.png"
    cv2.imwrite(str(tiny), np.zeros((4, 4, 3), np.uint8))
    cases = [(["--table-texture", str(tmp_path / "notes.txt")], "notes.txt"),
             (["--table-texture", str(tmp_path / "missing.png")], "missing.png"),
             (["--table-texture", str(tiny)], "tiny.png"),
             (["--distractors", "5"], "--distractors"), (["--distractors", "-1"], "--distractors"),
             (["--camera-offset", "0.5", "0", "0", "0", "0", "0"], "--camera-offset")]
    for command in ("run", "perceive", "eval", "dataset generate"):
        for args, named in cases:
            code = main([*command.split(), "--out", str(tmp_path / "out"), *args] if command.startswith("d") else
                        [command, *args, *(["--out", str(tmp_path / "out")] if command == "run" else [])])
            lines = capsys.readouterr().err.strip().splitlines()
            assert code == 2 and len(lines) == 1 and named in lines[0] and f"lwr {command}:" in lines[0], (command, args, lines)
            assert not (tmp_path / "out").exists()
    with pytest.raises(SystemExit) as exc:
        main(["run", "--scene-seed", "random"])
    assert exc.value.code == 2 and "'random' is for lwr eval" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["run", "--distractors", "random"])
    assert exc.value.code == 2 and "--distractors" in capsys.readouterr().err


def test_distractors_lie_on_the_table_in_view_and_off_the_path():
    layout = Layout()
    lo = layout.region_point(-OUTSIDE_SPAN, -OUTSIDE_SPAN)
    hi = layout.region_point(1 + OUTSIDE_SPAN, 1 + OUTSIDE_SPAN)
    for seed in range(1, 16):
        scenery = draw_scenery(seed, layout, distractors=4)
        camera = scenery.camera()
        assert sorted(d.kind for d in scenery.distractors) == sorted(clutter.KINDS)
        for d in scenery.distractors:
            r = clutter.FOOTPRINT[d.kind]
            assert layout.on_table(d.x, d.y, margin=r)
            u, v = camera.project([d.x, d.y, 0.0])
            assert CROP_LEFT <= u < CROP_LEFT + CROP_SIZE and 0 <= v < CROP_SIZE
            gap = np.hypot(max(lo[0] - d.x, 0, d.x - hi[0]), max(lo[1] - d.y, 0, d.y - hi[1]))
            assert gap > r, (seed, d)  # outside the start region and its ring
            for point, clear in ((layout.home[:2], 0.1), (layout.goal[:2], 0.1), (layout.dustpan_center, 0.1),
                                 ((0.0, 0.0), 0.2), ((0.12, -0.22), 0.09)):  # the arm's base, the base marker
                assert np.hypot(d.x - point[0], d.y - point[1]) > r + clear, (seed, d, point)


def test_distractors_are_seen_and_change_no_physics(stack):
    scenery = draw_scenery(0, Layout(), distractors=4)
    world = stack.world("marker", scenery)
    bare = SweepWorld("marker")
    try:
        assert (world.physics.model.njnt, world.physics.model.nv) == (bare.physics.model.njnt, bare.physics.model.nv)
        extra = [g for g in range(world.physics.model.ngeom)
                 if world.physics.model.body(world.physics.model.geom_bodyid[g]).name.startswith("distractors/")]
        assert extra and all(world.physics.model.geom_contype[g] == 0 == world.physics.model.geom_conaffinity[g]
                             for g in extra)
        with_clutter, without = _frame(world, stack.q_home), _frame(bare, stack.q_home)
        for d in scenery.distractors:
            u, v = np.rint(world.project([d.x, d.y, clutter.HEIGHT[d.kind] / 2])).astype(int)
            patch = np.abs(with_clutter[v - 2:v + 3, u - 2:u + 3].astype(int) - without[v - 2:v + 3, u - 2:u + 3])
            assert patch.mean() > 20, d
    finally:
        bare.close()


def _marker_pixel(world, q_home) -> np.ndarray:
    """Where the marker is seen: the centroid of the pixels it changes, less its known bias."""
    diff = np.abs(_frame(world, q_home).astype(int) - _frame(world, q_home, with_trash=False)).sum(axis=2)
    rows, cols = np.nonzero(diff > 30)
    return np.array([cols.mean(), rows.mean()])


def test_an_offset_camera_moves_the_trash_where_project_says(stack):
    calibrated = stack.world("marker", Scenery())
    seen0 = _marker_pixel(calibrated, stack.q_home)
    top = [*START, 0.02]
    p0 = calibrated.project(top)
    offset = (0.015, -0.012, 0.01, 1.0, -1.5, 1.5)
    world = stack.world("marker", draw_scenery(0, Layout(), camera_offset=offset))
    assert world.camera.offset == offset and world.camera.calibrated() == Camera()
    seen, p = _marker_pixel(world, stack.q_home), world.project(top)
    assert np.linalg.norm(p - p0) > 15  # the offset moves the image
    assert np.linalg.norm((seen - seen0) - (p - p0)) < 1.0, (seen - seen0, p - p0)
    assert np.linalg.norm(seen - p) < 4.0


def test_image_effects_change_the_frame_reproducibly():
    frame = np.random.default_rng(0).integers(40, 200, (48, 64, 3), dtype=np.uint8)
    frame = cv2.GaussianBlur(frame, (0, 0), 2.0)
    pool = imaging.noise_pool(frame.shape, np.random.default_rng(3))
    effects = Effects(noise=3.0, blur=0.6, jpeg_quality=70, white_balance=(1.05, 1.0, 0.94))

    def expose(effects, seed):
        return imaging.expose(frame, effects, np.random.default_rng(seed), pool)

    a = expose(effects, 1)
    assert np.array_equal(a.delivered, expose(effects, 1).delivered)
    assert not np.array_equal(a.delivered, expose(effects, 2).delivered)
    assert a.rendered is frame and np.array_equal(imaging.develop(frame, effects, pool, a.noise_start), a.delivered)
    assert expose(Effects(), 1).delivered is frame and expose(Effects(blur=0.5), 1).noise_start is None
    for one in (Effects(noise=2.0), Effects(blur=0.5), Effects(jpeg_quality=60), Effects(white_balance=(1.05, 1, 1))):
        out = expose(one, 1).delivered
        assert out.shape == frame.shape and out.dtype == np.uint8 and 0.02 < np.abs(out.astype(int) - frame).mean() < 8, one
    noisy = imaging.add_noise(frame, 4.0, pool, 17).astype(int) - frame
    assert 3.0 < noisy.std() < 5.0
    with pytest.raises(ValueError, match="noise pool"):
        imaging.expose(frame, effects, np.random.default_rng(1), None)
    with pytest.raises(ValueError, match="JPEG quality"):
        Effects(jpeg_quality=0)


def test_random_scenes_are_one_per_episode_and_reproducible():
    options = SceneOptions(seed=None, distractors=1)
    seeds = [options.scene_seed(7, i) for i in range(5)]
    assert len(set(seeds)) == 5 and seeds == [options.scene_seed(7, i) for i in range(5)]
    assert seeds != [options.scene_seed(8, i) for i in range(5)]
    assert options.scenery(Layout(), 7, 2) == draw_scenery(seeds[2], Layout(), distractors=1)
    assert SceneOptions(seed=3).scenery(Layout(), 7, 2) == draw_scenery(3, Layout())
    assert options.as_dict()["scene_seed"] == "random"
    # --distractors random: 0 to 4 with each scene, drawn from its seed
    counts = [len(SceneOptions(seed=None, distractors=None).scenery(Layout(), 7, i).distractors) for i in range(12)]
    assert set(counts) <= set(range(5)) and len(set(counts)) >= 3
    assert counts == [len(SceneOptions(seed=None, distractors=None).scenery(Layout(), 7, i).distractors) for i in range(12)]
    assert SceneOptions(distractors=None).as_dict()["distractors"] == "random"


def test_lwr_run_in_a_drawn_scene_writes_the_scenery(tmp_path):
    out = tmp_path / "run"
    r = _lwr("run", "--scene-seed", "3", "--distractors", "2", "--json", "--policy", "teacher", "--duration", "0.5",
             "--no-video", "--out", str(out), timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenery"] == json.loads(json.dumps(draw_scenery(3, Layout(), distractors=2).as_dict()))
    assert json.loads(r.stdout)["scenery"]["seed"] == 3


def test_dataset_motions_record_their_scene_and_cover_and_other_scene_settings_are_refused(tmp_path):
    from lwr_control.config import SweepConfig
    from lwr_control.tools.datasets import generate

    config = SweepConfig(duration=0.2, video=False)
    scene = SceneOptions(seed=None, distractors=1)
    generate(tmp_path, 2, "marker", seed=5, config=config, workers=1, scene=scene)
    sidecars = [json.loads((tmp_path / f"motion_00{i}" / "motion.json").read_text()) for i in range(2)]
    for i, sidecar in enumerate(sidecars):
        assert sidecar["scenery"] == json.loads(json.dumps(scene.scenery(Layout(), 5, i).as_dict()))
        assert set(sidecar["cover"]) == {"left", "top", "width", "height", "colour"}
    assert sidecars[0]["scenery"]["seed"] != sidecars[1]["scenery"]["seed"]
    assert sidecars[0]["camera"]["offset"] == sidecars[0]["scenery"]["camera_offset"]
    with pytest.raises(ValueError, match="scene"):
        generate(tmp_path, 2, "marker", seed=5, config=config, workers=1, scene=SceneOptions(seed=None, distractors=2))


def test_eval_episodes_carry_their_scenes_to_the_workers():
    from lwr_control.config import SweepConfig
    from lwr_control.tools.evaluation import draw_episodes, evaluate

    scene = SceneOptions(seed=None, camera_offset=(0.01, 0, 0, 0, 0, 1.0))
    specs = draw_episodes(2, 3, ["marker"], "inside", Layout(), scene=scene)
    assert pickle.loads(pickle.dumps(specs)) == specs  # what a worker process receives
    result = evaluate("straight", 2, seed=3, objects=["marker"], config=SweepConfig(duration=0.2, video=False),
                      workers=1, scene=scene)
    assert result["scene"]["scene_seed"] == "random"
    for i, record in enumerate(result["episodes"]):
        assert record["scenery"] == scene.scenery(Layout(), 3, i).as_dict()
        assert record["scenery"]["camera_offset"] == [0.01, 0, 0, 0, 0, 1.0]
