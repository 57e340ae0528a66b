"""perception.training.cnn: config, split, resumable three-stage training on a tiny synthetic set."""
import json

import numpy as np
import pytest
import torch

from perception.coords import to_normalized
from perception.dataset import MotionWriter, read_dataset
from perception.grid import coordinate_grid
from perception.training.cnn import heatmap_loss, train
from perception.training.cnn_config import STAGES, TrainConfig
from perception.training.data import FrameDataset, validation_split
from perception.weights import load_npz

N_MOTIONS, N_FRAMES, SQUARE = 6, 8, 40


def _forcing(s, nu, nv, k):
    return np.array([np.sin(np.pi * s) * (0.5 + nu) + 0.2 * k, s * nv - 0.1 * k, np.cos(s) * (1 + 0.3 * nu)])


def _write_dataset(root, n_motions=N_MOTIONS, n_frames=N_FRAMES, seed=0, cover=None):
    rng = np.random.default_rng(seed)
    for k in range(n_motions):
        start = np.array([230.0 + 60 * k, 120.0 + 30 * k])
        step = rng.uniform(-8, 8, size=2)
        writer = MotionWriter(root, f"motion_{k:02d}")
        pixels = []
        for i in range(n_frames):
            s = 1.0 - i / (n_frames - 1)
            u, v = start + i * step
            image = np.full((480, 640, 3), 60, np.uint8)
            image += rng.integers(0, 20, size=image.shape, dtype=np.uint8)
            left, top = round(u - SQUARE / 2), round(v - SQUARE / 2)
            image[top:top + SQUARE, left:left + SQUARE] = 250
            # centre of the filled pixels left..left+SQUARE-1
            centre = (left + (SQUARE - 1) / 2, top + (SQUARE - 1) / 2)
            pixels.append(centre)
            nu, nv = to_normalized(np.array(centre))
            row = np.concatenate([[s], np.zeros(7), [0.5, 0.1, 0.4, 0.2], _forcing(s, nu, nv, k)])
            writer.add(image, row)
        writer.close({"trash_pixels": pixels, **({"cover": cover} if cover else {})})
    return root


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return _write_dataset(tmp_path_factory.mktemp("tiny_set"))


TINY = {"input_size": 32, "batch_size": 8, "fc_epochs": 1, "conv_epochs": 1, "end_to_end_epochs": 1,
        "frame_stride": 1, "n_validation": 2, "seed": 3, "threads": 1}


def test_config_defaults_and_thesis():
    c = TrainConfig()
    assert (c.input_size, c.batch_size, c.frame_stride, c.n_validation, c.threads) == (96, 32, 2, 5, 2)
    t = TrainConfig.thesis()
    assert (t.input_size, t.batch_size, t.frame_stride) == (200, 100, 1)
    # the thesis' losses alone; the CPU default adds the heatmap and end-to-end position terms
    assert (t.heatmap_weight, t.end_to_end_position_weight) == (0.0, 0.0)
    assert (c.heatmap_weight, c.end_to_end_position_weight) == (0.01, 10.0)
    # Table 2.3 schedules
    assert [t.learning_rate("fc", e) for e in (0, 19, 20, 39, 40, 100)] == [0.01, 0.01, 0.001, 0.001, 1e-4, 1e-4]
    assert [t.learning_rate("conv", e) for e in (0, 2, 3, 6, 9, 12, 30)] == [1e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4,
                                                                            1e-4, 1e-4]
    assert t.learning_rate("end_to_end", 3) == 5e-4


@pytest.mark.parametrize("name, value", [("input_size", 4), ("batch_size", 0), ("conv_epochs", -1),
                                         ("fc_lrs", ()), ("fc_lrs", (0.01, -1.0)), ("frame_stride", 0),
                                         ("n_validation", 0), ("threads", 0), ("conv_lr", 0.0),
                                         ("conv_lr_min", 0.01), ("seed", -1), ("conv3_init", "zeros"),
                                         ("device", "no-such-device"), ("batch_size", 2.5),
                                         ("heatmap_weight", -0.1), ("heatmap_sigma_px", 0.0),
                                         ("end_to_end_position_weight", float("nan"))])
def test_config_validation_names_field(name, value):
    with pytest.raises(ValueError, match=f"TrainConfig.{name}"):
        TrainConfig(**{name: value})


def test_config_is_frozen():
    from dataclasses import FrozenInstanceError
    with pytest.raises(FrozenInstanceError):
        TrainConfig().batch_size = 3


