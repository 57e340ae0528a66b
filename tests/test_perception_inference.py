"""The inference API: load_model().predict(frame, s), and its clear errors."""
import numpy as np
import pytest
import torch

from perception import ConvRNN, ThesisCNN, load_model, save_npz, shipped_weights, to_normalized
from perception.inference import Predictor, to_px200, window_for
from perception.preprocess import preprocess


def _frame_with_blob(u: int, v: int) -> np.ndarray:
    """A grey frame with a dark square centred at full-frame pixel (u, v)."""
    frame = np.full((480, 640, 3), 170, dtype=np.uint8)
    frame[v - 6:v + 7, u - 6:u + 7] = 20
    return frame


def test_the_shipped_model_predicts_position_forcing_and_confidence():
    model = load_model()
    assert shipped_weights("marker").is_file()
    out = model.predict(np.full((480, 640, 3), 128, dtype=np.uint8), 0.5)
    assert out.uv.shape == (2,) and out.uv_px.shape == (2,) and out.forcing.shape == (3,)
    assert np.allclose(out.uv_px, (out.uv + 1.0) * 100.0)
    assert 0.0 <= out.confidence <= 1.0 and np.all(np.isfinite(out.forcing))


def test_predict_equals_the_network_on_the_windowed_position():
    torch.manual_seed(0)
    predictor = Predictor(ThesisCNN(input_size=64, seed=3))
    out = predictor.predict(_frame_with_blob(500, 200), 0.3)
    with torch.no_grad():
        expected = predictor.model.head(torch.tensor(out.uv[None], dtype=torch.float32), torch.tensor([0.3]))
    assert np.allclose(out.forcing, expected.numpy()[0], atol=1e-5)
    # the compiled conv layers give the eager network's windowed position and confidence
    frame = _frame_with_blob(420, 300)
    with torch.no_grad():
        x = torch.from_numpy(preprocess(frame, 64))[None]
        position, confidence = predictor.model.position_windowed(x, predictor.window)
    uv, c = predictor.raw(frame)
    assert np.allclose(uv, position[0].numpy(), atol=1e-5) and abs(c - float(confidence[0])) < 1e-5


def test_pixels_of_a_200x200_frame_and_the_window_scale_with_the_input():
    assert np.allclose(to_px200([-1.0, 0.0]), [0.0, 100.0])
    # the crop's left edge and centre row; 2.4 full-frame pixels make one pixel of a 200x200 frame
    assert np.allclose(to_px200(to_normalized([[160.0, 240.0], [162.4, 480.0]])), [[0.0, 100.0], [1.0, 200.0]])
    assert window_for(200) == 41 and window_for(96) % 2 == 1 and 15 <= window_for(96) <= 23


def test_a_frame_of_the_wrong_shape_or_dtype_is_named():
    model = load_model()
    with pytest.raises(ValueError, match=r"\(480, 640, 3\)"):
        model.predict(np.zeros((480, 480, 3), dtype=np.uint8), 0.5)
    with pytest.raises(ValueError, match="uint8"):
        model.predict(np.zeros((480, 640, 3), dtype=np.float32), 0.5)


def test_weights_of_another_model_or_a_corrupt_file_are_named(tmp_path):
    other = tmp_path / "convrnn.npz"
    save_npz(ConvRNN(input_size=64), other)
    with pytest.raises(ValueError, match="holds a ConvRNN; this needs ThesisCNN weights"):
        load_model(other)
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(shipped_weights("marker").read_bytes()[:5000])
    with pytest.raises(ValueError, match="corrupt.npz: not a readable weights file"):
        load_model(corrupt)
    with pytest.raises(ValueError, match="weights file not found"):
        load_model(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="object name must be a non-empty string"):
        load_model(object_name="")
