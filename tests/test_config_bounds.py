"""Safety-relevant configuration has hard bounds: no value switches a protection off."""
import subprocess
import sys
from dataclasses import fields

import numpy as np
import pytest

from lwr_control.config import SweepConfig, GateConfig
from lwr_control.episode import Stack
from safety import SafetyGate, lwr4plus_limits
from safety.bounds import BOUNDS


def test_a_watchdog_age_of_1e9_s_is_refused_naming_the_field_and_its_bound():
    with pytest.raises(ValueError) as error:
        SweepConfig(perception_timeout=1e9)
    print("\n" + str(error.value))
    assert "config field 'perception_timeout'" in str(error.value) and "(0, 0.5] s" in str(error.value)


@pytest.mark.parametrize("name, value", [("margin", 0.0), ("max_target_step", 10.0), ("following_error", 1e9),
                                         ("following_time", 5.0), ("workspace_height", 100.0),
                                         ("contact_allowance", 1.0), ("max_target_step", float("inf")),
                                         ("following_error", float("nan")), ("margin", "0.02"), ("margin", True),
                                         ("max_hold", 5.0), ("max_hold", -0.1)])
def test_a_gate_setting_outside_its_bound_is_refused(name, value):
    with pytest.raises(ValueError, match=f"config field 'gate.{name}'"):
        GateConfig(**{name: value})


def test_every_gate_setting_has_a_bound_and_the_defaults_lie_within():
    for f in fields(GateConfig):
        assert BOUNDS[f.name].admits(getattr(GateConfig(), f.name)), f.name
    assert BOUNDS["max_age"].admits(SweepConfig().perception_timeout)


def test_the_gate_itself_refuses_ages_and_rate_bounds_that_switch_its_checks_off():
    lim, q0 = lwr4plus_limits(), np.array([0.0, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0])
    with pytest.raises(ValueError, match=r"max_age\['perception'\] = 1000000000.0 is outside"):
        SafetyGate(lim, 0.002, q0, max_age={"perception": 1e9})
    with pytest.raises(ValueError, match="max_target_step = 5.0 is outside"):
        SafetyGate(lim, 0.002, q0, max_target_step=5.0)


def test_the_stack_builds_its_gate_from_the_gate_table():
    stack = Stack(SweepConfig(video=False, gate=GateConfig(following_error=0.03, max_target_step=0.1)))
    gate = stack.gate()
    assert [c.name for c in gate.measurement_checks] == ["following-error", "measured-workspace"]
    assert gate.measurement_checks[0].bound == 0.03 and gate.measurement_checks[0].ticks == 5
    assert gate.target_checks[1].max_step[0] == 0.1


def test_toml_with_only_an_episode_table_loads_unchanged_and_a_gate_table_is_read(tmp_path):
    old = tmp_path / "old.toml"
    old.write_text("[episode]\nduration = 4.0\nperception_timeout = 0.3\n")
    config = SweepConfig.from_toml(old)
    assert config.duration == 4.0 and config.perception_timeout == 0.3 and config.gate == GateConfig()
    new = tmp_path / "new.toml"
    new.write_text("[episode]\nduration = 4.0\n[gate]\nfollowing_error = 0.08\n")
    assert SweepConfig.from_toml(new).gate.following_error == 0.08


