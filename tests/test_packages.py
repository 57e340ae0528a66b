"""The design card's import names (dmp, perception, safety) clash with PyPI packages: make sure ours load."""
from pathlib import Path

import dmp
import lwr_control
import perception
import safety

ROOT = Path(__file__).resolve().parent.parent


def test_top_level_packages_come_from_this_project():
    for module in (dmp, perception, safety, lwr_control):
        assert Path(module.__file__).resolve().parent.parent == ROOT, module.__file__


def test_lower_layers_never_import_the_control_package():
    for package in ("dmp", "perception", "safety"):
        for source in (ROOT / package).rglob("*.py"):
            text = source.read_text()
            assert "import lwr_control" not in text and "from lwr_control" not in text, source
