"""Where the robot description lives and what it says: one URDF for Pinocchio and MuJoCo."""
from __future__ import annotations

from pathlib import Path


def urdf_dir(package: Path = Path(__file__).resolve().parent) -> Path:
    """The folder of the robot description: the copy an installed wheel carries (`package`/urdf/,
    put there by setup.py), else the repository's top-level urdf/ beside the package (the source
    tree, an editable install)."""
    packaged = package / "urdf"
    return packaged if packaged.is_dir() else package.parent / "urdf"


URDF_DIR = urdf_dir()
LWR_URDF = URDF_DIR / "lwr4plus_sweeper.urdf"
JOINT_NAMES = ("a1", "a2", "e1", "a3", "a4", "a5", "a6")


def check_urdf(path: str | Path) -> Path:
    """Return `path` as a Path if it names a readable, well-formed URDF; raise ValueError otherwise."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"URDF not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"URDF {path} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise ValueError(f"URDF {path}: root element is <{root.tag}>, expected <robot>")
    return path


MIN_JOINTS = 2


def load_pinocchio(path: str | Path = LWR_URDF):
    """Build a fixed-base Pinocchio model from a URDF; errors name the file."""
    import pinocchio as pin

    path = check_urdf(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"URDF {path} could not be loaded by Pinocchio: {exc}") from None
    # an arm of one joint or none is no arm: Pinocchio's data of a model without joints crashes the
    # process, and the IK's Jacobian of one joint is a vector where it takes a matrix
    if model.nq < MIN_JOINTS:
        raise ValueError(f"URDF {path}: {model.nq} moving joint(s); an arm needs at least {MIN_JOINTS}")
    return model
