import numpy as np
import pytest

from perception.filters import FilterConfig, OnlineFilter, is_jump, low_pass

ALL_OFF = {"smoothing": False, "jump_rejection": False, "confidence_gate": False}


def test_low_pass_is_eq_2_17():
    f = OnlineFilter(FilterConfig(jump_rejection=False, confidence_gate=False))
    assert np.allclose(f.update([0.1, 0.2]).position, [0.1, 0.2])    # the first prediction starts it
    assert np.allclose(f.update([0.2, 0.0]).position, [0.3 * 0.2 + 0.7 * 0.1, 0.7 * 0.2])
    assert np.allclose(low_pass(np.array([1.0]), np.array([0.0]), 0.3), [0.3])


def test_low_pass_converges_to_a_still_target():
    f = OnlineFilter(FilterConfig(jump_rejection=False, confidence_gate=False))
    f.update([0.0, 0.0])
    for _ in range(60):
        result = f.update([0.03, -0.03])
    assert np.allclose(result.position, [0.03, -0.03], atol=1e-6) and result.accepted


def test_everything_off_passes_predictions_through():
    f = OnlineFilter(FilterConfig(**ALL_OFF))
    for p in ([0.5, 0.5], [-0.9, 0.9], [0.0, 0.1]):
        result = f.update(p, confidence=0.0)
        assert np.allclose(result.position, p) and result.accepted and not f.lost


def test_a_jump_beyond_five_pixels_is_discarded():
    f = OnlineFilter(FilterConfig(smoothing=False, confidence_gate=False))
    f.update([0.0, 0.0])
    assert f.update([0.049, -0.049]).accepted                     # 4.9 px in each axis
    rejected = f.update([0.049, 0.2])                              # 24.9 px vertically
    assert not rejected.accepted and np.allclose(rejected.position, [0.049, -0.049])
    assert f.update([0.07, -0.02]).accepted                        # within 5 px of the last accepted
    assert is_jump(np.array([0.0, 0.0]), np.array([0.0, 0.0501]), 0.05)
    assert not is_jump(np.array([0.0, 0.0]), np.array([0.04, 0.04]), 0.05)  # per axis, not Euclidean


def test_consecutive_rejections_re_acquire_a_moved_object():
    f = OnlineFilter(FilterConfig(max_rejections=3, confidence_gate=False))
    f.update([0.0, 0.0])
    jumps = [[0.5, 0.5], [-0.5, 0.5], [0.5, -0.5]]   # inconsistent, so only max_rejections accepts
    assert [f.update(p).accepted for p in jumps] == [False, False, True]
    assert np.allclose(f.update([0.5, -0.5]).position, [0.5, -0.5])   # the low-pass restarted there


def test_a_confirmed_move_is_followed_after_three_frames_a_flicker_is_not():
    f = OnlineFilter(FilterConfig(smoothing=False, confidence_gate=False))   # confirm_frames 3, max 15
    f.update([0.0, 0.0])
    # a push: the object is seen 20 px away, consistently (drifting by < 5 px a frame)
    moved = [[0.2, 0.1], [0.21, 0.1], [0.22, 0.11]]
    assert [f.update(p).accepted for p in moved] == [False, False, True]
    assert np.allclose(f.update([0.22, 0.11]).position, [0.22, 0.11])
    # single-frame flickers to scattered places never agree with each other: all rejected
    flickers = [[-0.5, 0.5], [0.6, -0.4], [-0.5, -0.6], [0.7, 0.6]]
    assert not any(f.update(p).accepted for p in flickers)
    assert f.update([0.22, 0.12]).accepted


def test_a_confirmed_move_glides_through_the_low_pass():
    f = OnlineFilter(FilterConfig(confidence_gate=False))
    f.update([0.0, 0.0])
    f.update([0.2, 0.0]), f.update([0.2, 0.0])
    assert np.allclose(f.update([0.2, 0.0]).position, [0.3 * 0.2, 0.0])   # accepted, blended with alpha
    assert np.allclose(f.update([0.2, 0.0]).position, [0.2 - 0.7 ** 2 * 0.2, 0.0])


def test_an_accepted_prediction_resets_the_rejection_count():
    f = OnlineFilter(FilterConfig(max_rejections=3, confidence_gate=False, smoothing=False))
    f.update([0.0, 0.0])
    pattern = [[0.5, 0.5], [-0.5, 0.5], [0.01, 0.0], [0.5, 0.5], [-0.5, 0.5]]
    assert [f.update(p).accepted for p in pattern] == [False, False, True, False, False]


def test_low_confidence_is_flagged_lost_and_changes_nothing():
    f = OnlineFilter(FilterConfig(min_confidence=0.5, smoothing=False))
    result = f.update([0.3, 0.3], confidence=0.1)
    assert f.lost and not result.accepted and np.allclose(result.position, [0.3, 0.3])
    f.update([0.0, 0.0], confidence=0.9)
    assert not f.lost
    result = f.update([0.01, 0.01], confidence=0.2)
    assert f.lost and not result.accepted and np.allclose(result.position, [0.0, 0.0]) and result.confidence == 0.2
    assert f.update([0.02, 0.02], confidence=0.6).accepted and not f.lost


def test_reset_forgets_the_track():
    f = OnlineFilter(FilterConfig(confidence_gate=False))
    f.update([0.0, 0.0])
    f.reset()
    result = f.update([0.8, -0.8])
    assert result.accepted and np.allclose(result.position, [0.8, -0.8])


@pytest.mark.parametrize("field, value", [("alpha", 0.0), ("alpha", 1.5), ("max_jump_px", 0.0),
                                          ("max_rejections", 0), ("max_rejections", 2.5),
                                          ("confirm_frames", 0), ("confirm_frames", True),
                                          ("min_confidence", -0.1), ("min_confidence", 1.1)])
def test_invalid_configuration_names_the_field(field, value):
    with pytest.raises(ValueError, match=f"FilterConfig.{field}"):
        FilterConfig(**{field: value})


def test_config_is_frozen_and_converts_pixels():
    config = FilterConfig()
    assert config.max_jump == 0.05 and config.alpha == 0.3 and config.max_rejections == 15
    with pytest.raises(AttributeError):
        config.alpha = 0.5
