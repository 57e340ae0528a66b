"""Training on frames read per batch from disk (perception/training/frame_store.py): the same batches,
weights and scores as in memory and from either dataset format, resumable across the two."""
import numpy as np
import pytest
import torch

from lwr_control.tools.dataset_convert import convert_dataset
from perception import ThesisCNN, save_npz
from perception.dataset import read_dataset
from perception.scoring import score
from perception.training.cnn import train
from perception.training.cnn_config import TrainConfig
from perception.training.data import FrameDataset
from perception.training.frame_store import FrameFile
from perception.weights import load_npz
from test_dataset_compact import write_dataset

TINY = {"input_size": 32, "batch_size": 4, "fc_epochs": 1, "conv_epochs": 1, "end_to_end_epochs": 1,
        "frame_stride": 1, "n_validation": 1, "seed": 3, "threads": 1}


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("frames")
    png = write_dataset(root / "png", n_motions=4, n_frames=6)
    convert_dataset(png, root / "compact", "compact")
    return png, root / "compact"


def test_disk_frames_give_the_batches_memory_frames_give(sets, tmp_path):
    motions = read_dataset(sets[1])
    memory = FrameDataset(motions, 32, backgrounds=True)
    disk = FrameDataset(motions, 32, backgrounds=True, frames="disk", folder=tmp_path, workers=2)
    assert isinstance(disk.images, FrameFile) and disk.images.shape == memory.images.shape == (24, 3, 32, 32)
    index = torch.randperm(len(memory), generator=torch.Generator().manual_seed(0))[:10]
    a, b = memory.batch(index), disk.batch(index)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert torch.equal(memory.backgrounds[index], disk.backgrounds[index])
    assert not list(tmp_path.iterdir())   # the store's file has no name: nothing is left behind
    with pytest.raises(IndexError, match="rows 0..24 of 24"):
        disk.images[torch.tensor([0, 24])]


def _weights(out):
    model = load_npz(out / "weights.npz")
    return [p.detach().numpy() for p in model.parameters()]


@pytest.mark.parametrize("augment", ["none", "paste"])
def test_a_training_on_disk_frames_is_the_one_in_memory(sets, tmp_path, augment):
    reports = [train(sets[0], tmp_path / frames, TrainConfig(**TINY, augment=augment, frames=frames,
                                                              load_workers=workers), progress=False)
               for frames, workers in (("memory", 0), ("disk", 2))]
    assert reports[0]["metrics"] == reports[1]["metrics"]
    assert all(np.array_equal(x, y) for x, y in zip(_weights(tmp_path / "memory"), _weights(tmp_path / "disk")))


def test_train_and_score_read_both_formats_alike(sets, tmp_path):
    reports = [train(data, tmp_path / name, TrainConfig(**TINY), progress=False)
               for name, data in zip(("png", "compact"), sets)]
    assert reports[0]["metrics"] == reports[1]["metrics"] and reports[0]["split"] == reports[1]["split"]
    weights = tmp_path / "cnn.npz"
    save_npz(ThesisCNN(input_size=48, seed=2), weights)
    a, b = (score(data, weights, n_validation=1) for data in sets)
    assert a["validation"] == b["validation"] and a["training"] == b["training"]


def test_a_training_in_memory_resumes_on_disk(sets, tmp_path):
    config = {**TINY, "fc_epochs": 0, "end_to_end_epochs": 0}
    train(sets[1], tmp_path, TrainConfig(**config, frames="memory"), stages=["conv"], progress=False)
    report = train(sets[1], tmp_path, TrainConfig(**{**config, "conv_epochs": 2}, frames="disk"), stages=["conv"],
                   progress=False)
    assert (report["stages"]["conv"]["epochs"], report["stages"]["conv"]["epochs_run"]) == (2, 1)


@pytest.mark.parametrize("name, value", [("frames", "zarr"), ("load_workers", -1)])
def test_a_bad_frames_setting_is_named(name, value):
    with pytest.raises(ValueError, match=f"TrainConfig.{name} must be"):
        TrainConfig(**{name: value})
