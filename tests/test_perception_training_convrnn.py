"""perception.training.convrnn: the thesis' three CONVRNN steps on a tiny synthetic set, resumable."""
import json

import numpy as np
import pytest
import torch

from perception.coords import to_normalized
from perception.dataset import MotionWriter
from perception.models import ConvRNN
from perception.training.convrnn import train
from perception.training.convrnn_config import STAGES, ConvRNNTrainConfig
from perception.weights import load_npz

N_MOTIONS, N_FRAMES, SQUARE = 5, 6, 48


def _write_dataset(root, seed=0):
    """Motions of a bright square moving over a noisy background; F depends on its position and s."""
    rng = np.random.default_rng(seed)
    for k in range(N_MOTIONS):
        start = np.array([260.0 + 70 * k, 140.0 + 40 * k])
        writer = MotionWriter(root, f"motion_{k:02d}")
        pixels = []
        for i in range(N_FRAMES):
            s = 1.0 - i / (N_FRAMES - 1)
            left, top = np.round(start + i * rng.uniform(-6, 6, size=2)).astype(int)
            image = rng.integers(40, 70, size=(480, 640, 3), dtype=np.uint8)
            image[top:top + SQUARE, left:left + SQUARE] = 250
            centre = (left + (SQUARE - 1) / 2, top + (SQUARE - 1) / 2)
            pixels.append(centre)
            nu, nv = to_normalized(np.array(centre))
            forcing = [np.sin(np.pi * s) * (0.5 + nu) + 0.2 * k, s * nv, np.cos(s) * (1 + 0.3 * nu)]
            writer.add(image, np.concatenate([[s], np.zeros(11), forcing]))
        writer.close({"trash_pixels": pixels})
    return root


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return _write_dataset(tmp_path_factory.mktemp("tiny_convrnn_set"))


TINY = {"input_size": 24, "batch_size": 8, "position_epochs": 1, "fc_epochs": 1, "end_to_end_epochs": 1,
        "frame_stride": 1, "n_validation": 2, "seed": 3, "threads": 1}


def _weights(path):
    with np.load(path) as a:
        return {k: a[k] for k in a.files if k != "__model__"}


def test_config_defaults_and_the_thesis_schedules():
    c = ConvRNNTrainConfig()
    assert (c.input_size, c.batch_size, c.frame_stride) == (64, 32, 3)
    t = ConvRNNTrainConfig.thesis()
    assert (t.input_size, t.batch_size, t.frame_stride, t.n_validation) == (200, 100, 1, 5)
    # Table 2.2: position 0.001 halved every 8 epochs; FC 0.01 -> 0.001 -> 0.0001 every 20;
    # end to end 0.0001 halved every 5
    assert [t.learning_rate("position", e) for e in (0, 7, 8, 16)] == [1e-3, 1e-3, 5e-4, 2.5e-4]
    assert [t.learning_rate("fc", e) for e in (0, 19, 20, 40, 90)] == [0.01, 0.01, 0.001, 1e-4, 1e-4]
    assert [t.learning_rate("end_to_end", e) for e in (0, 4, 5, 10)] == [1e-4, 1e-4, 5e-5, 2.5e-5]


@pytest.mark.parametrize("name, value", [("input_size", 10), ("batch_size", 0), ("fc_epochs", -1),
                                         ("fc_lrs", ()), ("position_lr", 0.0), ("frame_stride", 0),
                                         ("conv3_kernel", 0), ("seed", -1), ("device", "no-such-device")])
def test_config_validation_names_the_field(name, value):
    with pytest.raises(ValueError, match=f"ConvRNNTrainConfig.{name}"):
        ConvRNNTrainConfig(**{name: value})


def test_one_epoch_per_step_writes_every_file_and_reports_the_scores(data_dir, tmp_path):
    report = train(data_dir, tmp_path, ConvRNNTrainConfig(**TINY), progress=False)
    assert [report["stages"][s]["epochs_run"] for s in STAGES] == [1, 1, 1]
    for name in ["weights.npz", "curves.png", "history.json", "report.json"] + [f"{s}.npz" for s in STAGES]:
        assert (tmp_path / name).is_file(), name
    assert all((tmp_path / "checkpoints" / f"{s}.pt").is_file() for s in STAGES)
    assert not list(tmp_path.rglob(".*.tmp"))
    model = load_npz(tmp_path / "weights.npz")
    assert isinstance(model, ConvRNN) and model.input_size == 24
    history = json.loads((tmp_path / "history.json").read_text())
    assert {"val_loss", "val_position_px_u", "val_forcing_mae_F3"} <= set(history["end_to_end"][0])
    m = report["metrics"]
    assert set(m) == {"position_px_u", "position_px_v", "forcing_mae_F1", "forcing_mae_F2", "forcing_mae_F3"}
    assert all(np.isfinite(v) and v >= 0 for v in m.values())
    assert len(report["forcing_accuracy"]["validation"]) == 3
    assert report["samples"] == {"train": 3 * N_FRAMES, "validation": 2 * N_FRAMES,
                                 "load_seconds": report["samples"]["load_seconds"]}
    assert set(report["split"]["train"]).isdisjoint(report["split"]["validation"])


