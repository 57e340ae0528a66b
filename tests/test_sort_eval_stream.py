"""`lwr eval --task sort --out DIR`: episodes.jsonl line by line, --resume after a crash, --shard I/N
whose shares add up to the whole run, a killed worker costing one retried episode, a worker that
always dies recorded as worker_died while the run goes on, and --backend ray giving the local records."""
import json

import pytest

from lwr_control import cli
from lwr_control.sort.evaluation import evaluate_sort
from lwr_control.tools.backends import Backend
from lwr_control.tools.kill_switch import ENV
from lwr_control.tools.shards import Shard
from lwr_control.world.scenery import SceneOptions

POOL = ["paper_ball", "sponge"]


def _eval(out, episodes=3, workers=1, **kw):
    return evaluate_sort(episodes, 5, POOL, 2, policy="teacher", workers=workers, out=out, **kw)


def _timeless(records):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in records]


def test_a_resumed_sort_run_and_its_shards_give_the_records_of_the_whole_run(tmp_path, crashed_copy):
    whole = _eval(tmp_path / "whole")
    lines = (tmp_path / "whole" / "episodes.jsonl").read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == [0, 1, 2]
    assert all(json.loads(line)["seed"] == 5 and "success" in json.loads(line) for line in lines)
    assert json.loads((tmp_path / "whole" / "run.json").read_text())["task"] == "sort"
    resumed = _eval(crashed_copy(tmp_path / "whole", tmp_path / "crashed"), resume=True)
    assert resumed["timing"]["episodes_run"] == 2
    assert _timeless(resumed["episodes"]) == _timeless(whole["episodes"])
    assert resumed["all_sorted_rate"] == whole["all_sorted_rate"]
    shares = [_eval(tmp_path / f"shard{i}", shard=Shard(i, 2))["episodes"] for i in range(2)]
    assert [[r["index"] for r in s] for s in shares] == [[0, 2], [1]]
    assert sorted(_timeless(shares[0] + shares[1]), key=lambda r: r["index"]) == _timeless(whole["episodes"])


def test_a_killed_sort_worker_costs_one_retried_episode_and_one_that_always_dies_is_recorded(tmp_path, monkeypatch):
    whole = _eval(None, episodes=2)
    monkeypatch.setenv(ENV, f"1:{tmp_path / 'killed-once'}")
    once = _eval(tmp_path / "once", episodes=2, workers=2)  # killed in a worker process, not in this one
    assert (tmp_path / "killed-once").exists() and once["workers_died"] == 0
    assert _timeless(once["episodes"]) == _timeless(whole["episodes"])
    monkeypatch.setenv(ENV, "1")  # episode 1 kills every worker that runs it
    died = _eval(tmp_path / "died", episodes=2, workers=2)
    assert died["workers_died"] == 1 and died["episodes"][0] == once["episodes"][0] | {
        "wall_time_s": died["episodes"][0]["wall_time_s"]}
    lost = died["episodes"][1]
    assert lost["stop_reason"] == "worker_died" and not lost["success"]
    assert died["safety"]["stops"] == int(died["episodes"][0]["stop_reason"] is not None)   # a crash is no stop
    assert [o["outcome"] for o in lost["objects"]] == [None, None]
    assert died["object_sorted_rate"] == sum(o["outcome"] == "sorted" for o in died["episodes"][0]["objects"]) / 4


def test_each_sort_episode_draws_its_scene_from_the_run_seed():
    random = SceneOptions(seed=None)
    drawn = _eval(None, episodes=2, scene=random)
    assert drawn["scene"]["scene_seed"] == "random"
    assert [r["scenery"]["seed"] for r in drawn["episodes"]] == [random.scene_seed(5, i) for i in range(2)]
    # the oracle does not look: the scene changes none of its outcomes
    default = _eval(None, episodes=2)
    assert [r["objects"] for r in drawn["episodes"]] == [r["objects"] for r in default["episodes"]]
    with pytest.raises(ValueError, match="--distractors is not there yet for --task sort"):
        _eval(None, episodes=1, scene=SceneOptions(distractors=2))


def test_ray_gives_the_local_sort_records(tmp_path):
    pytest.importorskip("ray")
    local = _eval(None, episodes=2)
    ray = _eval(tmp_path / "ray", episodes=2, workers=2, backend=Backend("ray"))
    assert _timeless(ray["episodes"]) == _timeless(local["episodes"]) and ray["workers_died"] == 0


@pytest.mark.parametrize("second, message", [
    ([], "holds an earlier evaluation"),
    (["--resume", "--seed", "6"], "seed"),
])
def test_a_sort_output_is_not_overwritten_or_mixed_with_other_settings(tmp_path, capsys, second, message):
    out = tmp_path / "ev"
    base = ["eval", "--task", "sort", "--policy", "teacher", "--objects", ",".join(POOL),
            "--objects-per-episode", "2", "--episodes", "1", "--workers", "1", "--out", str(out), "--json"]
    assert cli.main(base) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "sort" and len(summary["episodes"]) == 1
    capsys.readouterr()
    assert cli.main(base + second) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert cli.main(["eval", "--task", "sort", "--episodes", "1", "--resume"]) == 2
    assert "--resume needs --out" in capsys.readouterr().err
