"""The object gallery and the "gallery" augmentation: crops rendered and read, the marker removed,
gallery crops pasted where the label says, a tiny training with them."""
import json
import shutil

import cv2
import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.world.sim import SweepWorld
from perception.augment import paste, remove_objects
from perception.coords import CROP_LEFT, CROP_SIZE, to_normalized
from perception.dataset import MotionWriter, read_dataset
from perception.gallery import cut_rgba, gallery_identity, read_gallery, rgba_to_crop
from perception.grid import normalized_to_map
from perception.preprocess import preprocess
from perception.training.cnn import train
from perception.training.cnn_config import TrainConfig
from perception.training.data import FrameDataset
from perception.training.paste import gallery_augmentation

SIZE = 32
TINY = {"input_size": SIZE, "batch_size": 4, "fc_epochs": 1, "conv_epochs": 1, "end_to_end_epochs": 1,
        "frame_stride": 1, "n_validation": 1, "seed": 3, "threads": 1}


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    out = tmp_path_factory.mktemp("gallery") / "g"
    assert main(["gallery", "make", "--out", str(out), "--objects", "sponge,marker", "--per-object", "3",
                 "--seed", "4", "--json"]) == 0
    return out


def as_map(frame, size=96):
    return np.rint(preprocess(frame, size) * 128 + 128).astype(np.uint8)


@pytest.fixture(scope="module")
def marker_views():
    """Two renders of the marker: (frame map, background map, normalized label) each, at 96x96."""
    world = SweepWorld("marker")
    views = []
    for a, b, yaw in ((0.2, 0.3, 0.5), (0.8, 0.7, 2.0)):
        world.reset(np.zeros(7), world.layout.region_point(a, b), yaw)
        views.append((as_map(world.render()), as_map(world.render(with_trash=False)),
                      to_normalized(world.project(world.trash_position()))))
    world.close()
    return views


def test_gallery_make_writes_rgba_crops_whose_alpha_covers_the_object(gallery, capsys):
    manifest = json.loads((gallery / "gallery.json").read_text())
    assert manifest["objects"] == {"sponge": 3, "marker": 3} and manifest["seed"] == 4
    assert manifest["view_pixels"] == CROP_SIZE
    for name in ("sponge", "marker"):
        files = sorted((gallery / name).iterdir())
        assert [p.name for p in files] == ["0.png", "1.png", "2.png"]
        for path in files:
            image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            assert image.ndim == 3 and image.shape[2] == 4
            alpha = image[..., 3] > 0
            assert 0.3 < alpha.mean() < 1.0          # the object, and a transparent surround
            x, y = manifest["centres"][f"{name}/{path.name}"]
            assert 0 <= x < image.shape[1] and 0 <= y < image.shape[0]
    crops = read_gallery(gallery, 96)
    assert len(crops) == 6 * 25 and all(c.mask.sum() >= 6 for c in crops)   # 25 grid phases; >= 2x3 map pixels at 96x96
    # an earlier gallery is not replaced unasked
    capsys.readouterr()
    assert main(["gallery", "make", "--out", str(gallery), "--objects", "sponge", "--per-object", "1"]) == 2
    assert "--overwrite" in capsys.readouterr().err


def test_an_overwrite_that_fails_keeps_the_earlier_gallery(tmp_path, monkeypatch):
    from lwr_control.tools import gallery as making

    out = tmp_path / "g"
    making.make_gallery(out, ["marker", "sponge"], per_object=1, seed=0)
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))

    def failing(name, count, lights, rng):
        raise RuntimeError(f"gallery: no clear view of {name} in 40 draws")

    monkeypatch.setattr(making, "_crops", failing)
    with pytest.raises(RuntimeError):
        making.make_gallery(out, ["marker"], per_object=1, seed=1, overwrite=True)
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*") if ".gallery.partial" not in str(p)) == before
    monkeypatch.undo()
    making.make_gallery(out, ["marker"], per_object=1, seed=1, overwrite=True)   # the sponge's crops are gone
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["gallery.json", "marker"]


def _rgba(shape=(20, 20), alpha=255):
    image = np.zeros((*shape, 4), np.uint8)
    image[..., :3] = 200
    image[5:15, 5:15, 3] = alpha
    return image


MANIFESTS = {"bad_json": "{not json", "bad_scale": '{"view_pixels": -3}', "tiny_scale": '{"view_pixels": 1e-6}',
             "huge_scale": '{"view_pixels": 1' + "0" * 400 + "}",
             "huge_centre": '{"centres": {"sponge/0.png": [1' + "0" * 400 + ", 1]}}"}


