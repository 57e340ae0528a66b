"""Training with the "paste" augmentation on a tiny synthetic set with background frames."""
import json

import numpy as np
import pytest
import torch

from perception.coords import to_normalized
from perception.dataset import MotionWriter, read_dataset
from perception.grid import normalized_to_map
from perception.training.cnn import train
from perception.training.cnn_config import TrainConfig
from perception.training.data import FrameDataset
from perception.training.paste import PasteAugmentation

SIZE, SQUARE = 32, 40
TINY = {"input_size": SIZE, "batch_size": 8, "fc_epochs": 1, "conv_epochs": 1, "end_to_end_epochs": 1,
        "frame_stride": 1, "n_validation": 2, "seed": 3, "threads": 1, "augment": "paste"}


def _write(root, backgrounds=True, n_motions=4, n_frames=5):
    """Motions of a bright square on a noisy table, each frame also without the square."""
    rng = np.random.default_rng(0)
    for k in range(n_motions):
        writer = MotionWriter(root, f"motion_{k:02d}")
        pixels = []
        for i in range(n_frames):
            s = 1.0 - i / (n_frames - 1)
            u, v = 260.0 + 50 * k + 6 * i, 150.0 + 30 * k - 4 * i
            table = (60 + rng.integers(0, 20, size=(480, 640, 3))).astype(np.uint8)
            image = table.copy()
            left, top = round(u - SQUARE / 2), round(v - SQUARE / 2)
            image[top:top + SQUARE, left:left + SQUARE] = (250, 180, 20)
            centre = (left + (SQUARE - 1) / 2, top + (SQUARE - 1) / 2)
            pixels.append(centre)
            nu, nv = to_normalized(np.array(centre))
            row = np.concatenate([[s], np.zeros(7), [0.5, 0.1, 0.4, 0.2], [s * nu, s * nv, 0.1 * k]])
            writer.add(image, row, background=table if backgrounds else None)
        writer.close({"trash_pixels": pixels})
    return root


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("paste_set"))


def test_crops_come_from_every_visible_object_and_composites_carry_their_labels(data_dir):
    data = FrameDataset(read_dataset(data_dir), SIZE, backgrounds=True)
    assert data.backgrounds.shape == data.images.shape
    aug = PasteAugmentation(data, TrainConfig(**TINY))
    assert len(aug) == len(data)  # every square is whole and clear of the edge
    index = torch.arange(len(data))
    rng = aug.rng("conv", 0)
    b = aug.apply(data.batch(index, images=False), index, "conv", rng, "cpu")
    assert b["images"].shape == (len(data), 3, SIZE, SIZE)
    # random positions: in the central square, and the object's colour lies at each label
    at = normalized_to_map(b["position"].numpy(), SIZE)
    margin = TrainConfig().paste_margin
    assert at.min() >= margin * SIZE - 0.5 and at.max() <= (1 - margin) * SIZE - 0.5
    assert not np.allclose(b["position"].numpy(), data.position.numpy(), atol=0.05)
    red = b["images"][torch.arange(len(data)), 0, torch.as_tensor(np.rint(at[:, 1])).long(),
                      torch.as_tensor(np.rint(at[:, 0])).long()]
    assert torch.all(red > 0.5)
    # end to end: each object goes back to its own frame's position (within half a map pixel)
    e2e = aug.apply(data.batch(index, images=False), index, "end_to_end", aug.rng("end_to_end", 0), "cpu")
    half_pixel = 1.0 / SIZE
    assert np.abs(e2e["position"].numpy() - data.position.numpy()).max() <= half_pixel + 1e-6
    assert torch.equal(e2e["forcing"], data.forcing)
    # the same stage and epoch paste the same images (a resumed run sees what an unbroken one would)
    again = aug.apply(data.batch(index, images=False), index, "conv", aug.rng("conv", 0), "cpu")
    assert torch.equal(again["images"], b["images"])


def test_training_with_paste_runs_every_stage_and_reports_the_crops(data_dir, tmp_path):
    report = train(data_dir, tmp_path, TrainConfig(**TINY), progress=False)
    assert report["samples"]["crops"] == report["samples"]["train"]
    assert report["config"]["augment"] == "paste"
    assert all(report["stages"][s]["epochs"] == 1 for s in ("fc", "conv", "end_to_end"))
    assert {"position_px_u", "position_px_v"} <= set(report["metrics"])
    assert json.loads((tmp_path / "history.json").read_text())["conv"][0]["train_loss"] > 0
    # the paste settings are part of what a checkpoint must agree on
    with pytest.raises(ValueError, match="other settings"):
        train(data_dir, tmp_path, TrainConfig(**{**TINY, "paste_margin": 0.3}), progress=False)


def test_paste_needs_background_frames_and_is_refused_before_the_training_folder_is_made(tmp_path):
    _write(tmp_path / "plain", backgrounds=False, n_motions=3, n_frames=2)
    with pytest.raises(ValueError, match="--backgrounds"):
        train(tmp_path / "plain", tmp_path / "out", TrainConfig(**TINY), progress=False)
    assert not (tmp_path / "out").exists()   # so the same command without paste is not refused by it


@pytest.mark.parametrize("name, value", [("augment", "mixup"), ("paste_margin", 0.5), ("crop_radius_px", 0.0),
                                         ("crop_threshold", 255)])
def test_augmentation_settings_are_validated(name, value):
    with pytest.raises(ValueError, match=f"TrainConfig.{name}"):
        TrainConfig(**{name: value})