@pytest.mark.parametrize("text, message", [
    ("[episode]\nperception_timeout = 1e9\n", "config field 'perception_timeout' = 1000000000.0 is outside"),
    ("[gate]\nmax_target_step = 3.0\n", "config field 'gate.max_target_step' = 3.0 is outside"),
    ("[gate]\nwatchdog = 3.0\n", "unknown field(s) ['watchdog'] in [gate]"),
    ("[safety]\nmargin = 0.0\n", "unknown table(s) ['safety']"),
    ("gate = 3\n", "'gate' must be a table"),
    ("[episode]\nvideo = \"no\"\n", "config field 'video' must be true or false"),
])
def test_a_bad_config_file_is_one_line_and_exit_2(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", "lwr_control.cli", "run", "--policy", "straight", "--config", str(path),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_one_configuration_composes_the_gate_ik_filter_and_scene_tables(tmp_path):
    path = tmp_path / "all.toml"
    path.write_text("[episode]\nduration = 3.0\n[gate]\nmargin = 0.03\n[ik]\nmax_iterations = 50\n"
                    "[filter]\nalpha = 0.5\n[scene]\nregion_min = [0.51, -0.09]\n")
    config = SweepConfig.from_toml(path)
    assert (config.duration, config.gate.margin, config.ik.max_iterations, config.filter.alpha) == (3.0, 0.03, 50, 0.5)
    assert config.scene.region_min == (0.51, -0.09)
    stack = Stack(config)
    assert stack.layout is config.scene and stack.ik.config.max_iterations == 50


@pytest.mark.parametrize("text, message", [
    ("[filter]\nconfidence_gate = false\n", "'filter.confidence_gate' cannot be switched off"),
    ("[filter]\njump_rejection = false\n", "'filter.jump_rejection' cannot be switched off"),
    ("[filter]\nmin_confidence = 0.0\n", "'filter.min_confidence' = 0.0 is outside its hard bound"),
    ("[episode]\nphysics_dt = 0.003\n", "must be a whole multiple of 'physics_dt'"),
    ("[scene]\nhome = [5.0, 5.0, 0.0]\n", "must lie on the table"),
    ("[ik]\nmax_iterations = 0\n", r"max_iterations must be an integer in \[1, 100000\]"),
    ("[ik]\nmax_iterations = 100000000000000000000000\n", r"max_iterations must be an integer in \[1, 100000\]"),
    ("[ik]\nmax_step = 1e300\n", "max_step must be at most pi rad"),
])
def test_a_part_that_would_switch_a_protection_off_or_break_the_rates_is_refused(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as error:
        SweepConfig.from_toml(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize("text, message", [
    ("[filter]\nconfirm_frames = 1\n", "'filter.confirm_frames' = 1 is outside its hard bound"),
    ("[filter]\nmax_rejections = 1\n", "'filter.max_rejections' = 1 is outside its hard bound"),
    ("[filter]\nmax_jump_px = 1e9\n", "'filter.max_jump_px' = 1000000000.0 is outside its hard bound"),
    ("[scene]\ntable_min = [-1e9, -0.75]\n", "'scene.table_min' must lie within 1.5 m"),
    ("[episode]\nperception_timeout = 0.05\n", "must exceed the age of a frame"),
    ("[episode]\ncontrol_dt = 0.05\nphysics_dt = 0.05\ncamera_fps = 10.0\n", "'gate.following_time'"),
    ("[episode]\ncontrol_dt = 1e-6\nphysics_dt = 1e-6\n", "'control_dt' = 1e-06 lies outside"),
    ("[episode]\ndmp_tau = 1e-9\n", "'dmp_tau' = 1e-09 lies outside"),
    ("[episode]\ndmp_alpha = 1e9\n", "'dmp_alpha' = 1000000000.0 lies outside"),
    ("[episode]\nduration = 5000.0\n", "'duration' must be at most 3600 s, got 5000"),
    ("[episode]\nduration = 1" + "0" * 400 + "\n", "'duration' must be a positive number"),
    ("[episode]\ncamera_fps = 1" + "0" * 400 + "\n", "'camera_fps' must be a positive number"),
    ("[episode]\ncontrol_dt = 5e-324\n", "'control_dt' = 5e-324 lies outside"),
    ("[episode]\nphysics_dt = 5e-324\n", "'physics_dt' = 5e-324 lies outside"),
    ("[episode]\nduration = 5e-324\n", "'duration' must be at least one control tick"),
    ("[gate]\nmargin = 1" + "0" * 400 + "\n", "'gate.margin'"),
    ("[scene]\ndustpan_wall = [0.0, 0.0]\n", "'scene.dustpan_wall' = \\[0.0, 0.0\\] must lie in"),
    ("[scene]\ndustpan_inner = [-0.2, -0.1]\n", "'scene.dustpan_inner'"),
])
def test_no_filter_scene_or_rate_setting_opens_a_protection(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        SweepConfig.from_toml(path)
