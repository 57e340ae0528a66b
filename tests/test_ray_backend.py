"""--backend ray: the same records as the local backend for the same seeds, a killed actor's episode
retried, and an address where no Ray head answers refused in one line."""
import socket
import time

import pytest

from lwr_control import cli
from lwr_control.config import SweepConfig
from lwr_control.tools.backends import Backend
from lwr_control.tools.evaluation import evaluate
from lwr_control.tools.kill_switch import ENV
from lwr_control.tools.ray_backend import check_reachable

QUICK = SweepConfig(video=False, duration=2.0)


def _free_port() -> int:
    with socket.socket() as s:   # bound to loopback, then closed: nothing listens there
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_address_where_nothing_listens_is_one_line_naming_it(tmp_path, capsys):
    address = f"127.0.0.1:{_free_port()}"
    with pytest.raises(ValueError, match=f"--address {address}: no Ray head answers there"):
        check_reachable(address)
    with pytest.raises(ValueError, match="HOST:PORT"):
        check_reachable("somewhere")
    pytest.importorskip("ray")
    t = time.monotonic()
    out = tmp_path / "ev"
    assert cli.main(["eval", "--policy", "straight", "--episodes", "1", "--backend", "ray", "--address", address,
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert time.monotonic() - t < 30 and err.count("\n") == 0 and address in err, err
    assert not out.exists()   # refused before anything was written
    assert cli.main(["eval", "--episodes", "1", "--address", address]) == 2
    assert "--address is for --backend ray" in capsys.readouterr().err


def test_a_port_that_answers_but_is_no_ray_head_leaves_no_output(tmp_path, capsys):
    pytest.importorskip("ray")
    with socket.socket() as server:   # loopback only; it never accepts, the kernel's backlog answers
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        address = f"127.0.0.1:{server.getsockname()[1]}"
        out = tmp_path / "ev"
        t = time.monotonic()
        assert cli.main(["eval", "--policy", "straight", "--episodes", "1", "--backend", "ray", "--address",
                         address, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert time.monotonic() - t < 30 and err.count("\n") == 0 and "no Ray head answers there (timed out)" in err, err
    assert not out.exists()


def test_ray_gives_the_local_records_and_retries_a_killed_actors_episode(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    local = evaluate("straight", 3, seed=6, objects=["marker"], config=QUICK, workers=1)["episodes"]
    monkeypatch.setenv(ENV, f"1:{tmp_path / 'killed-once'}")
    t = time.monotonic()
    ray = evaluate("straight", 3, seed=6, objects=["marker"], config=QUICK, workers=2, out=tmp_path / "ray",
                   backend=Backend("ray"))
    print(f"\nray backend, 3 episodes on 2 actors, one killed once: {time.monotonic() - t:.1f} s")
    assert (tmp_path / "killed-once").exists() and ray["workers_died"] == 0
    timeless = [[{k: v for k, v in r.items() if k != "wall_time_s"} for r in run] for run in (local, ray["episodes"])]
    assert timeless[0] == timeless[1]
