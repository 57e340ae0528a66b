import subprocess
import sys

import perception


def test_public_names_resolve():
    for name in perception.__all__:
        assert getattr(perception, name) is not None, name
    from perception.preprocess import preprocess
    assert callable(preprocess)


def test_coordinate_helpers_import_without_torch():
    code = "import sys, perception; perception.to_normalized([0, 0]); assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
