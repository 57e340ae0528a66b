"""`lwr eval --out DIR`: run.json, episodes.jsonl, summary.json and success_map.png, the starts coloured by outcome."""
import json

import imageio.v2 as imageio
import pytest

from lwr_control import cli
from lwr_control.tools.success_map import outcome


def test_eval_out_writes_the_lines_the_summary_and_a_success_map_that_decodes(tmp_path, capsys):
    out = tmp_path / "ev"
    assert cli.main(["eval", "--policy", "straight", "--episodes", "2", "--workers", "1", "--out", str(out)]) == 0
    result = json.loads((out / "summary.json").read_text())
    assert len(result["episodes"]) == 2 and result["policy"] == "straight" and "command" in result
    lines = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(lines, key=lambda r: r["index"]) == result["episodes"]
    image = imageio.imread(out / "success_map.png")
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 500
    assert image[..., :3].std() > 10   # something is drawn, not a blank canvas
    capsys.readouterr()
    # an earlier evaluation is refused before any episode runs, and kept
    assert cli.main(["eval", "--episodes", "1", "--out", str(out)]) == 2
    assert "holds an earlier evaluation" in capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text()) == result


@pytest.mark.parametrize("record, expected", [
    ({"success": True, "stop_reason": None}, "success"),
    ({"success": False, "stop_reason": None}, "miss"),
    ({"success": False, "stop_reason": "following-error: joint 2 off by 0.06 rad"}, "stop: following-error"),
    ({"success": False, "stop_reason": "stop hook"}, "stop: stop hook"),
])
def test_each_outcome_has_its_own_class(record, expected):
    assert outcome(record) == expected
