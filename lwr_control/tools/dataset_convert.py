"""`lwr dataset convert`: a dataset rewritten in the thesis' PNG layout or in the compact format
(perception/dataset.py: per motion, its frames as a video, lossless at crf 0).

Every motion's frames (and backgrounds) are decoded and written again; its data.txt and
motion.json, and the dataset's own files (dataset.json, episodes.jsonl), are copied byte for byte,
so the labels stay exact and a lossless conversion gives back the frames bit for bit; but a lossy
copy's dataset.json gets the `crf` its frames were coded at (a lossy dataset's has it already), so
that `lwr dataset generate` adds no motions of another coding to it. A compact
motion that keeps its image effects as a recipe (perception/effects_track.py) keeps it in a
lossless compact copy; any other copy holds the frames as delivered. The new
dataset is written into a temporary folder beside OUT and renamed when complete; an existing OUT
is refused.
"""
from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

from perception.dataset import FORMATS, MANIFEST, MotionWriter, copy_manifest, read_dataset
from perception.motion_video import coding_options

from .new_folder import check_new_folder, write_new_folder


def convert_dataset(src: str | Path, out: str | Path, format: str, crf: int = 0,
                    progress: Callable[[int, int], None] | None = None) -> dict:
    """Write the dataset `src` to the new folder `out` in `format` ("png" or "compact", at `crf`
    for compact: 0 lossless); the report: motions, frames, bytes of each side, MB per motion."""
    if format not in FORMATS:
        raise ValueError(f"--format: unknown format {format!r}; known: {', '.join(FORMATS)}")
    coding_options(crf)
    src, out = Path(src), Path(out)
    motions = read_dataset(src)
    check_new_folder(out, src)

    def write(tmp: Path) -> dict:
        frames = 0
        for k, motion in enumerate(motions):
            fps = float((motion.sidecar or {}).get("camera_fps", 30.0))
            recipe = motion.effects is not None and (format, crf) == ("compact", 0)
            writer = MotionWriter(tmp, motion.name, format=format, crf=crf, fps=fps,
                                  effects=motion.effects.fresh() if recipe else None)
            try:
                for i in range(len(motion)):
                    _copy_frame(motion, i, writer, recipe)
            except BaseException:
                writer.abort()
                raise
            finally:
                motion.close()
            writer.close(texts_from=motion.path)
            frames += len(motion)
            if progress:
                progress(k + 1, len(motions))
        for path in sorted(src.iterdir()):
            if path.name == MANIFEST:
                copy_manifest(path, tmp / path.name, crf if format == "compact" else 0)
            elif path.is_file() and not path.name.startswith("."):
                shutil.copyfile(path, tmp / path.name)
        return {"motions": len(motions), "frames": frames, "format": format, "crf": crf if format == "compact" else None}

    report = write_new_folder(out, write)
    report["bytes_in"], report["bytes_out"] = folder_bytes(src), folder_bytes(out)
    report["mb_per_motion"] = report["bytes_out"] / 1e6 / len(motions)
    return report


def _copy_frame(motion, index: int, writer: MotionWriter, recipe: bool) -> None:
    """Frame `index` and its background into `writer`: as delivered, or with `recipe` as rendered with
    their image effects' recipe (a compact motion of a drawn scene into the lossless compact format)."""
    if not recipe:
        writer.add_frame(motion.image(index), motion.background(index) if motion.has_backgrounds else None)
        return
    exposures = (motion.exposure(index),) + ((motion.exposure(index, "backgrounds"),) if motion.has_backgrounds else ())
    writer.add_frame(*(e.delivered for e in exposures), exposures=exposures)


def folder_bytes(root: Path) -> int:
    """The bytes of every file under `root`."""
    return sum(p.stat().st_size for p in Path(root).rglob("*") if p.is_file())