@pytest.mark.parametrize("case", ["empty", "not_an_image", "no_alpha", "empty_alpha", *MANIFESTS])
def test_read_gallery_rejects_bad_input_naming_the_file(tmp_path, case):
    folder = tmp_path / "sponge"
    folder.mkdir()
    bad = folder / "1.png"
    cv2.imwrite(str(folder / "0.png"), _rgba())
    if case == "empty":
        (folder / "0.png").unlink()
        bad = tmp_path
    elif case == "not_an_image":
        bad.write_text("not a picture")
    elif case == "no_alpha":
        cv2.imwrite(str(bad), _rgba()[..., :3])
    elif case == "empty_alpha":
        cv2.imwrite(str(bad), _rgba(alpha=0))
    else:
        bad = tmp_path / "gallery.json"
        bad.write_text(MANIFESTS[case])
    with pytest.raises(ValueError, match=str(bad)) as error:
        read_gallery(tmp_path, 96)
    assert "\n" not in str(error.value)


def test_a_photograph_without_a_manifest_is_read_at_the_cameras_scale_centred_on_its_alpha(tmp_path):
    (tmp_path / "cup").mkdir()
    cv2.imwrite(str(tmp_path / "cup" / "photo.png"), _rgba((40, 40)))   # a 10x10 object at 480 pixels a view
    crops = read_gallery(tmp_path, 96)
    assert len(crops) == 25                                              # 5 x 5 phases of the map's grid
    crop = crops[0]
    assert crop.mask.shape == (8, 8) and crop.mask.sum() == 4            # 10 pixels -> 2 at 96 / 480
    assert np.allclose(crop.centre, (1.5, 1.5))                          # (9.5 + 0.5) / 5 - 0.5
    assert np.allclose(crops[1].centre, (1.7, 1.5))                      # one source pixel on
    assert np.allclose(crops[1].alpha[1, :5], (0, 0.8, 1, 0.2, 0))       # its columns cover 4, 5 and 1 of 5
    assert np.all(crop.pixels[:, crop.mask] == 200)                      # no bleed of the transparent surround
    identity = gallery_identity(tmp_path)
    assert identity["objects"] == {"cup": 1}
    (tmp_path / "gallery.json").write_text('{"view_pixels": 240}')      # cut at half the camera's resolution
    crop = read_gallery(tmp_path, 96)[0]
    assert crop.mask.sum() == 16 and gallery_identity(tmp_path)["sha256"] != identity["sha256"]


def _marker_pixels(image, background, label, size=96):
    """Pixels within 6 map pixels of the label that differ from the background by more than 30 levels."""
    c, r = np.rint(normalized_to_map(label, size)).astype(int)
    window = (slice(None), slice(r - 6, r + 7), slice(c - 6, c + 7))
    return int((np.abs(image[window].astype(int) - background[window]).max(axis=0) > 30).sum())


def test_the_marker_is_removed_by_its_background_or_by_inpainting(marker_views, tmp_path):
    for frame, background, label in marker_views:
        before = _marker_pixels(frame, background, label)
        after = _marker_pixels(remove_objects(frame[None], label[None], 9.0)[0], background, label)
        assert before >= 10 and after <= before // 10
    # the augmentation takes the frames without the marker where they are recorded, else inpaints
    for backgrounds in (True, False):
        data = FrameDataset(read_dataset(_write_marker_set(tmp_path / str(backgrounds), backgrounds, 1, 3)), 96,
                            backgrounds=backgrounds)
        clean = gallery_augmentation(data, TrainConfig(augment="gallery", gallery="g"), [_a_crop()]).backgrounds
        clean = np.asarray(clean)   # a store of maps (perception/training/frame_store.py)
        for k in range(len(data)):
            table = np.full_like(clean[k], 128)
            marker = _marker_pixels(data.images[k].numpy(), table, data.position[k].numpy())
            assert marker >= 10 and _marker_pixels(clean[k], table, data.position[k].numpy()) <= marker // 10


def _a_crop():
    return rgba_to_crop(_rgba(), (9.5, 9.5), 0.2)


def test_a_pasted_gallery_crop_lands_where_the_label_says(marker_views):
    world = SweepWorld("marker")
    world.reset(np.zeros(7), world.layout.region_point(0.8, 0.7), 2.0)
    view = slice(CROP_LEFT, CROP_LEFT + CROP_SIZE)
    uv = world.project(world.trash_position())
    rgba, centre = cut_rgba(world.render()[:, view], world.render(with_trash=False)[:, view], uv - (CROP_LEFT, 0))
    world.close()
    crop = rgba_to_crop(rgba, centre, 96 / CROP_SIZE)
    # pasted on the marker-less map at the label of the same pose: it covers what the render shows there
    frame, background, label = marker_views[1]
    composite, at = paste(background, crop, normalized_to_map(label, 96))
    assert np.abs(at - normalized_to_map(label, 96)).max() <= 0.5
    shown = np.abs(frame.astype(int) - background).max(axis=0) > 12
    pasted = np.abs(composite.astype(int) - background).max(axis=0) > 12
    assert (shown & pasted).sum() / (shown | pasted).sum() > 0.7


