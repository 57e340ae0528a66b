"""The README's results are the JSON files under docs/results/, each written by the command it holds.

A README table row that names `docs/results/NAME.json` must show that file's figures as the file
has them: an evaluation's successes out of its episodes and its mean pixel error (a sort
evaluation's episodes all sorted and share of objects sorted), a score's position error and
forcing accuracy (rounded as the row prints them).
"""
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
ROW = re.compile(r"^\|.*\|\s*$")
SOURCE = re.compile(r"docs/results/([\w.-]+\.json)")


def _rows():
    rows = []
    for line in (ROOT / "README.md").read_text().splitlines():
        if ROW.match(line):
            rows += [(line, name) for name in SOURCE.findall(line)]
    return rows


def figures(result: dict) -> list[str]:
    """The strings a row citing this result must contain."""
    if result.get("task") == "sort":  # lwr eval --task sort
        n = len(result["episodes"])
        return [f"{round(result['all_sorted_rate'] * n)}/{n}", f"{100 * result['object_sorted_rate']:.1f} %",
                f"{result['safety']['violations']} violations"]
    if "episodes" in result:  # lwr eval
        shown = [f"{result['successes']}/{len(result['episodes'])}"]
        px = result.get("pixel_error")
        if px:
            shown.append(f"{px['horizontal']:.2f} / {px['vertical']:.2f}")
        return shown + [f"{result['safety']['violations']} violations"]
    part = result["validation"]  # lwr score
    px, acc = part["position_px"], part["forcing_accuracy"]
    return [f"{px['horizontal']:.2f} / {px['vertical']:.2f}", " / ".join(f"{a:.1f}" for a in acc)]


def test_the_readme_cites_results():
    assert len(_rows()) >= 4


@pytest.mark.parametrize("line,name", _rows())
def test_a_readme_row_shows_its_file(line, name):
    result = json.loads((RESULTS / name).read_text())
    for shown in figures(result):
        assert shown in line, f"README row citing {name} lacks {shown!r}: {line}"


@pytest.mark.parametrize("path", sorted(RESULTS.glob("*.json")), ids=lambda p: p.name)
def test_every_result_names_its_command(path):
    command = json.loads(path.read_text()).get("command", "")
    assert command.startswith("lwr "), f"{path.name}: no command"