def test_validation_split_spreads_over_shapes():
    s = np.linspace(1, 0, 50)
    # 50 motions whose forcing terms differ by an amplitude a: the split must spread over a
    amplitudes = np.random.default_rng(0).permutation(50) / 49
    curves = [np.stack([a * np.sin(np.pi * s), -a * s, 2 * a * s ** 2], axis=1) for a in amplitudes]
    val = validation_split(curves, 5)
    assert val == validation_split(curves, 5) and len(set(val)) == 5
    # ordered by amplitude, the motions at ranks 5, 15, ..., 45: neither extreme left out of training
    assert sorted(np.round(amplitudes[val] * 49).astype(int)) == [5, 15, 25, 35, 45]
    with pytest.raises(ValueError):
        validation_split(curves[:3], 3)


def test_split_disjoint_and_dataset_labels(data_dir):
    motions = read_dataset(data_dir)
    val = validation_split([m.forcing for m in motions], 2)
    assert val == validation_split([m.forcing for m in read_dataset(data_dir)], 2)
    train_idx = [i for i in range(len(motions)) if i not in val]
    assert set(train_idx).isdisjoint(val) and len(train_idx) + len(val) == len(motions)
    ds = FrameDataset([motions[i] for i in train_idx], 32, frame_stride=2)
    assert len(ds) == len(train_idx) * N_FRAMES // 2
    assert ds.images.dtype == torch.uint8 and ds.images.shape[1:] == (3, 32, 32)
    m0 = motions[train_idx[0]]
    np.testing.assert_allclose(ds.position[1].numpy(), to_normalized(m0.trash_pixels[2]), atol=1e-6)
    np.testing.assert_allclose(ds.forcing[1].numpy(), m0.forcing[2], atol=1e-6)
    from perception.preprocess import preprocess
    b = ds.batch(torch.tensor([1]))
    np.testing.assert_array_equal(b["images"][0].numpy(), preprocess(m0.image(2), 32))


def test_missing_labels_is_a_clear_error(tmp_path):
    w = MotionWriter(tmp_path, "real")
    w.add(np.zeros((480, 640, 3), np.uint8), np.zeros(15))
    w.close()
    with pytest.raises(ValueError, match="need labels"):
        FrameDataset(read_dataset(tmp_path), 32)
    ds = FrameDataset(read_dataset(tmp_path), 32, labels=lambda m: np.full((len(m), 2), 400.0))
    assert ds.position.shape == (1, 2)


def _weights(path):
    with np.load(path) as a:
        return {k: a[k] for k in a.files if k != "__model__"}


def test_train_writes_files_resumes_and_is_deterministic(data_dir, tmp_path):
    out = tmp_path / "run"
    report = train(data_dir, out, TrainConfig(**TINY), progress=False)
    for stage in STAGES:
        assert (out / "checkpoints" / f"{stage}.pt").is_file()
        assert report["stages"][stage]["epochs_run"] == 1
        assert (out / f"{stage}.npz").is_file()
    for name in ("weights.npz", "curves.png", "history.json"):
        assert (out / name).is_file()
    assert not list(out.rglob(".*.tmp"))
    history = json.loads((out / "history.json").read_text())
    assert [len(history[s]) for s in STAGES] == [1, 1, 1]
    for key in ("val_position_px_u", "val_position_px_v", "val_forcing_mae_F1", "val_forcing_mae_F3"):
        assert key in history["end_to_end"][0]
    assert set(report["metrics"]) == {"position_px_u", "position_px_v", "forcing_mae_F1", "forcing_mae_F2",
                                      "forcing_mae_F3"}
    assert set(report["split"]["train"]).isdisjoint(report["split"]["validation"])
    assert isinstance(load_npz(out / "weights.npz"), torch.nn.Module)

    # rerun with the same settings: nothing to do, but the weights of a stage cut off after its last
    # checkpoint are written
    fc = (out / "fc.npz").read_bytes()
    (out / "fc.npz").unlink()
    again = train(data_dir, out, TrainConfig(**TINY), progress=False)
    assert all(again["stages"][s]["epochs_run"] == 0 for s in STAGES)
    assert (out / "fc.npz").read_bytes() == fc

    # one more end-to-end epoch: only that epoch runs
    more = train(data_dir, out, TrainConfig(**{**TINY, "end_to_end_epochs": 2}), progress=False)
    assert [more["stages"][s]["epochs_run"] for s in STAGES] == [0, 0, 1]
    assert len(json.loads((out / "history.json").read_text())["end_to_end"]) == 2

    # the resumed run equals an uninterrupted one with the same seed
    straight = tmp_path / "straight"
    train(data_dir, straight, TrainConfig(**{**TINY, "end_to_end_epochs": 2}), progress=False)
    a, b = _weights(out / "weights.npz"), _weights(straight / "weights.npz")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)

    # other settings in the same folder are refused
    with pytest.raises(ValueError, match="other settings"):
        train(data_dir, out, TrainConfig(**{**TINY, "batch_size": 4}), progress=False)


