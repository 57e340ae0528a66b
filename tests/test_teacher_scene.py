"""A teacher is tied to the scene it was taught in: `lwr teach` records it, and a teacher of
another scene is refused as a policy and left out as the reference (episode/teacher_file.py)."""
import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from dmp import TaskParameterizedGMR
from lwr_control.config import SweepConfig
from lwr_control.episode import Stack
from lwr_control.episode.teacher_file import load_teacher, teacher_context
from lwr_control.tools import teaching

MOVED = "[episode]\nduration = 1.0\n[scene]\ndustpan_center = [0.40, -0.45]\n"


def lwr(*args):
    return subprocess.run([sys.executable, "-m", "lwr_control.cli", *args], capture_output=True, text=True,
                          timeout=300)


def demonstrations(n=4):
    s = np.linspace(1.0, 0.01, 60)
    return [teaching.Demonstration(np.array([0.5 + 0.02 * k, 0.0]), s, np.column_stack([np.sin(3 * s + k)] * 3),
                                   np.tile([0.5 + 0.02 * k, 0.0], (60, 1)), True) for k in range(n)]


def saved_teacher(path, config):
    teacher = teaching.fit_teacher(demonstrations(), n_components=2)
    teacher.context = teacher_context(config)
    teacher.save(path)
    return path


def test_a_teacher_keeps_its_context_through_save_and_load_and_a_malformed_one_is_named(tmp_path):
    teacher = teaching.fit_teacher(demonstrations(), n_components=2)
    teacher.save(tmp_path / "plain.npz")
    assert TaskParameterizedGMR.load(tmp_path / "plain.npz").context is None
    teacher.context = {"scene": {"home": [0.3, 0.4, -1.5]}}
    teacher.save(tmp_path / "t.npz")
    loaded = TaskParameterizedGMR.load(tmp_path / "t.npz")
    assert loaded.context == teacher.context
    assert np.array_equal(loaded.predict(0.5, [0.5, 0.0]), teacher.predict(0.5, [0.5, 0.0]))
    with np.load(tmp_path / "t.npz") as f:
        arrays = dict(f)
    for bad in ("[1, 2]", "{not json"):
        np.savez(tmp_path / "bad.npz", **{**arrays, "context": np.array(bad)})
        with pytest.raises(ValueError, match="teacher file .*bad.npz: .*"):
            TaskParameterizedGMR.load(tmp_path / "bad.npz")


def test_teach_records_the_scene_of_its_config(tmp_path, monkeypatch):
    monkeypatch.setattr(teaching, "map_on_stacks", lambda func, starts, config, **kwargs: demonstrations())
    (tmp_path / "moved.toml").write_text(MOVED)
    config = SweepConfig.from_toml(tmp_path / "moved.toml")
    teaching.teach(tmp_path / "t.npz", config, per_side=2, n_components=2)
    context = TaskParameterizedGMR.load(tmp_path / "t.npz").context
    assert context == teacher_context(config) and context["scene"]["dustpan_center"] == [0.40, -0.45]
    assert context["episode"] == {"dmp_K": config.dmp_K, "dmp_tau": config.dmp_tau, "dmp_alpha": config.dmp_alpha}
    load_teacher(tmp_path / "t.npz", config)   # holds where it was taught
    with pytest.raises(ValueError, match=r"taught in another scene: episode.dmp_K 300.0, not 100.0"):
        load_teacher(tmp_path / "t.npz", replace(config, dmp_K=100.0))   # F is the forcing term of its K
    with pytest.raises(ValueError, match=r"taught in another scene: scene.dustpan_center \[0.4, -0.45\], "
                                         r"not \[0.37, -0.45\]"):
        load_teacher(tmp_path / "t.npz", SweepConfig())


def test_the_shipped_teacher_is_refused_as_a_policy_in_a_moved_scene_and_is_no_reference_there(tmp_path):
    (tmp_path / "moved.toml").write_text(MOVED)
    (tmp_path / "table.toml").write_text("[scene]\ntable_max = [0.95, 0.75]\n")
    moved = Stack(SweepConfig.from_toml(tmp_path / "moved.toml"))
    with pytest.raises(ValueError, match="teacher.npz was taught in another scene: scene.dustpan_center"):
        moved.teacher()
    assert moved.reference() is None
    # the table's size shapes no demonstration; the shipped scene itself is the file's, context or not
    for config in (SweepConfig.from_toml(tmp_path / "table.toml"), SweepConfig()):
        stack = Stack(config)
        assert stack.teacher() is not None and stack.reference() is not None


@pytest.mark.parametrize("command", [["run", "--policy", "teacher"], ["eval", "--policy", "teacher"],
                                     ["dataset", "generate", "--motions", "1"]])
def test_a_teacher_of_another_scene_is_one_line_before_anything_is_written(tmp_path, command):
    (tmp_path / "moved.toml").write_text(MOVED)
    r = lwr(*command, "--config", str(tmp_path / "moved.toml"), "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "taught in another scene: scene.dustpan_center [0.37, -0.45], not [0.4, -0.45]" in r.stderr
    assert "--teacher T.npz" in r.stderr and not (tmp_path / "out").exists()


def test_a_teacher_taught_in_the_moved_scene_runs_there(tmp_path):
    (tmp_path / "moved.toml").write_text(MOVED)
    teacher = saved_teacher(tmp_path / "t.npz", SweepConfig.from_toml(tmp_path / "moved.toml"))
    r = lwr("eval", "--policy", "teacher", "--config", str(tmp_path / "moved.toml"), "--teacher", str(teacher),
            "--episodes", "1", "--workers", "1", "--json")
    assert r.returncode == 0, r.stderr
    episode = json.loads(r.stdout)["episodes"][0]
    assert episode["violations"] == 0
    assert episode["forcing_error"] == [0.0, 0.0, 0.0]   # the teacher of this scene is its own reference
