import sys
from pathlib import Path

import pytest

from lwr_control.ik import IK
from lwr_control.robot import LWR_URDF

PANDA_URDF = (Path(sys.prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
              / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / "panda_description" / "urdf"
              / "panda.urdf")


@pytest.fixture(scope="session")
def lwr_ik() -> IK:
    return IK.from_urdf(LWR_URDF, "tool")


@pytest.fixture(scope="session")
def panda_ik() -> IK:
    if not PANDA_URDF.is_file():
        pytest.fail(f"example-robot-data's Panda is missing at {PANDA_URDF}")
    return IK.from_urdf(PANDA_URDF, "panda_hand_tcp")



@pytest.fixture
def private_stop_button(tmp_path, monkeypatch):
    """A stop socket (and perception secrets) of this test's own: another controller of this user
    running beside the tests does not take its presses."""
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))


@pytest.fixture
def crashed_copy():
    """copy(folder, to): a copy of an output folder whose run crashed after its first episode, in the
    middle of writing the second one's line of episodes.jsonl."""
    import shutil

    def copy(folder: Path, to: Path) -> Path:
        shutil.copytree(folder, to)
        lines = (to / "episodes.jsonl").read_text().splitlines()
        (to / "episodes.jsonl").write_text(lines[0] + "\n" + lines[1][:30])
        return to
    return copy