def test_a_resumed_run_equals_an_uninterrupted_one(data_dir, tmp_path):
    first = tmp_path / "resumed"
    train(data_dir, first, ConvRNNTrainConfig(**TINY), progress=False)
    again = train(data_dir, first, ConvRNNTrainConfig(**TINY), progress=False)
    assert [again["stages"][s]["epochs_run"] for s in STAGES] == [0, 0, 0]
    longer = ConvRNNTrainConfig(**{**TINY, "end_to_end_epochs": 2})
    more = train(data_dir, first, longer, progress=False)
    assert [more["stages"][s]["epochs_run"] for s in STAGES] == [0, 0, 1]
    straight = tmp_path / "straight"
    train(data_dir, straight, longer, progress=False)
    a, b = _weights(first / "weights.npz"), _weights(straight / "weights.npz")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    with pytest.raises(ValueError, match="other settings"):
        train(data_dir, first, ConvRNNTrainConfig(**{**TINY, "batch_size": 4}), progress=False)


def test_more_position_epochs_restart_the_later_steps(data_dir, tmp_path):
    train(data_dir, tmp_path, ConvRNNTrainConfig(**TINY), progress=False)
    r = train(data_dir, tmp_path, ConvRNNTrainConfig(**{**TINY, "position_epochs": 2}), progress=False)
    assert [r["stages"][s]["epochs_run"] for s in STAGES] == [1, 1, 1]
    assert [r["stages"][s]["epochs"] for s in STAGES] == [2, 1, 1]


def test_the_position_step_lowers_its_loss(data_dir, tmp_path):
    cfg = ConvRNNTrainConfig(**{**TINY, "position_epochs": 8, "position_lr": 0.01})
    train(data_dir, tmp_path, cfg, stages=("position",), progress=False)
    rows = json.loads((tmp_path / "history.json").read_text())["position"]
    assert len(rows) == 8
    assert rows[-1]["train_loss"] < 0.7 * rows[0]["train_loss"]


def test_lwr_train_model_convrnn(data_dir, tmp_path, capsys):
    from lwr_control.cli import main

    argv = ["train", "--model", "convrnn", "--data", str(data_dir), "--out", str(tmp_path), "--input-size", "24",
            "--batch-size", "8", "--position-epochs", "1", "--fc-epochs", "1", "--end-to-end-epochs", "1",
            "--frame-stride", "1", "--n-validation", "2", "--threads", "1", "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["model"] == "ConvRNN" and list(report["stages"]) == list(STAGES)
    assert report["config"]["input_size"] == 24 and (tmp_path / "weights.probe.npz").is_file()
    assert main(argv + ["--conv-epochs", "2"]) == 2
    assert "--conv-epochs is a cnn setting" in capsys.readouterr().err
    assert main(argv + ["--stages", "conv"]) == 2
    assert "unknown convrnn stage" in capsys.readouterr().err


def test_the_probe_file_round_trips_and_a_wrong_one_is_named(tmp_path):
    from perception.training.probe import load_probe, make_probe, probe_path, save_probe

    assert probe_path(tmp_path / "weights.npz") == tmp_path / "weights.probe.npz"
    probe = make_probe(0)
    save_probe(probe, tmp_path / "p.npz")
    weight, bias = load_probe(tmp_path / "p.npz")
    np.testing.assert_array_equal(weight, probe.weight.detach().double().numpy())
    np.testing.assert_array_equal(bias, probe.bias.detach().double().numpy())
    np.savez(tmp_path / "bad.npz", weight=np.zeros((3, 32)), bias=np.zeros(2))
    with pytest.raises(ValueError, match=r"bad.npz: probe weight \(3, 32\)"):
        load_probe(tmp_path / "bad.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable probe file"):
        load_probe(tmp_path / "junk.npz")
    data = (tmp_path / "p.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[:len(data) // 2])   # a zip whose directory is gone
    with pytest.raises(ValueError, match="cut.npz: not a readable probe file"):
        load_probe(tmp_path / "cut.npz")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_train_and_resume_on_cuda(data_dir, tmp_path):
    cfg = {**TINY, "device": "cuda"}
    train(data_dir, tmp_path, ConvRNNTrainConfig(**cfg), progress=False)
    r = train(data_dir, tmp_path, ConvRNNTrainConfig(**{**cfg, "end_to_end_epochs": 2}), progress=False)
    assert [r["stages"][s]["epochs_run"] for s in STAGES] == [0, 0, 1]
