"""The architecture as tests: which package may import which, and code short enough to read at once."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
OURS = ("dmp", "perception", "safety", "lwr_control")
# what each package may import of ours besides itself; data flows one way
ALLOWED = {"dmp": set(), "perception": set(), "safety": set(), "lwr_control": {"dmp", "perception", "safety"}}
MAX_FUNCTION_LINES = 70
MAX_MODULE_LINES = 450
MAX_TOP_LEVEL_MODULES = 10


def _sources(package: str):
    return sorted((ROOT / package).rglob("*.py"))


def _imported(source: Path) -> set[str]:
    """The top-level names of every absolute import in a file (relative ones stay in the package)."""
    names = set()
    for node in ast.walk(ast.parse(source.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", OURS)
def test_a_package_imports_only_what_the_data_flow_allows(package):
    for source in _sources(package):
        wrong = (_imported(source) & set(OURS)) - ALLOWED[package] - {package}
        assert not wrong, f"{source.relative_to(ROOT)} imports {sorted(wrong)}"


def test_the_rule_sees_a_forbidden_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from lwr_control.episode import Stack\n")
    assert "lwr_control" in _imported(bad)


@pytest.mark.parametrize("package", OURS)
def test_functions_and_modules_are_short_enough_to_read(package):
    for source in _sources(package):
        text = source.read_text()
        where = source.relative_to(ROOT)
        assert text.count("\n") <= MAX_MODULE_LINES, f"{where}: {text.count(chr(10))} lines"
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                assert length <= MAX_FUNCTION_LINES, f"{where}:{node.lineno} {node.name}: {length} lines"


def test_lwr_control_keeps_its_rooms():
    modules = [p.name for p in (ROOT / "lwr_control").glob("*.py")]
    assert len(modules) <= MAX_TOP_LEVEL_MODULES, modules
    for room in ("world", "policies", "episode", "tools", "cli"):
        assert (ROOT / "lwr_control" / room / "__init__.py").is_file(), room
