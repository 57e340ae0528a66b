"""Results that stream and resume: episodes.jsonl line by line, --resume after a kill, --shard I/N
whose shares add up to the whole run, a killed worker costing one retried episode."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from lwr_control import cli
from lwr_control.config import SweepConfig
from lwr_control.tools.datasets import generate
from lwr_control.tools.evaluation import evaluate
from lwr_control.tools.jsonl_results import read_records
from lwr_control.tools.kill_switch import ENV
from lwr_control.tools.shards import Shard, parse_shard

QUICK = SweepConfig(video=False, duration=2.0)   # straight's sweep is cut short: a cheap episode


def _eval(out, episodes=3, **kw):
    return evaluate("straight", episodes, seed=4, objects=["marker"], config=QUICK, workers=1, out=out, **kw)


def _timeless(records):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in records]


def test_shards_are_disjoint_and_cover_the_run():
    shards = [parse_shard(f"{i}/3") for i in range(3)]
    assert shards[1] == Shard(1, 3) and str(shards[2]) == "2/3"
    assert sorted(i for s in shards for i in range(10) if s.holds(i)) == list(range(10))
    for bad in ("3/2", "-1/2", "0/0", "1", "a/b"):
        with pytest.raises(ValueError, match=bad):
            parse_shard(bad)


def test_a_cut_short_last_line_is_dropped_and_cut_from_the_file(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"index": 2, "success": true}\n{"index": 0, "succ')
    assert read_records(path) == {2: {"index": 2, "success": True}}
    assert path.read_text() == '{"index": 2, "success": true}\n'
    path.write_text('{"index": 2}\nnot json\n{"index": 0}\n')
    with pytest.raises(ValueError, match="line 2 is not a record of a run"):
        read_records(path)
    complete = '{"index": 2}\n{"note": "a hand\'s, complete"}\n'   # not cut short: named, and the file kept
    path.write_text(complete)
    with pytest.raises(ValueError, match="line 2 is not a record of a run"):
        read_records(path)
    assert path.read_text() == complete


def test_a_line_of_an_episode_past_the_run_is_refused_by_its_number(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"index": 2}\n{"index": 0}\n')
    assert sorted(read_records(path, range(3))) == [0, 2]
    for index, shown in (("3", "3"), ("-1", "-1"), ("1.5", "1.5"), ('"1"', "'1'"), ("true", "True")):
        path.write_text('{"index": 2}\n{"index": %s}\n' % index)
        with pytest.raises(ValueError, match=f"line 2: index {shown} is not an episode of this run"):
            read_records(path, range(3))


def test_a_line_with_a_number_no_run_writes_is_refused_and_the_file_kept(tmp_path):
    path = tmp_path / "episodes.jsonl"
    for value in ("NaN", "Infinity", "-Infinity", "1e999"):
        text = '{"index": 0, "final_distance_m": %s}\n{"index": 1}\n' % value
        path.write_text(text)
        with pytest.raises(ValueError, match="line 1 holds a number that is not finite"):
            read_records(path, range(3))
        assert path.read_text() == text
    path.write_text('{"index": 0}\n{"index": 1, "final_distance_m": NaN')   # a cut-short last line, as before
    assert read_records(path, range(3)) == {0: {"index": 0}}


def test_a_line_of_another_seed_or_with_a_success_not_true_or_false_is_refused(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"index": 0, "seed": 4, "success": true}\n{"index": 1, "seed": 5, "success": true}\n')
    with pytest.raises(ValueError, match="line 2: seed 5, not this run's 4"):
        read_records(path, range(3), seed=4)
    path.write_text('{"index": 0, "seed": 4, "success": "maybe"}\n')
    with pytest.raises(ValueError, match="line 1: 'success' is 'maybe', not true or false"):
        read_records(path, range(3), seed=4)


def test_a_resume_with_a_line_past_the_run_is_refused_and_runs_nothing(tmp_path):
    out = tmp_path / "ev"
    _eval(out, episodes=2)
    with open(out / "episodes.jsonl", "a") as lines:
        lines.write('{"index": 5, "seed": 4, "success": true}\n')
    before = (out / "episodes.jsonl").read_text()
    with pytest.raises(ValueError, match=r"episodes.jsonl: line 3: index 5 is not an episode of this run \(0 to 1\)"):
        _eval(out, episodes=2, resume=True)
    assert (out / "episodes.jsonl").read_text() == before


def test_a_resume_with_a_line_a_hand_cut_down_is_one_line_naming_the_file(tmp_path):
    out = tmp_path / "ev"
    _eval(out, episodes=2)
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text(lines[0] + '\n{"index": 1, "seed": 4, "success": true}\n')
    with pytest.raises(ValueError, match=r"episodes.jsonl: a line lacks a field of a record") as info:
        _eval(out, episodes=2, resume=True)
    assert "\n" not in str(info.value)


def test_a_resumed_run_and_the_shards_give_the_records_of_the_whole_run(tmp_path, crashed_copy):
    whole = _eval(tmp_path / "whole")
    lines = (tmp_path / "whole" / "episodes.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["index"] for line in lines) == [0, 1, 2]
    assert all(json.loads(line)["seed"] == 4 for line in lines)
    resumed = _eval(crashed_copy(tmp_path / "whole", tmp_path / "crashed"), resume=True)
    assert resumed["timing"]["episodes_run"] == 2
    assert _timeless(resumed["episodes"]) == _timeless(whole["episodes"])
    assert [r["index"] for r in resumed["episodes"]] == [0, 1, 2]
    shares = [_eval(tmp_path / f"shard{i}", shard=Shard(i, 2))["episodes"] for i in range(2)]
    assert [[r["index"] for r in s] for s in shares] == [[0, 2], [1]]
    assert sorted(_timeless(shares[0] + shares[1]), key=lambda r: r["index"]) == _timeless(whole["episodes"])
    # the merge: the shards' lines beside one shard's run.json, resumed: nothing runs
    merged = tmp_path / "merged"
    shutil.copytree(tmp_path / "shard0", merged)
    with open(merged / "episodes.jsonl", "a") as f:
        f.write((tmp_path / "shard1" / "episodes.jsonl").read_text())
    summary = _eval(merged, resume=True)
    assert summary["timing"]["episodes_run"] == 0
    assert _timeless(summary["episodes"]) == _timeless(whole["episodes"])


def test_a_resume_with_other_settings_or_of_another_command_is_refused(tmp_path, capsys):
    out = tmp_path / "ev"
    _eval(out, episodes=1)
    assert cli.main(["eval", "--policy", "teacher", "--episodes", "1", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "other settings" in err and "policy straight, not teacher" in err
    assert cli.main(["eval", "--policy", "straight", "--episodes", "1", "--out", str(out)]) == 2
    assert "holds an earlier evaluation" in capsys.readouterr().err
    (tmp_path / "ds").mkdir()
    (tmp_path / "ds" / "dataset.json").write_text("{}")
    assert cli.main(["eval", "--out", str(tmp_path / "ds"), "--resume"]) == 2
    assert "holds the output of lwr dataset generate" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["eval", "--shard", "3/2"])
    assert exc.value.code == 2 and "argument --shard" in capsys.readouterr().err


def test_eval_runs_the_settings_of_config_and_a_resume_under_the_shipped_ones_is_refused(tmp_path, capsys):
    (tmp_path / "short.toml").write_text("[episode]\nduration = 2.0\n")   # QUICK's
    out, api = tmp_path / "ev", _eval(tmp_path / "api", episodes=1)
    argv = ["eval", "--policy", "straight", "--episodes", "1", "--seed", "4", "--workers", "1", "--out", str(out)]
    assert cli.main([*argv, "--config", str(tmp_path / "short.toml")]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert _timeless(summary["episodes"]) == _timeless(api["episodes"])
    capsys.readouterr()
    assert cli.main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "episode.duration 2.0, not 10.0" in err
    # a camera policy sees its frames a period later when they are pipelined: other records
    (tmp_path / "unpiped.toml").write_text("[episode]\nduration = 2.0\npipelined_frames = false\n")
    assert cli.main([*argv, "--config", str(tmp_path / "unpiped.toml"), "--resume"]) == 2
    assert "episode.pipelined_frames (none), not false" in capsys.readouterr().err


def test_generate_records_the_settings_of_config_and_a_resume_under_the_shipped_ones_is_refused(tmp_path, capsys):
    (tmp_path / "short.toml").write_text("[episode]\nduration = 2.0\n")
    out = tmp_path / "ds"
    argv = ["dataset", "generate", "--motions", "1", "--seed", "3", "--workers", "1", "--out", str(out)]
    assert cli.main([*argv, "--config", str(tmp_path / "short.toml")]) == 0
    assert read_records(out / "episodes.jsonl")[0]["frames"] == 60   # 2 s at 30 frames a second, not 10 s
    capsys.readouterr()
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "episode.duration 2.0, not 10.0" in err


def test_a_killed_worker_costs_one_retried_episode_and_twice_a_worker_died_record(tmp_path, monkeypatch):
    reference = _eval(None, episodes=3)["episodes"]
    monkeypatch.setenv(ENV, f"1:{tmp_path / 'killed-once'}")
    once = evaluate("straight", 3, seed=4, objects=["marker"], config=QUICK, workers=2, out=tmp_path / "once")
    assert (tmp_path / "killed-once").exists()   # the worker of episode 1 was killed, then it ran again
    assert _timeless(once["episodes"]) == _timeless(reference) and once["workers_died"] == 0
    monkeypatch.setenv(ENV, "1")   # killed every time: tried twice, then recorded as lost
    always = evaluate("straight", 3, seed=4, objects=["marker"], config=QUICK, workers=2, out=tmp_path / "always")
    lost = always["episodes"][1]
    assert lost["worker_died"] and lost["stop_reason"] == "worker_died" and not lost["success"]
    assert always["workers_died"] == 1 and always["safety"]["stops"] == 0   # a crash is no safety stop
    assert _timeless([always["episodes"][i] for i in (0, 2)]) == _timeless([reference[i] for i in (0, 2)])
    assert read_records(tmp_path / "always" / "episodes.jsonl")[1]["worker_died"]


def test_generate_writes_a_line_per_motion_and_shards_fill_one_dataset(tmp_path):
    out = tmp_path / "ds"
    first = generate(out, 2, "marker", seed=3, config=QUICK, workers=1, shard=Shard(0, 2))
    assert (first["recorded"], first["kept"]) == (1, 0) and sorted(p.name for p in out.glob("motion_*")) == ["motion_000"]
    second = generate(out, 2, "marker", seed=3, config=QUICK, workers=1, shard=Shard(1, 2))
    assert (second["recorded"], second["kept"]) == (1, 0)
    lines = read_records(out / "episodes.jsonl")
    assert sorted(lines) == [0, 1] and {lines[0]["seed"], lines[1]["seed"]} == {3}
    assert all(isinstance(r["success"], bool) and r["final_distance_m"] > 0 and r["frames"] == 60
               for r in lines.values())
    again = generate(out, 2, "marker", seed=3, config=QUICK, workers=1)
    assert (again["recorded"], again["kept"]) == (0, 2)
    (out / "episodes.jsonl").unlink()   # motions complete without their lines: the lines come from motion.json
    generate(out, 2, "marker", seed=3, config=QUICK, workers=1)
    assert read_records(out / "episodes.jsonl") == lines


def test_an_eval_killed_mid_run_and_resumed_gives_the_records_of_an_uninterrupted_run(tmp_path):
    out, args = tmp_path / "ev", ["eval", "--policy", "straight", "--episodes", "4", "--seed", "2", "--workers", "2"]
    proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    lines, t = out / "episodes.jsonl", time.monotonic()
    while not (lines.is_file() and lines.read_text().count("\n") >= 1):
        assert proc.poll() is None and time.monotonic() - t < 120, "no episode finished"
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)   # its workers notice by themselves (parallel.py) and end
    proc.wait()
    done = len(read_records(lines))
    assert 1 <= done < 4 and not (out / "summary.json").exists()
    resumed = evaluate("straight", 4, seed=2, objects=["marker"], config=SweepConfig(video=False), workers=1,
                       out=out, resume=True)
    whole = evaluate("straight", 4, seed=2, objects=["marker"], config=SweepConfig(video=False), workers=1)
    assert resumed["timing"]["episodes_run"] == 4 - done
    assert _timeless(resumed["episodes"]) == _timeless(whole["episodes"])
    assert sorted(read_records(lines)) == [0, 1, 2, 3]
