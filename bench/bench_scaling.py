"""Episodes per hour of `lwr eval` with 1 and 2 workers, in one run, and the per-worker cost that
predicts a cluster (docs/scaling.md).

Run: .venv/bin/python bench/bench_scaling.py [--episodes N] [--policy teacher] [--backend local|ray]
Both worker counts run the same episodes (the same seed). Per worker it prints the wall time an
episode costs (the mean of the episodes' own wall_time_s) and the start-up (the run's wall time
beyond its episodes' share): W workers with a core each then make about
3600 / episode_s * W episodes an hour, less the start-up once per worker.
"""

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lwr_control.config import SweepConfig  # noqa: E402
from lwr_control.tools.backends import Backend  # noqa: E402
from lwr_control.tools.evaluation import evaluate  # noqa: E402


def measure(policy: str, episodes: int, workers: int, backend: Backend) -> dict:
    result = evaluate(policy, episodes, seed=0, objects=["marker"], config=SweepConfig(video=False),
                      workers=workers, backend=backend)
    wall = result["timing"]["wall_time_s"]
    episode_s = result["timing"]["mean_episode_wall_time_s"]
    return {"workers": workers, "episodes": episodes, "wall_time_s": round(wall, 1),
            "episodes_per_hour": round(3600 * episodes / wall, 1), "episode_s": round(episode_s, 2),
            "startup_s": round(wall - episode_s * episodes / workers, 1)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--policy", default="teacher")
    p.add_argument("--backend", default="local", choices=["local", "ray"])
    args = p.parse_args()
    rows = [measure(args.policy, args.episodes, w, Backend(args.backend)) for w in (1, 2)]
    for r in rows:
        print(f"{args.backend}, {r['workers']} worker(s): {r['episodes_per_hour']:.0f} episodes/h "
              f"({r['episodes']} in {r['wall_time_s']} s; {r['episode_s']} s per episode, start-up {r['startup_s']} s)")
    print(f"ratio 2 workers / 1 worker: {rows[1]['episodes_per_hour'] / rows[0]['episodes_per_hour']:.2f}; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
