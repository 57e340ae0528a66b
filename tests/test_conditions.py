"""perception.conditions: results grouped by the scene's texture, light, camera offset, clutter and noise."""
import pytest

from perception.conditions import FACTORS, episode_summary, levels, plot_conditions, tabulate


def _scenery(family="wood", intensities=(0.6, 0.3), offset=(0, 0, 0, 0, 0, 0), distractors=0, noise=0.0):
    return {"table": {"family": family}, "lights": [{"intensity": i} for i in intensities],
            "camera_offset": list(offset), "effects": {"noise": noise}, "distractors": [{}] * distractors}


def test_levels_bin_each_factor():
    today = levels(_scenery("today"))
    assert today == {"texture": "today", "light": "0.8-1.2x", "camera_offset": "0", "distractors": "0", "noise": "0"}
    hard = levels(_scenery("plain", (0.3,), (0.012, 0, 0, 0, 0, 0.4), 3, 3.5))
    assert hard == {"texture": "plain", "light": "<0.8x", "camera_offset": "1-1.5", "distractors": "3",
                    "noise": "2-4"}
    # a turn counts in degrees beside a shift in centimetres, all six axes together
    assert levels(_scenery(offset=(0.003, 0, 0, 0, 0.7, 0)))["camera_offset"] == "<=1"
    assert levels(_scenery(offset=(0.01, 0, 0, 0, 1.0, 0)))["camera_offset"] == "1-1.5"
    assert levels(_scenery(offset=(0.015, -0.015, 0.015, 1.5, -1.5, 1.5)))["camera_offset"] == ">2.5"
    assert levels(_scenery(intensities=(1.2,)))["light"] == ">1.2x"


def test_tabulate_groups_episodes_and_skips_those_without_a_scenery(tmp_path):
    records = [{"success": True, "pixel_error": {"horizontal": 1.0, "vertical": 2.0}, "scenery": _scenery("wood")},
               {"success": False, "pixel_error": {"horizontal": 3.0, "vertical": 4.0}, "scenery": _scenery("wood")},
               {"success": True, "pixel_error": None, "scenery": _scenery("plain", distractors=2)},
               {"success": True, "pixel_error": None, "scenery": None}]
    table = tabulate([(r["scenery"], r) for r in records], episode_summary)
    assert set(table) == set(FACTORS)
    assert table["texture"]["wood"] == {"episodes": 2, "successes": 1, "success_rate": 0.5,
                                        "pixel_error": {"horizontal": 2.0, "vertical": 3.0}}
    assert table["texture"]["plain"]["pixel_error"] is None
    assert table["distractors"] == {"0": table["texture"]["wood"], "2": table["texture"]["plain"]}
    plot_conditions(table, tmp_path / "c.png", "test")
    assert (tmp_path / "c.png").stat().st_size > 1000
    assert tabulate([(None, records[0])], episode_summary) == {}
    with pytest.raises(ValueError, match="no result carries a scenery"):
        plot_conditions({}, tmp_path / "d.png", "test")