def test_extending_an_earlier_stage_restarts_later_ones(data_dir, tmp_path):
    cfg = {**TINY, "conv_epochs": 0}
    first = train(data_dir, tmp_path, TrainConfig(**cfg), progress=False)
    assert [first["stages"][s]["epochs_run"] for s in STAGES] == [1, 0, 1]
    r = train(data_dir, tmp_path, TrainConfig(**{**cfg, "fc_epochs": 2}), progress=False)
    # one more FC epoch, and end to end again from the new start (its old checkpoint is stale)
    assert r["stages"]["fc"]["epochs_run"] == 1 and r["stages"]["end_to_end"]["epochs_run"] == 1
    assert r["stages"]["end_to_end"]["epochs"] == 1


def test_a_stage_left_out_passes_on_no_checkpoint_that_started_from_other_weights(data_dir, tmp_path):
    cfg = {**TINY, "conv_epochs": 0}
    train(data_dir, tmp_path, TrainConfig(**cfg), progress=False)
    end_to_end = _weights(tmp_path / "end_to_end.npz")
    # the same settings: end to end, which started after a conv stage of no epochs, is passed on
    same = train(data_dir, tmp_path, TrainConfig(**cfg), stages=("fc",), progress=False)
    assert same["stages"]["end_to_end"]["epochs_run"] == 0
    weights = _weights(tmp_path / "weights.npz")
    assert all(np.array_equal(end_to_end[k], weights[k]) for k in end_to_end)
    lines = []
    r = train(data_dir, tmp_path, TrainConfig(**{**cfg, "fc_epochs": 2}), stages=("fc",), progress=False,
              log=lines.append)
    # end to end started from the one-epoch FC stage: loading it would undo the epoch just trained
    assert r["stages"]["fc"]["epochs_run"] == 1 and "end_to_end" not in r["stages"]
    assert any("end_to_end: its checkpoint starts from other weights" in line for line in lines)
    assert not (tmp_path / "end_to_end.npz").exists()   # the earlier run's, left beside the new weights
    fc, weights = _weights(tmp_path / "fc.npz"), _weights(tmp_path / "weights.npz")
    assert all(np.array_equal(fc[k], weights[k]) for k in fc)


def test_different_seed_gives_different_weights(data_dir, tmp_path):
    cfg = {**TINY, "conv_epochs": 0, "end_to_end_epochs": 0}
    train(data_dir, tmp_path / "a", TrainConfig(**cfg), progress=False)
    train(data_dir, tmp_path / "b", TrainConfig(**{**cfg, "seed": 4}), progress=False)
    a, b = _weights(tmp_path / "a" / "weights.npz"), _weights(tmp_path / "b" / "weights.npz")
    assert any(not np.array_equal(a[k], b[k]) for k in a)


def test_conv_stage_lowers_position_loss(data_dir, tmp_path):
    cfg = TrainConfig(**{**TINY, "conv_epochs": 6, "conv_lr": 0.003, "conv_halve_every": 100})
    report = train(data_dir, tmp_path, cfg, stages=("conv",), progress=False)
    history = json.loads((tmp_path / "history.json").read_text())["conv"]
    assert len(history) == 6 and report["stages"]["conv"]["epochs_run"] == 6
    assert history[-1]["train_loss"] < 0.7 * history[0]["train_loss"]
    assert history[-1]["val_loss"] < history[0]["val_loss"]


def test_the_heatmap_term_is_zero_only_on_a_gaussian_at_the_label():
    nu, nv = coordinate_grid(48, 48)
    label, sigma = torch.tensor([[0.2, -0.4]]), 0.05
    gaussian = (-((nu - 0.2) ** 2 + (nv + 0.4) ** 2) / (2 * sigma ** 2))[None, None]
    assert float(heatmap_loss(gaussian, label, sigma)) < 1e-5
    assert float(heatmap_loss(gaussian, torch.tensor([[0.3, -0.4]]), sigma)) > 1.0   # a blob 5 px off
    assert float(heatmap_loss(torch.zeros(1, 1, 48, 48), label, sigma)) > 1.0         # a flat map


def test_the_extra_loss_terms_train_and_are_part_of_the_checkpoints_identity(data_dir, tmp_path):
    cfg = {**TINY, "conv_epochs": 2, "heatmap_weight": 0.01, "end_to_end_position_weight": 10.0}
    report = train(data_dir, tmp_path, TrainConfig(**cfg), progress=False)
    assert report["config"]["heatmap_weight"] == 0.01 and report["stages"]["conv"]["epochs_run"] == 2
    history = json.loads((tmp_path / "history.json").read_text())
    assert history["conv"][-1]["train_loss"] < history["conv"][0]["train_loss"]
    with pytest.raises(ValueError, match="other settings"):
        train(data_dir, tmp_path, TrainConfig(**{**cfg, "heatmap_weight": 0.02}), progress=False)


