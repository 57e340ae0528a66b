"""The package as `pip install .` makes it: what the wheel carries, where the robot description is
found, the version and `python -m lwr_control`."""
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib import metadata
from pathlib import Path

from lwr_control.cli import package_version
from lwr_control.robot import LWR_URDF, urdf_dir

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("pyproject.toml", "setup.py", "README.md", "LICENSE", "lwr_control", "perception", "dmp", "safety", "urdf")


def test_the_wheel_carries_the_urdf_the_teacher_and_every_weight(tmp_path):
    """A wheel built from a copy of the sources (the build leaves nothing in the work tree)."""
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(ROOT / name, src / name)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = (tmp_path / "out").glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    wanted = ({f"lwr_control/urdf/{p.name}" for p in (ROOT / "urdf").glob("*.urdf")}
              | {f"perception/data/{p.name}" for p in (ROOT / "perception" / "data").glob("*.npz")}
              | {"lwr_control/data/teacher.npz", "lwr_control/robot.py"})
    assert len(wanted) >= 7 and wanted <= names, sorted(wanted - names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)


def test_the_packaged_urdf_is_found_first_and_the_repository_one_otherwise(tmp_path):
    package = tmp_path / "site" / "lwr_control"
    package.mkdir(parents=True)
    assert urdf_dir(package) == tmp_path / "site" / "urdf"  # a source tree: urdf/ beside the package
    (package / "urdf").mkdir()
    assert urdf_dir(package) == package / "urdf"            # an installed wheel: the copy inside it


def test_run_from_the_source_tree_the_lwr_is_the_repositorys():
    assert LWR_URDF == ROOT / "urdf" / "lwr4plus_sweeper.urdf" and LWR_URDF.is_file()


def test_lwr_version_prints_the_package_version():
    r = subprocess.run([sys.executable, "-m", "lwr_control", "--version"], capture_output=True, text=True, timeout=120)
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert r.returncode == 0 and r.stdout.strip() == f"lwr {project['version']}", r.stdout + r.stderr


def test_without_an_installed_package_the_version_is_pyprojects(monkeypatch):
    def not_installed(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", not_installed)
    assert package_version() == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


def test_python_m_lwr_control_runs_the_cli():
    r = subprocess.run([sys.executable, "-m", "lwr_control", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("usage: lwr") and "--version" in r.stdout, r.stderr
