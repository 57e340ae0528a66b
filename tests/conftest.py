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


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Compile (or load) the numba kernels once, here, before any test starts worker processes: with a
    cold cache, workers compiling the same kernels at once were seen to fail reading each other's
    cache files (the gate then stops the arm with an internal error, and prints its traceback)."""
    from lwr_control.config import SweepConfig
    from lwr_control.episode import Stack
    from lwr_control.events import Fault

    stack = Stack(SweepConfig(video=False, duration=0.3))
    try:
        stack.run("cnn", "marker", stack.layout.region_point(0.5, 0.5), faults=[Fault("stop-button", 0.1)])
    finally:
        stack.close()
