"""Offline scores of a trained ThesisCNN on a recorded dataset, as the thesis' Tables 3.1 and 3.2.

Every frame goes through the inference path (preprocessing, conv layers, soft-argmax in a window
around the strongest activation, FC head at the frame's clock s; no temporal filters, so frames
score independently). Per set of motions (training and validation, split as `lwr train` splits):

    position error  e = mean |p_pred - p_true| in pixels of a 200x200 frame, horizontal and vertical
    eq. (3.1)       accuracy = (1 - e / 200 px) * 100
    forcing error   e_i = mean |F_i,pred - F_i,true| per term i
    eq. (3.2)       accuracy_i = (1 - e_i / D_i) * 100,  D_i = mean |F_i| over the training set

With `validation_only` every motion is a validation motion (a dataset the model never saw) and
D_i is taken over that dataset. Position errors need the true image positions, which simulated
datasets record in motion.json; without them the position entries are None. Where motion.json
records the scene's look ("scenery"), "conditions" gives the validation motions' position error
per condition (perception/conditions.py).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .conditions import tabulate
from .coords import PIXELS_200_PER_UNIT, to_normalized
from .dataset import Motion, read_dataset
from .inference import Predictor, load_model
from .outputs import remove_stale, replaced_at_end
from .preprocess import preprocess
from .shipped import shipped_weights
from .training.data import validation_split

N_VALIDATION = 5  # motions held out of a dataset's split when scoring it

FRAME_PX = 200.0  # the reference of eq. (3.1)
# the plots `score` writes into plots_dir, temporary names included (perception.score_plots)
PLOTS = ("forcing_fit_validation.png", "forcing_fit_training.png", "feature_maps.png", "conditions.png",
         "*.partial.png")


@dataclass
class MotionPrediction:
    """Per frame of one motion: predicted and true positions (normalized), forcing terms, confidence."""

    motion: Motion
    frames: np.ndarray          # the frame indices scored
    position: np.ndarray        # (n, 2) predicted
    true_position: np.ndarray | None
    forcing: np.ndarray         # (n, 3) predicted
    true_forcing: np.ndarray    # (n, 3) from data.txt
    confidence: np.ndarray      # (n,)


def dataset_object(motions: Sequence[Motion]) -> str:
    """The trash object a dataset shows (motion.json's "object"; "marker" when unrecorded or mixed
    with the marker, the real-objects name otherwise)."""
    names = {(m.sidecar or {}).get("object", "marker") for m in motions}
    return "marker" if "marker" in names or not names else sorted(names)[0]


def predict_motion(predictor: Predictor, motion: Motion, frame_stride: int = 1, batch_size: int = 64
                   ) -> MotionPrediction:
    frames = np.arange(0, len(motion), frame_stride)
    positions, confidences = [], []
    for start in range(0, len(frames), batch_size):
        batch = np.stack([preprocess(motion.image(int(i)), predictor.input_size, predictor.cover)
                          for i in frames[start:start + batch_size]])
        with torch.no_grad():
            p, c = predictor.model.position_windowed(torch.from_numpy(batch), predictor.window)
        positions.append(p.numpy().astype(float))
        confidences.append(c.numpy().astype(float))
    motion.close()
    position = np.concatenate(positions)
    s = motion.s[frames]
    forcing = np.stack([predictor.head(uv, si) for uv, si in zip(position, s)])
    pixels = motion.trash_pixels
    true_position = None if pixels is None else to_normalized(pixels[frames])
    return MotionPrediction(motion, frames, position, true_position, forcing, motion.forcing[frames],
                            np.concatenate(confidences))


def forcing_accuracy(mae: Sequence[float], denominators: Sequence[float]) -> list[float]:
    """Eq. (3.2) per term: 100 * (1 - MAE_j / D_j), D_j the mean |F_j| of the training set; None
    where D_j is 0 (a term that is zero throughout, e.g. a recording without yaw: no accuracy)."""
    return [None if float(d) == 0.0 else 100.0 * (1.0 - float(e) / float(d)) for e, d in zip(mae, denominators)]


def score_set(predictions: Sequence[MotionPrediction], denominator: np.ndarray) -> dict:
    """Tables 3.1 / 3.2 for one set of motions."""
    forcing_error = np.mean(np.concatenate([np.abs(p.forcing - p.true_forcing) for p in predictions]), axis=0)
    result = {"motions": [p.motion.name for p in predictions],
              "frames": int(sum(len(p.frames) for p in predictions)),
              "position_px": None, "position_accuracy": None,
              "forcing_error": forcing_error.tolist(),
              "forcing_accuracy": forcing_accuracy(forcing_error, denominator),
              "forcing_denominator": denominator.tolist(),
              "confidence": _quantiles(np.concatenate([p.confidence for p in predictions]))}
    if all(p.true_position is not None for p in predictions):
        err = np.mean(np.concatenate([np.abs(p.position - p.true_position) for p in predictions]),
                      axis=0) * PIXELS_200_PER_UNIT
        result["position_px"] = {"horizontal": float(err[0]), "vertical": float(err[1])}
        result["position_accuracy"] = {"horizontal": float((1 - err[0] / FRAME_PX) * 100),
                                       "vertical": float((1 - err[1] / FRAME_PX) * 100)}
    return result


def condition_summary(predictions: list[MotionPrediction]) -> dict:
    """Motions, frames and mean position error (200x200 px) of some motions' predictions."""
    scored = [p for p in predictions if p.true_position is not None]
    err = (np.mean(np.concatenate([np.abs(p.position - p.true_position) for p in scored]), axis=0)
           * PIXELS_200_PER_UNIT) if scored else None
    return {"motions": len(predictions), "frames": int(sum(len(p.frames) for p in predictions)),
            "pixel_error": None if err is None else {"horizontal": float(err[0]), "vertical": float(err[1])}}