def test_config_with_cover_resumes(data_dir, tmp_path):
    from perception.preprocess import Cover
    cfg = TrainConfig(**{**TINY, "conv_epochs": 0, "end_to_end_epochs": 0, "frame_stride": 2},
                      cover=Cover(160, 0, 40, 40, (60, 60, 60)))
    first = train(data_dir, tmp_path, cfg, progress=False)
    assert first["samples"]["train"] == (N_MOTIONS - 2) * N_FRAMES // 2
    assert first["config"]["cover"]["colour"] == [60, 60, 60]
    assert train(data_dir, tmp_path, cfg, progress=False)["stages"]["fc"]["epochs_run"] == 0


def test_the_datasets_cover_hides_its_rectangle_in_training_and_in_the_weights(tmp_path):
    from perception.inference import load_model
    from perception.preprocess import Cover
    cover = {"left": 170, "top": 20, "width": 60, "height": 50, "colour": [128, 128, 128]}
    data = _write_dataset(tmp_path / "data", n_motions=3, n_frames=4, cover=cover)
    cfg = TrainConfig(**{**TINY, "conv_epochs": 0, "end_to_end_epochs": 0, "n_validation": 1})
    report = train(data, tmp_path / "out", cfg, progress=False)
    assert report["config"]["cover"] == cover
    predictor = load_model(tmp_path / "out" / "weights.npz")
    assert predictor.cover == Cover(170, 20, 60, 50, (128, 128, 128))
    # a motion with another cover: one network hides one rectangle
    other = _write_dataset(tmp_path / "other", n_motions=3, n_frames=4, cover=cover)
    sidecar = other / "motion_01" / "motion.json"
    sidecar.write_text(sidecar.read_text().replace('"left": 170', '"left": 171'))
    with pytest.raises(ValueError, match="covers differ"):
        train(other, tmp_path / "out2", cfg, progress=False)


def test_a_moved_cameras_calibrated_labels_feed_the_head(tmp_path):
    data = _write_dataset(tmp_path / "data", n_motions=1, n_frames=3)
    sidecar = data / "motion_00" / "motion.json"
    side = json.loads(sidecar.read_text())
    side["trash_pixels_calibrated"] = [[u + 6.0, v - 3.0] for u, v in side["trash_pixels"]]
    sidecar.write_text(json.dumps(side))
    frames = FrameDataset(read_dataset(data), 32)
    # 6 and -3 pixels of the 480x480 crop in normalized units (2 / 480 a pixel)
    assert torch.allclose(frames.camera_shift, torch.tensor([[6 / 240, -3 / 240]] * 3), atol=1e-6)
    assert torch.equal(frames.batch(torch.arange(3))["camera_shift"], frames.camera_shift)
    plain = FrameDataset(read_dataset(_write_dataset(tmp_path / "plain", n_motions=1, n_frames=3)), 32)
    assert not plain.camera_shift.any()
    side["trash_pixels_calibrated"] = side["trash_pixels"][:2]
    sidecar.write_text(json.dumps(side))
    with pytest.raises(ValueError, match="trash_pixels_calibrated"):
        read_dataset(data)


def test_a_malformed_cover_is_named(tmp_path):
    data = _write_dataset(tmp_path / "data", n_motions=1, n_frames=2,
                          cover={"left": 1, "top": 2, "width": 0, "height": 5, "colour": [1, 2, 3]})
    with pytest.raises(ValueError, match="motion_00/motion.json.*width and height must be positive"):
        read_dataset(data)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_train_and_resume_on_cuda(data_dir, tmp_path):
    cfg = {**TINY, "device": "cuda"}
    train(data_dir, tmp_path, TrainConfig(**cfg), progress=False)
    r = train(data_dir, tmp_path, TrainConfig(**{**cfg, "end_to_end_epochs": 2}), progress=False)
    assert [r["stages"][s]["epochs_run"] for s in STAGES] == [0, 0, 1]


def test_a_training_folder_owns_the_partial_files_of_a_write_cut_short(tmp_path):
    from perception.outputs import atomic_write, prepare_folder
    from perception.training.trainer import MANIFEST, OUTPUTS

    (tmp_path / MANIFEST).write_text("{}")
    with pytest.raises(RuntimeError):   # killed mid-write: the partial file stays under its temporary name
        atomic_write(tmp_path / "history.json",
                     lambda tmp: (tmp.write_text("[1,"), (_ for _ in ()).throw(RuntimeError)))
    assert [p.name for p in tmp_path.glob(".*")] == [".history.partial.json"]
    prepare_folder(tmp_path, OUTPUTS, True, "training", MANIFEST, {})   # --overwrite: removed with the rest
    assert [p.name for p in tmp_path.iterdir()] == [MANIFEST]
