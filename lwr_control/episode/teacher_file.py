"""The teacher file, read and tied to the scene its demonstrations were made in.

The teacher's F(s, T) holds for the H, G, pan, region and tool height it was taught at and for the
DMP whose forcing terms F are (K, tau, alpha): `lwr teach` records them as the teacher's context, and
a teacher is used as a policy only in a config that has the same. A file without a context (the
shipped one, and any written before the context existed) was taught in the shipped scene.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from dmp import TaskParameterizedGMR
from perception.outputs import differences

from ..config import SweepConfig

# the table's extent shapes no demonstration (none comes near its edge; the Layout keeps H, G and
# the region on the table), so a teacher serves a table of another size
UNTAUGHT_SCENE_FIELDS = ("table_min", "table_max")


def teacher_context(config: SweepConfig) -> dict:
    """What a teacher taught in `config` holds for, as the file records it (JSON values)."""
    scene = {k: v for k, v in asdict(config.scene).items() if k not in UNTAUGHT_SCENE_FIELDS}
    return json.loads(json.dumps({"episode": {"dmp_K": config.dmp_K, "dmp_tau": config.dmp_tau,
                                              "dmp_alpha": config.dmp_alpha},
                                  "scene": scene}))


def scene_mismatch(teacher: TaskParameterizedGMR, config: SweepConfig, path) -> str | None:
    """Why the teacher of file `path` does not hold in `config`, or None if it does."""
    taught = teacher.context if teacher.context is not None else teacher_context(SweepConfig())
    changed = differences(taught, teacher_context(config))
    if not changed:
        return None
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    unrecorded = ("; it records no scene, so it counts as taught in the shipped one, as does every file "
                  "written before teachers recorded theirs") if teacher.context is None else ""
    return (f"teacher file {path} was taught in another scene: {'; '.join(changed[:3])}{more} (teach one "
            f"there with 'lwr teach --config FILE.toml --out T.npz' and give --teacher T.npz{unrecorded})")


def load_teacher(teacher_path, config: SweepConfig | None = None) -> TaskParameterizedGMR:
    """The teacher of a file; one that is missing is named with the command that makes it, one that
    holds no teacher by TaskParameterizedGMR.load; with `config`, one taught in another scene too."""
    if not Path(teacher_path).is_file():
        raise ValueError(f"teacher file not found: {teacher_path} (create it with 'lwr teach')")
    teacher = TaskParameterizedGMR.load(teacher_path)
    problem = config is not None and scene_mismatch(teacher, config, teacher_path)
    if problem:
        raise ValueError(problem)
    return teacher
