"""Results per condition of the scene: which textures, lights, camera offsets, clutter and noise hurt.

A scene's look is recorded as a "scenery" object (motion.json of a simulated dataset, the eval
JSON's per-episode records; lwr_control/world/scenery.py writes it). Each factor puts a scenery
into one level:

    texture        the table's family (today, wood, laminate, speckle, plain, file)
    light          total diffuse light against the first releases' 0.9: <0.8x, 0.8-1.2x, >1.2x
    camera_offset  the offset's length over its six axes, sqrt(sum shift_cm^2 + sum turn_deg^2):
                   0, <=1, 1-1.5, 1.5-2, 2-2.5, >2.5 (the per-axis maximum would put nearly every drawn
                   scene, each axis uniform within 1.5, into one bin)
    distractors    how many objects that are not trash lie on the table
    noise          the image noise's sigma in grey levels: 0, <=2, 2-4, >4

`tabulate` groups any per-item results by every factor's level; items without a scenery are
left out.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

FACTORS = ("texture", "light", "camera_offset", "distractors", "noise")
REFERENCE_LIGHT = 0.9   # key 0.6 + fill 0.3: the first releases' lights


def _bin(value: float, edges: Sequence[float], labels: Sequence[str]) -> str:
    for edge, label in zip(edges, labels):
        if value <= edge:
            return label
    return labels[-1]


def levels(scenery: dict) -> dict[str, str]:
    """The level of each factor (FACTORS) of one recorded scenery."""
    light = sum(float(x["intensity"]) for x in scenery["lights"]) / REFERENCE_LIGHT
    offset = [float(c) for c in scenery["camera_offset"]]
    size = float(np.hypot(np.linalg.norm(100.0 * np.array(offset[:3])), np.linalg.norm(offset[3:])))
    noise = float(scenery["effects"]["noise"])
    return {
        "texture": str(scenery["table"]["family"]),
        "light": _bin(light, (0.8 - 1e-9, 1.2 + 1e-9), ("<0.8x", "0.8-1.2x", ">1.2x")),
        "camera_offset": _bin(size, (0.0, 1.0, 1.5, 2.0, 2.5), ("0", "<=1", "1-1.5", "1.5-2", "2-2.5", ">2.5")),
        "distractors": str(len(scenery["distractors"])),
        "noise": _bin(noise, (0.0, 2.0, 4.0), ("0", "<=2", "2-4", ">4")),
    }


def tabulate(items: Iterable[tuple[dict | None, object]], summarise: Callable[[list], dict]) -> dict:
    """{factor: {level: summarise([payloads of the items at that level])}} over (scenery, payload) pairs."""
    groups: dict[str, dict[str, list]] = {f: {} for f in FACTORS}
    for scenery, payload in items:
        if scenery is None:
            continue
        for factor, level in levels(scenery).items():
            groups[factor].setdefault(level, []).append(payload)
    return {f: {level: summarise(payloads) for level, payloads in sorted(g.items())} for f, g in groups.items() if g}


def episode_summary(records: list[dict]) -> dict:
    """Success and mean pixel error (200x200 px, horizontal / vertical) of eval records."""
    errors = [(r["pixel_error"]["horizontal"], r["pixel_error"]["vertical"]) for r in records
              if r.get("pixel_error") is not None]
    mean = np.mean(errors, axis=0) if errors else None
    return {"episodes": len(records), "successes": int(sum(bool(r["success"]) for r in records)),
            "success_rate": float(np.mean([bool(r["success"]) for r in records])),
            "pixel_error": None if mean is None else {"horizontal": float(mean[0]), "vertical": float(mean[1])}}


def plot_conditions(conditions: dict, path: str | Path, title: str) -> None:
    """One panel per factor: success rate (bars, where recorded) and mean pixel error (dots) per level."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    factors = [f for f in FACTORS if f in conditions]
    if not factors:
        raise ValueError("plot_conditions: no result carries a scenery to group by")
    fig, axes = plt.subplots(1, len(factors), figsize=(3.2 * len(factors), 3.2), squeeze=False)
    for ax, factor in zip(axes[0], factors):
        names = list(conditions[factor])
        x = np.arange(len(names))
        cells = [conditions[factor][n] for n in names]
        if all("success_rate" in c for c in cells):
            ax.bar(x, [100 * c["success_rate"] for c in cells], color="#9ecae1", label="success %")
            ax.set_ylim(0, 105)
        err_ax = ax.twinx()
        errors = [c.get("pixel_error") for c in cells]
        for key, marker, colour in (("horizontal", "o", "#ff7f0e"), ("vertical", "s", "#d62728")):
            err_ax.plot([i for i, e in zip(x, errors) if e is not None], [e[key] for e in errors if e is not None],
                        marker, color=colour, label=f"{key} px")
        err_ax.set_ylim(bottom=0)
        ax.set_xticks(x, [f"{n}\n({c.get('episodes', c.get('frames', 0))})" for n, c in zip(names, cells)],
                      fontsize=7)
        ax.set_title(factor.replace("_", " "), fontsize=9)
    err_ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
