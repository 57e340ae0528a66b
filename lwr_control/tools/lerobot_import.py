"""`lwr dataset import`: a LeRobot version 3 dataset back into the thesis' layout.

Each episode becomes a motion folder (the name the export recorded, else motion_<episode>): its
data.txt from the `lwr.row` feature (the exact float64 row), or, for a dataset without it, from the
features whose info.json "names" give the data.txt columns (observation.state and the others of
lerobot_format.SPLIT, float32 there); its frames decoded from the camera's video (and the
background's, where there is one); its motion.json from the text the export kept. The folder is
written under a temporary name beside OUT and renamed when complete.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from perception.dataset import COLUMNS, MANIFEST, DatasetError, MotionWriter, read_sidecar
from perception.motion_video import unreadable

from . import lerobot_format as fmt
from .new_folder import check_new_folder, write_new_folder


class VideoFrames:
    """The frames of one mp4, read forward; a request behind the last one read reopens the file."""

    def __init__(self, path: Path):
        self.path, self.reader, self.position = path, None, 0

    def read(self, start: int, count: int) -> list[np.ndarray]:
        import imageio.v2 as imageio

        try:
            if self.reader is None or start < self.position:
                self.close()
                self.reader, self.position = imageio.get_reader(self.path, format="FFMPEG"), 0
            return self._frames(start, count)
        except (OSError, RuntimeError) as error:   # ffmpeg's, for a file or a frame it cannot decode
            raise unreadable(self.path, error) from None

    def _frames(self, start: int, count: int) -> list[np.ndarray]:
        frames = []
        while self.position < start + count:
            try:
                frame = self.reader.get_next_data()
            except IndexError:
                raise ValueError(f"{self.path}: {self.position} frames, an episode needs frame "
                                 f"{start + count - 1}") from None
            if self.position >= start:
                frames.append(frame[..., :3])
            self.position += 1
        return frames

    def close(self) -> None:
        if self.reader is not None:
            self.reader.close()
            self.reader = None


def _read_tables(root: Path, folder: str):
    import pyarrow as pa
    import pyarrow.parquet as pq

    paths = sorted((root / folder).glob("*/*.parquet"))
    if not paths:
        raise ValueError(f"{root / folder}: no parquet files")
    return pa.concat_tables([pq.read_table(p) for p in paths], promote_options="default")


def row_sources(features: dict) -> list[tuple[str, int]]:
    """For each data.txt column, the (feature, component) holding it: `lwr.row` where present, else the
    first feature whose names list it; ValueError naming the columns none holds."""
    sources, missing = [], []
    ordered = [fmt.ROW] + [k for k in features if k != fmt.ROW]
    for column in COLUMNS:
        found = next(((key, features[key]["names"].index(column)) for key in ordered
                      if key in features and isinstance(features[key].get("names"), list)
                      and column in features[key]["names"] and features[key].get("dtype") != "video"), None)
        if found is None:
            missing.append(column)
        else:
            sources.append(found)
    if missing:
        raise ValueError(f"meta/info.json: no feature names the data.txt column(s) {', '.join(missing)}")
    return sources


def _rows(data, sources: list[tuple[str, int]], start: int, stop: int) -> np.ndarray:
    """data.txt rows of the data table's rows [start, stop) (ordered by index)."""
    out = np.empty((stop - start, len(sources)))
    cache = {}
    for j, (key, component) in enumerate(sources):
        if key not in cache:
            values = data.column(key).slice(start, stop - start).to_pylist()
            cache[key] = np.asarray(values, dtype=np.float64).reshape(stop - start, -1)
        out[:, j] = cache[key][:, component]
    return out


def import_lerobot(src: str | Path, out: str | Path, progress=None) -> dict:
    """Read the LeRobot dataset at `src` into the new folder `out`; progress(k, n) after each episode."""
    src, out = Path(src), Path(out)
    meta = fmt.read_info(src)
    check_new_folder(out, src)
    features = meta["features"]
    sources = row_sources(features)
    if fmt.CAMERA not in features or features[fmt.CAMERA].get("dtype") != "video":
        raise ValueError(f"{src / fmt.INFO}: no video feature {fmt.CAMERA}")
    return write_new_folder(out, lambda tmp: _read_episodes(src, tmp, meta, sources, progress))