def _write_marker_set(root, backgrounds=True, n_motions=2, n_frames=4):
    """Motions of a dark-and-white checker square on a grey table (the marker's look), each frame also without it."""
    root.mkdir(parents=True, exist_ok=True)
    checker = np.kron(np.array([[0, 1], [1, 0]]), np.ones((10, 10)))[..., None] * 240 + 8
    for k in range(n_motions):
        writer = MotionWriter(root, f"motion_{k:02d}")
        pixels = []
        for i in range(n_frames):
            s = 1.0 - i / (n_frames - 1)
            left, top = 300 + 40 * k + 20 * i, 180 + 30 * k
            table = np.full((480, 640, 3), 128, np.uint8)
            image = table.copy()
            image[top:top + 20, left:left + 20] = checker.astype(np.uint8)
            pixels.append((left + 9.5, top + 9.5))
            nu, nv = to_normalized(np.array(pixels[-1]))
            row = np.concatenate([[s], np.zeros(7), [0.5, 0.1, 0.4, 0.2], [s * nu, s * nv, 0.1 * k]])
            writer.add(image, row, background=table if backgrounds else None)
        writer.close({"trash_pixels": pixels})
    return root


def _flags(settings):
    return [x for k, v in settings.items() for x in (f"--{k.replace('_', '-')}", str(v))]


def test_a_tiny_training_with_the_gallery_runs_and_another_gallery_is_refused(gallery, tmp_path, capsys):
    data = _write_marker_set(tmp_path / "data", backgrounds=False)
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["train", "--data", str(data), "--out", str(out), "--augment", "gallery", "--gallery", str(gallery),
                 *_flags(TINY), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["samples"]["crops"] == 6 * 25 and report["config"]["augment"] == "gallery"   # 25 grid phases each
    assert all(report["stages"][s]["epochs"] == 1 for s in ("fc", "conv", "end_to_end"))
    assert json.loads((out / "training.json").read_text())["gallery"] == gallery_identity(gallery)
    # the same training with another gallery's crops is refused (a resume would mix them)
    other = shutil.copytree(gallery, tmp_path / "other")
    (other / "marker" / "2.png").unlink()
    with pytest.raises(ValueError, match="other settings .*gallery"):
        train(data, out, TrainConfig(**TINY, augment="gallery", gallery=str(other)), progress=False)


@pytest.mark.parametrize("flags, message", [(["--augment", "gallery"], "--augment gallery needs --gallery"),
                                            (["--gallery", "g"], "--gallery is used only with --augment gallery")])
def test_the_gallery_options_go_together(tmp_path, capsys, flags, message):
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "o"), *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not (tmp_path / "o").exists()


@pytest.mark.parametrize("settings", [{"augment": "gallery"}, {"augment": "paste", "gallery": "g"},
                                      {"augment": "gallery", "gallery": ""}, {"marker_radius_px": 0.0}])
def test_the_gallery_settings_are_validated(settings):
    with pytest.raises(ValueError, match="TrainConfig.(gallery|marker_radius_px)"):
        TrainConfig(**settings)


