"""`lwr score`: the thesis' Tables 3.1 and 3.2 on a recorded dataset."""
import json
import subprocess
import sys

import numpy as np
import pytest

from perception import ThesisCNN, save_npz, to_normalized
from perception.dataset import MotionWriter, read_dataset
from perception.inference import load_model
from perception.scoring import score

N_MOTIONS, N_FRAMES = 6, 5


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """Motions of a bright square moving over a dark table, with made-up forcing terms."""
    return make_dataset(tmp_path_factory.mktemp("score_set"))


def make_dataset(root, yaw: bool = True):
    """The motions of `dataset`; without `yaw`, F3 is zero throughout (a recording without a turn)."""
    rng = np.random.default_rng(0)
    for k in range(N_MOTIONS):
        writer = MotionWriter(root, f"motion_{k:02d}")
        pixels = []
        for i in range(N_FRAMES):
            s = 1.0 - i / (N_FRAMES - 1)
            u, v = 260 + 50 * k + 6 * i, 150 + 25 * k
            image = np.full((480, 640, 3), 50, np.uint8)
            image[v - 10:v + 11, u - 10:u + 11] = 240
            pixels.append((u, v))
            F = [np.sin(3 * s) + 0.1 * k, s - 0.2 * k, 2.0 * np.cos(s) if yaw else 0.0]
            writer.add(image, np.concatenate([[s], rng.normal(size=7), [0.5, 0.1, 0.4, 0.2], F]))
        writer.close({"trash_pixels": pixels, "object": "marker"})
    return root


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    path = tmp_path_factory.mktemp("weights") / "cnn.npz"
    save_npz(ThesisCNN(input_size=48, seed=2), path)
    return path


def test_scores_are_the_thesis_equations_on_the_split(dataset, weights, tmp_path):
    result = score(dataset, weights, n_validation=2, plots_dir=tmp_path)
    train, val = result["training"], result["validation"]
    assert len(train["motions"]) == 4 and len(val["motions"]) == 2
    assert not set(train["motions"]) & set(val["motions"])
    # recompute the validation figures from the predictor, frame by frame
    predictor = load_model(weights)
    motions = {m.name: m for m in read_dataset(dataset)}
    pos_err, f_err = [], []
    for name in val["motions"]:
        m = motions[name]
        for i in range(len(m)):
            uv, _ = predictor.raw(m.image(i))
            pos_err.append(np.abs(uv - to_normalized(m.trash_pixels[i])) * 100)
            f_err.append(np.abs(predictor.head(uv, m.s[i]) - m.forcing[i]))
    denominator = np.mean(np.abs(np.concatenate([motions[n].forcing for n in train["motions"]])), axis=0)
    e = np.mean(pos_err, axis=0)
    assert val["position_px"] == pytest.approx({"horizontal": e[0], "vertical": e[1]}, rel=1e-6)
    assert val["position_accuracy"]["vertical"] == pytest.approx((1 - e[1] / 200) * 100)
    ef = np.mean(f_err, axis=0)
    assert val["forcing_error"] == pytest.approx(ef.tolist(), rel=1e-6)
    assert val["forcing_accuracy"] == pytest.approx(((1 - ef / denominator) * 100).tolist(), rel=1e-6)
    for plot in ("forcing_fit_validation.png", "forcing_fit_training.png", "feature_maps.png"):
        assert (tmp_path / plot).stat().st_size > 10_000


def test_validation_only_scores_every_motion(dataset, weights):
    result = score(dataset, weights, validation_only=True, frame_stride=2)
    assert result["training"] is None
    assert len(result["validation"]["motions"]) == N_MOTIONS
    assert result["validation"]["frames"] == N_MOTIONS * len(range(0, N_FRAMES, 2))


def test_a_dataset_too_small_for_the_split_says_what_to_do(dataset, weights):
    with pytest.raises(ValueError, match="--validation-only"):
        score(dataset, weights, n_validation=N_MOTIONS)


def test_lwr_score_prints_one_json_object(dataset, weights, tmp_path):
    r = subprocess.run([sys.executable, "-m", "lwr_control.cli", "score", "--data", str(dataset), "--weights",
                        str(weights), "--n-validation", "2", "--out", str(tmp_path), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    for part in ("training", "validation"):
        assert set(result[part]["position_px"]) == {"horizontal", "vertical"}
        assert len(result[part]["forcing_error"]) == 3 and len(result[part]["forcing_accuracy"]) == 3


def test_a_term_that_is_zero_throughout_has_no_accuracy_and_no_crash(tmp_path, weights):
    result = score(make_dataset(tmp_path / "flat", yaw=False), weights, validation_only=True)
    accuracy = result["validation"]["forcing_accuracy"]
    assert accuracy[2] is None and all(isinstance(a, float) for a in accuracy[:2])


def test_an_overwrite_that_fails_keeps_the_earlier_plots_and_one_that_succeeds_leaves_none_stale(
        dataset, weights, tmp_path, monkeypatch):
    from perception import scoring

    plots = tmp_path / "plots"
    score(dataset, weights, n_validation=2, plots_dir=plots)
    before = {p.name: p.read_bytes() for p in plots.iterdir()}
    assert "forcing_fit_training.png" in before

    def broken(predictor, motion, frame_stride):
        raise ValueError(f"{motion.name}: a frame that does not decode")

    with monkeypatch.context() as m:
        m.setattr(scoring, "predict_motion", broken)
        with pytest.raises(ValueError, match="does not decode"):
            score(dataset, weights, n_validation=2, plots_dir=plots, overwrite=True)
    assert {p.name: p.read_bytes() for p in plots.iterdir()} == before
    score(dataset, weights, validation_only=True, plots_dir=plots, overwrite=True)   # no training set: no such plot
    assert sorted(p.name for p in plots.iterdir()) == sorted(set(before) - {"forcing_fit_training.png"})
