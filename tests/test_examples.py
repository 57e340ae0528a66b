"""Every script in examples/ runs from a fresh interpreter and prints what its docstring promises."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXPECTED = {  # a line each script must print, with the figure that shows it worked
    "perceive_one_frame.py": "confidence 1.00",
    "dmp_rollout.py": "2000 ticks",
    "ik_solve.py": "converged: True",
    "gate_clamps_bad_targets.py": "a NaN target: fault:finite",
    "gym_env.py": "success True",
    "one_episode.py": "'success': True, 'stop_reason': None, 'violations': 0",
}


def test_every_example_is_checked():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_runs(name, tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl")
    done = subprocess.run([sys.executable, str(EXAMPLES / name)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert EXPECTED[name] in done.stdout, done.stdout