def _read_episodes(src: Path, root: Path, meta: dict, sources, progress) -> dict:
    """_write, with a table that lacks a column or holds one of another type (a dataset this does not
    read) named in one line."""
    try:
        return _write(src, root, meta, sources, progress)
    except (KeyError, TypeError, AttributeError, IndexError) as exc:
        raise ValueError(f"{src}: its episodes or data do not read as LeRobot's version 3 format "
                         f"({type(exc).__name__}: {exc})") from None


def _write(src: Path, root: Path, meta: dict, sources, progress) -> dict:
    episodes = _read_tables(src, "meta/episodes").sort_by("episode_index").to_pylist()
    data = _read_tables(src, "data").sort_by("index")
    index = np.asarray(data.column("index"))
    keys = [k for k in (fmt.CAMERA, fmt.BACKGROUND) if k in meta["features"]]
    readers: dict[Path, VideoFrames] = {}
    fps, frames = meta["fps"], 0
    if progress is not None:
        progress(0, len(episodes))
    try:
        for k, episode in enumerate(episodes):
            start, stop = np.searchsorted(index, [episode["dataset_from_index"], episode["dataset_to_index"]])
            where = f"{src / 'meta/episodes'}: episode {episode['episode_index']}"
            if stop <= start:
                raise ValueError(f"{where} holds no frame (dataset_from_index {episode['dataset_from_index']}, "
                                 f"dataset_to_index {episode['dataset_to_index']})")
            rows = _rows(data, sources, int(start), int(stop))
            videos = {key: _episode_frames(src, meta, episode, key, len(rows), readers) for key in keys}
            name = _motion_name(episode)
            sidecar = _sidecar(episode.get(fmt.MOTION_JSON), where)
            writer = MotionWriter(root, name)
            try:
                for i, row in enumerate(rows):
                    writer.add(videos[fmt.CAMERA][i], row,
                               background=videos[fmt.BACKGROUND][i] if fmt.BACKGROUND in videos else None)
            except BaseException:
                writer.abort()
                raise
            writer.close(sidecar)
            if sidecar is not None:   # the fields this package reads, checked as a reader would
                try:
                    read_sidecar(root / name / "motion.json", len(rows))
                except DatasetError as exc:
                    raise ValueError(f"{where}'s {fmt.MOTION_JSON}: {str(exc).split(': ', 1)[-1]}") from None
            frames += len(rows)
            if progress is not None:
                progress(k + 1, len(episodes))
    finally:
        for reader in readers.values():
            reader.close()
    if (src / fmt.LWR_MANIFEST).is_file():
        shutil.copyfile(src / fmt.LWR_MANIFEST, root / MANIFEST)
    return {"motions": len(episodes), "frames": frames, "fps": fps}


def _sidecar(text, where: str) -> dict | None:
    """An episode's motion.json as the export wrote it (a JSON object), or None."""
    if text is None:
        return None
    try:
        sidecar = json.loads(text)
    except (TypeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{where}'s {fmt.MOTION_JSON} is not valid JSON ({exc})") from None
    if not isinstance(sidecar, dict):
        raise ValueError(f"{where}'s {fmt.MOTION_JSON} is not a JSON object")
    return sidecar


def _motion_name(episode: dict) -> str:
    name = episode.get(fmt.MOTION_NAME) or f"motion_{episode['episode_index']:03d}"
    if "/" in name or "\\" in name or name.startswith("."):
        raise ValueError(f"meta/episodes: episode {episode['episode_index']}'s {fmt.MOTION_NAME} {name!r} "
                         "is not a folder name")
    return name


def _episode_frames(src: Path, meta: dict, episode: dict, key: str, count: int, readers: dict) -> list:
    prefix = f"videos/{key}/"
    path = src / meta["video_path"].format(video_key=key, chunk_index=episode[prefix + "chunk_index"],
                                           file_index=episode[prefix + "file_index"])
    if not path.is_file():
        raise ValueError(f"{path}: missing (episode {episode['episode_index']}'s {key})")
    reader = readers.setdefault(path, VideoFrames(path))
    return reader.read(int(round(episode[prefix + "from_timestamp"] * meta["fps"])), count)