def _quantiles(x: np.ndarray) -> dict:
    return {"min": float(np.min(x)), "p01": float(np.percentile(x, 1)), "median": float(np.median(x))}


def score(data_dir, weights=None, validation_only: bool = False, n_validation: int = N_VALIDATION,
          frame_stride: int = 1, plots_dir=None, progress: Callable[[int, int], None] | None = None,
          overwrite: bool = False) -> dict:
    """{"training": {...} or None, "validation": {...}} for the model on the dataset (see the module doc).

    Plots of an earlier score in `plots_dir` are refused before any frame is scored, unless `overwrite`."""
    if frame_stride < 1:
        raise ValueError(f"frame_stride must be at least 1, got {frame_stride}")
    motions = read_dataset(data_dir)
    weights = Path(weights) if weights is not None else shipped_weights(dataset_object(motions))
    predictor = load_model(weights)
    if validation_only:
        val_index = list(range(len(motions)))
    else:
        if len(motions) <= n_validation:
            raise ValueError(f"{data_dir}: {len(motions)} motions cannot be split into training and "
                             f"{n_validation} validation motions; use --validation-only")
        val_index = validation_split([m.forcing for m in motions], n_validation)
    earlier = [] if plots_dir is None else replaced_at_end(plots_dir, PLOTS, overwrite, "score")
    predictions = []
    for k, motion in enumerate(motions):
        predictions.append(predict_motion(predictor, motion, frame_stride))
        if progress is not None:
            progress(k + 1, len(motions))
    validation = [predictions[i] for i in val_index]
    training = [p for i, p in enumerate(predictions) if i not in set(val_index)]
    reference = training or validation
    denominator = np.mean(np.abs(np.concatenate([p.true_forcing for p in reference])), axis=0)
    result = {"training": score_set(training, denominator) if training else None,
              "validation": score_set(validation, denominator)}
    for part in result.values():
        if part is not None:
            part["weights"] = str(weights)
    result["conditions"] = tabulate([((p.motion.sidecar or {}).get("scenery"), p) for p in validation],
                                    condition_summary)
    if plots_dir is not None:
        from .score_plots import plot_feature_maps, plot_forcing_fit

        plots_dir = Path(plots_dir)
        written = [plots_dir / "forcing_fit_validation.png", plots_dir / "feature_maps.png"]
        plot_forcing_fit(validation, written[0], "validation motions")
        if training:
            written.append(plots_dir / "forcing_fit_training.png")
            plot_forcing_fit(training[:len(validation)], written[-1], "training motions")
        plot_feature_maps(predictor, validation[0], written[1])
        if result["conditions"]:
            from .conditions import plot_conditions
            from .outputs import atomic_write

            written.append(plots_dir / "conditions.png")
            atomic_write(written[-1], lambda p: plot_conditions(
                result["conditions"], p, f"lwr score: position error per condition, {weights.name}"))
        remove_stale(earlier, written)
    return result
