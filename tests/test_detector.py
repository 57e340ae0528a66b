"""The sort task's object detector: one map per kind with presence, its training, its files."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from lwr_control import cli
from lwr_control.world.camera import Camera
from perception.detection import DetectorPredictor, load_detector
from perception.detector import ObjectDetector
from perception.grid import map_to_normalized
from perception.training.detector import (read_detector_data, soft_targets, train_detector,
                                          write_detector_data)
from perception.weights import load_npz, save_npz

SIZE = 32
COLOURS = {"red": (220, 30, 30), "blue": (30, 40, 220)}


def _squares(n_frames: int, seed: int) -> dict:
    """Grey views with a red and a blue 3x3 square, each in view or not: a problem a working
    detector learns in a few epochs and a broken one does not."""
    rng = np.random.default_rng(seed)
    views = np.full((n_frames, SIZE, SIZE, 3), 128, dtype=np.uint8)
    positions = np.zeros((n_frames, 2, 2), dtype=np.float32)
    present = rng.uniform(size=(n_frames, 2)) < 0.7
    for i in range(n_frames):
        for k, colour in enumerate(COLOURS.values()):
            if present[i, k]:
                r, c = rng.integers(2, SIZE - 2, size=2)
                views[i, r - 1:r + 2, c - 1:c + 2] = colour
                positions[i, k] = map_to_normalized(np.array([c, r]), SIZE)
    return {"views": views, "positions": positions, "present": present,
            "episode": np.arange(n_frames) // 40, "kinds": np.array(list(COLOURS)), "cover": None}


def test_locate_gives_every_kind_a_position_confidence_and_presence():
    model = ObjectDetector(("a", "b", "c"), input_size=24)
    positions, confidence, present = model.locate(torch.zeros(2, 3, 24, 24), window=5)
    assert positions.shape == (2, 3, 2) and confidence.shape == (2, 3) and present.shape == (2, 3)
    assert torch.all((present > 0) & (present < 1)) and torch.all((confidence > 0) & (confidence <= 1))
    with pytest.raises(ValueError, match="distinct"):
        ObjectDetector(("a", "a"))


def test_soft_targets_put_the_mass_on_the_label_or_on_absent():
    positions = torch.tensor([[[0.1, -0.2], [0.0, 0.0]]])
    present = torch.tensor([[True, False]])
    t = soft_targets(positions, present, 16)
    assert t.shape == (1, 2, 16 * 16 + 1)
    assert torch.allclose(t.sum(-1), torch.ones(1, 2))
    assert t[0, 1, -1] == 1.0 and t[0, 0, -1] == 0.0
    nu = map_to_normalized(np.arange(16), 16)
    peak = int(t[0, 0, :-1].argmax())
    assert abs(nu[peak % 16] - 0.1) <= 1 / 16 and abs(nu[peak // 16] + 0.2) <= 1 / 16


def test_training_learns_where_each_kind_is_and_whether_it_is_there(tmp_path):
    data = _squares(400, seed=0)
    result = train_detector(data, tmp_path / "d.npz", epochs=6, batch=32, lr=1e-2, seed=0, log=lambda line: None)
    v = result["validation"]
    assert v["presence_accuracy"] > 0.95, v
    # one map pixel of a 32x32 map is 6.25 pixels of a 200x200 frame
    assert v["position_error_px_median"] < 3.0 and v["in_right_map"] > 0.9, v
    assert result["history"][-1]["loss"] < result["history"][0]["loss"]


def test_training_resumes_from_its_checkpoint_to_the_same_weights(tmp_path):
    data = _squares(200, seed=1)
    whole = train_detector(data, tmp_path / "a.npz", epochs=2, batch=32, seed=3, log=lambda line: None)
    train_detector(data, tmp_path / "b.npz", epochs=1, batch=32, seed=3, log=lambda line: None)
    # the second run's checkpoint of 1 epoch is renamed as if a 2-epoch run had been cut off after it
    ckpt = torch.load(tmp_path / "b.npz.ckpt", weights_only=True)
    ckpt["config"]["epochs"] = 2
    torch.save(ckpt, tmp_path / "b.npz.ckpt")
    resumed = train_detector(data, tmp_path / "b.npz", epochs=2, batch=32, seed=3, log=lambda line: None)
    assert len(resumed["history"]) == 2
    a, b = load_npz(tmp_path / "a.npz"), load_npz(tmp_path / "b.npz")
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.allclose(x, y, atol=1e-6), name
    assert whole["validation"]["presence_accuracy"] == pytest.approx(resumed["validation"]["presence_accuracy"])
    # other frames of the same count: not a resume of this checkpoint (it used to pass as finished)
    with pytest.raises(ValueError, match=r"b.npz.ckpt: written with other settings \(data_sha256 \w+, not \w+\)"):
        train_detector(_squares(200, seed=2), tmp_path / "b.npz", epochs=2, batch=32, seed=3, log=lambda line: None)


def test_episodes_numbered_past_every_held_out_one_still_hold_one_out(tmp_path):
    data = _squares(80, seed=5)
    data["episode"] = np.where(np.arange(80) < 40, 0, 10)   # no episode 9, 19, ...: the last is held out
    result = train_detector(data, tmp_path / "d.npz", epochs=1, batch=32, seed=0, log=lambda line: None)
    assert result["validation_frames"] == 40


def test_weights_and_data_round_trip(tmp_path):
    model = ObjectDetector(("paper_ball", "sponge"), input_size=SIZE, seed=4)
    save_npz(model, tmp_path / "w.npz")
    predictor = load_detector(tmp_path / "w.npz")
    view = np.random.default_rng(0).integers(0, 256, size=(SIZE, SIZE, 3), dtype=np.uint8)
    detections = predictor.detect_view(view)
    direct = DetectorPredictor(model).detect_view(view)
    assert [d.kind for d in detections] == ["paper_ball", "sponge"]
    for d, e in zip(detections, direct):
        assert np.allclose(d.position, e.position) and d.present == pytest.approx(e.present)
    data = _squares(20, seed=2)
    write_detector_data(tmp_path / "data.npz", data)
    back = read_detector_data(tmp_path / "data.npz")
    assert np.array_equal(back["views"], data["views"]) and back["cover"] is None
    assert list(back["kinds"]) == list(COLOURS)


def test_bad_files_are_one_line_errors(tmp_path):
    np.savez(tmp_path / "other.npz", views=np.zeros(3))
    with pytest.raises(ValueError, match=r"other.npz: not detector data \(no positions"):
        read_detector_data(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a readable detector data file"):
        read_detector_data(tmp_path / "junk.npz")
    with pytest.raises(ValueError, match="detector weights not found"):
        load_detector(tmp_path / "missing.npz")
    write_detector_data(tmp_path / "data.npz", _squares(20, seed=2))   # compressed: a flipped byte fails in zlib
    raw = bytearray((tmp_path / "data.npz").read_bytes())
    for k, at in enumerate(np.random.default_rng(3).integers(200, len(raw) - 200, size=8)):
        bad = bytearray(raw)
        bad[at] ^= 0xFF
        (tmp_path / f"flipped{k}.npz").write_bytes(bytes(bad))
        try:
            read_detector_data(tmp_path / f"flipped{k}.npz")
        except ValueError as exc:
            assert f"flipped{k}.npz" in str(exc) and "\n" not in str(exc)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["positions"].__setitem__((3, 1, 0), np.nan), r"frame 3: the position of blue is \[nan, "),
    (lambda d: (d["present"].__setitem__((5, 0), True), d["positions"].__setitem__((5, 0), (1.5, 0.0))),
     r"frame 5: the position of red is \[1.5, 0.0\], not a point in the view"),
    (lambda d: d.__setitem__("kinds", np.array(["red", "red"])), r"'kinds' must be distinct object names"),
    (lambda d: d.__setitem__("episode", d["episode"] + 0.5), r"'episode' must hold integers"),
    (lambda d: d.__setitem__("kinds", np.array("red")), r"kinds hold\(s\) one value, not one per frame or kind"),
    (lambda d: d.__setitem__("positions", d["positions"].astype(str)), r"'positions' must hold numbers"),
])
def test_hand_edited_labels_that_cannot_be_learned_are_named(tmp_path, edit, message):
    data = _squares(20, seed=2)
    edit(data)
    write_detector_data(tmp_path / "data.npz", data)
    with pytest.raises(ValueError, match=message):
        read_detector_data(tmp_path / "data.npz")


def test_training_on_kinds_no_class_holds_is_refused_before_it_starts(tmp_path, capsys):
    data = _squares(20, seed=2)   # kinds red and blue: no trash object
    write_detector_data(tmp_path / "data.npz", data)
    rc = cli.main(["sort-detector", "train", "--data", str(tmp_path / "data.npz"), "--out", str(tmp_path / "w.npz")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "data.npz: its kinds red, blue are in no [sort] class" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.npz"]


def test_a_pixel_goes_back_to_the_table_point_it_shows():
    camera = Camera().calibrated()
    rng = np.random.default_rng(0)
    for _ in range(20):
        point = np.array([*rng.uniform([0.3, -0.4], [0.8, 0.4]), rng.uniform(0.0, 0.05)])
        assert np.allclose(camera.table_point(camera.project(point), point[2]), point[:2], atol=1e-9)


def test_a_training_that_diverges_stops_before_it_writes_weights(tmp_path, monkeypatch):
    import perception.training.detector as training

    monkeypatch.setattr(training, "detector_loss", lambda *a: torch.tensor(float("nan"), requires_grad=True))
    with pytest.raises(ValueError, match=r"detector training diverged: loss nan in epoch 1, batch 1; try a smaller --lr"):
        train_detector(_squares(80, seed=1), tmp_path / "w.npz", 1, 16, 1e-2, 0)
    assert not (tmp_path / "w.npz").exists() and not (tmp_path / "w.npz.ckpt").exists()


def test_data_of_one_episode_is_refused_in_one_line_before_the_bar(tmp_path, capsys):
    data = _squares(20, seed=2)
    data["episode"] = np.zeros(20, dtype=int)   # all held out: nothing left to train on
    data["kinds"] = np.array(["sponge", "marker"])
    write_detector_data(tmp_path / "one.npz", data)
    rc = cli.main(["sort-detector", "train", "--data", str(tmp_path / "one.npz"), "--out", str(tmp_path / "w.npz")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.endswith("needs frames of at least two episodes (one is held out)") and "\n" not in err, err
