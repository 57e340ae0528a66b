"""success_map.png of `lwr eval --out`: where each episode's trash started on the table, coloured by
how the episode ended, over the start region, the dustpan, the goal G, the home H and the base.

An episode's outcome: a controlled stop, named by the check that stopped it (the gate's stop
reason up to its colon: "following-error", "activation", ...), else success (the trash ended in
the dustpan) or miss.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.outputs import atomic_write

from ..world import Layout

OUTCOME_COLOURS = {"success": "#2ca02c", "miss": "#d62728"}
STOP_COLOURS = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")


def outcome(episode: dict) -> str:
    """success, miss or "stop: <check>" of one eval record."""
    if episode["stop_reason"] is not None:
        return "stop: " + episode["stop_reason"].split(":")[0].strip()
    return "success" if episode["success"] else "miss"


def _colours(outcomes: list[str]) -> dict[str, str]:
    stops = sorted({o for o in outcomes if o.startswith("stop")})
    colours = {o: c for o, c in OUTCOME_COLOURS.items() if o in outcomes}
    colours.update({o: STOP_COLOURS[i % len(STOP_COLOURS)] for i, o in enumerate(stops)})
    return colours


def _dustpan_outline(layout: Layout) -> np.ndarray:
    """Corners (x, y) of the dustpan's inner footprint, closed."""
    w, d = layout.dustpan_inner
    h = layout.dustpan_heading
    along, across = np.array([np.cos(h), np.sin(h)]), np.array([-np.sin(h), np.cos(h)])
    corners = [np.array(layout.dustpan_center) + a * d / 2 * along + b * w / 2 * across
               for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]
    return np.array(corners)


def _draw_scene(ax, layout: Layout) -> None:
    # seen from above with the base at the bottom: x (away from the base) up, y (the robot's left) leftwards
    (x0, y0), (x1, y1) = layout.region_min, layout.region_max
    ax.plot([y0, y1, y1, y0, y0], [x0, x0, x1, x1, x0], "k--", lw=1.0, label="start region")
    pan = _dustpan_outline(layout)
    ax.fill(pan[:, 1], pan[:, 0], color="#c7c7c7", alpha=0.6, label="dustpan")
    ax.plot(layout.goal[1], layout.goal[0], "k*", ms=11, label="goal G")
    ax.plot(layout.home[1], layout.home[0], "k^", ms=8, label="home H")
    ax.plot(0.0, 0.0, "ks", ms=9, label="robot base")


def plot_success_map(result: dict, path: str | Path, layout: Layout = Layout()) -> None:
    """Draw the eval result's start positions by outcome into the PNG `path` (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = result["episodes"]
    outcomes = [outcome(e) for e in episodes]
    starts = np.array([e["trash_start"] for e in episodes], dtype=float).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    _draw_scene(ax, layout)
    for name, colour in _colours(outcomes).items():
        mine = np.array([o == name for o in outcomes])
        ax.scatter(starts[mine, 1], starts[mine, 0], s=36, color=colour, edgecolors="black", linewidths=0.4,
                   zorder=3, label=f"{name} ({int(mine.sum())})")
    ax.set_aspect("equal")
    ax.invert_xaxis()
    ax.set_xlabel("y (m), the robot's left to the left")
    ax.set_ylabel("x (m), away from the base")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title(f"lwr eval --policy {result['policy']} --seed {result['seed']}: "
                 f"{result['successes']}/{len(episodes)} succeeded", fontsize=10)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