def test_gallery_make_refuses_an_unknown_object_before_writing(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:   # argparse's check of --objects
        main(["gallery", "make", "--out", str(tmp_path / "g"), "--objects", "sponge,spoon"])
    assert exc.value.code == 2
    assert "argument --objects: unknown object 'spoon'" in capsys.readouterr().err and not (tmp_path / "g").exists()


def test_a_pasted_crop_blends_its_edge_as_the_frame_s_map_averages_it():
    """An object on a table at 480 pixels a view, averaged to the map, against its gallery crop pasted on
    the averaged table: the crop's alpha makes the edge pixels the same mix of object and table."""
    table = np.broadcast_to(np.array([90, 120, 150], np.uint8), (480, 480, 3)).copy()
    frame = table.copy()
    frame[203:241, 117:151] = (230, 60, 20)   # edges off the 5-pixel grid of 480 -> 96
    rgba, centre = cut_rgba(frame, table, (133.5, 221.5))
    crop = rgba_to_crop(rgba, centre, 96 / 480, phase=(117 % 5, 203 % 5))   # where the frame's grid has it
    assert ((crop.alpha > 0) & (crop.alpha < 1)).any()
    small = [cv2.resize(x, (96, 96), interpolation=cv2.INTER_AREA).transpose(2, 0, 1) for x in (frame, table)]
    at = (np.array([133.5, 221.5]) + 0.5) / 5 - 0.5
    composite, label = paste(small[1], crop, at)
    assert np.allclose(label, at) and np.abs(composite.astype(int) - small[0]).max() <= 1
    hard = type(crop)(crop.pixels, crop.mask, crop.centre)   # without the alpha: the mask's hard edge
    assert np.abs(paste(small[1], hard, at)[0].astype(int) - small[0]).max() > 40


def test_gallery_pastes_take_a_seeded_gain_and_none_without_jitter():
    from perception.augment import Paster

    crop = _a_crop()
    backgrounds = np.full((6, 3, 32, 32), 50, np.uint8)
    plain = Paster([crop], 32).batch(backgrounds, np.random.default_rng(1))
    assert np.array_equal(plain[0], Paster([crop], 32, gain_jitter=0.0).batch(backgrounds, np.random.default_rng(1))[0])
    jittered, labels = Paster([crop], 32, gain_jitter=0.3).batch(backgrounds, np.random.default_rng(1))
    assert np.array_equal(jittered, Paster([crop], 32, gain_jitter=0.3).batch(backgrounds, np.random.default_rng(1))[0])
    at = np.rint(normalized_to_map(labels, 32)).astype(int)
    values = np.array([jittered[k, :, at[k, 1], at[k, 0]] for k in range(6)]) / 200.0   # the crop is 200 grey
    assert 0.6 <= values.min() and values.max() <= 1.4 and values.std() > 0.02
    with pytest.raises(ValueError, match="gain_jitter"):
        Paster([crop], 32, gain_jitter=1.0)


def test_the_gallery_s_end_to_end_batches_carry_crops_at_random_places_for_the_position_term(tmp_path):
    """Crops at the marker's place sit in front of the blade; the position term also sees them anywhere."""
    import torch

    from perception.training.cnn import CNNStages
    from perception.training.paste import PasteAugmentation

    data = FrameDataset(read_dataset(_write_marker_set(tmp_path / "m", True, 1, 4)), 96, backgrounds=True)
    index = torch.arange(len(data))
    augmentation = gallery_augmentation(data, TrainConfig(augment="gallery", gallery="g"), [_a_crop()])
    rng = augmentation.rng("end_to_end", 0)
    b = augmentation.apply(data.batch(index, images=False), index, "end_to_end", rng, "cpu")
    assert torch.allclose(b["position"], data.position[index], atol=1.0 / 96)   # at the marker, to a map pixel
    assert b["free_images"].shape == b["images"].shape
    assert (b["free_position"] - b["position"]).abs().max() > 0.05
    assert (b["free_position"].abs() <= 0.8 + 1e-6).all()                       # inside the paste margin
    # the loss takes its position term from them, not from the crops at the marker's place
    from perception.models import ThesisCNN

    stages = CNNStages(ThesisCNN(96), TrainConfig(augment="gallery", gallery="g", input_size=96), None, augmentation)
    with torch.no_grad():
        loss = stages.loss("end_to_end", b)
        assert stages.loss("end_to_end", {**b, "free_position": b["free_position"] + 0.3}) != loss
        assert stages.loss("end_to_end", {**b, "position": b["position"] + 0.3}) == loss
    pasted = PasteAugmentation(data, TrainConfig(augment="paste"))
    assert "free_images" not in pasted.apply(data.batch(index, images=False), index, "end_to_end", rng, "cpu")


def test_gallery_crops_lit_as_drawn_scenes(gallery, tmp_path):
    """--lights scenes: each crop in a scene of its own (table, lights), the same poses' draws seeded."""
    out = tmp_path / "scenes"
    assert main(["gallery", "make", "--out", str(out), "--objects", "sponge", "--per-object", "3", "--seed", "4",
                 "--lights", "scenes", "--json"]) == 0
    manifest = json.loads((out / "gallery.json").read_text())
    assert manifest["lights"] == "scenes" and json.loads((gallery / "gallery.json").read_text())["lights"] == "gallery"
    lit = [cv2.imread(str(out / "sponge" / f"{k}.png"), cv2.IMREAD_UNCHANGED) for k in range(3)]
    plain = [cv2.imread(str(gallery / "sponge" / f"{k}.png"), cv2.IMREAD_UNCHANGED) for k in range(3)]
    means = [img[..., :3][img[..., 3] > 0].mean() for img in lit]
    assert max(means) - min(means) > 3 and all(a.shape != b.shape or not np.array_equal(a, b) for a, b in zip(lit, plain))
    again = tmp_path / "again"
    assert main(["gallery", "make", "--out", str(again), "--objects", "sponge", "--per-object", "3", "--seed", "4",
                 "--lights", "scenes"]) == 0
    assert all((again / "sponge" / f"{k}.png").read_bytes() == (out / "sponge" / f"{k}.png").read_bytes() for k in range(3))
