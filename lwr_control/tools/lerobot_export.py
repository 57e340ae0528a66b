"""`lwr dataset export --format lerobot`: a dataset of the thesis' layout as LeRobot's version 3.0 format.

Each motion becomes one episode: its data.txt rows one parquet row per frame (lerobot_format says
which columns), its frames the episode's stretch of the camera's mp4 (and of the background's,
where every motion has backgrounds). The folder is written under a temporary name beside OUT and
renamed when complete, so an interrupted export leaves nothing that looks finished.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from perception.dataset import MANIFEST, Motion, copy_manifest, read_dataset
from perception.outputs import write_json

from . import lerobot_format as fmt
from .new_folder import check_new_folder, write_new_folder
from .lerobot_stats import channel_histogram, histogram_stats, numeric_stats


class VideoFiles:
    """One video key's mp4 files: the episodes' frames in turn, a new file once one passes VIDEO_FILE_MB."""

    def __init__(self, root: Path, key: str, fps: int, crf: int):
        self.root, self.key, self.fps, self.crf = root, key, fps, crf
        self.number, self.writer, self.path, self.frames = -1, None, None, 0
        self.hist = np.zeros((3, 256), np.int64)       # over the dataset, for stats.json

    def start_episode(self) -> None:
        if self.writer is None or self.path.stat().st_size >= fmt.VIDEO_FILE_MB * 2**20:
            self._next_file()
        self.start, self.episode_hist = self.frames, np.zeros((3, 256), np.int64)

    def _next_file(self) -> None:
        import imageio.v2 as imageio

        self.close()
        self.number, self.frames = self.number + 1, 0
        self.path = self.root / fmt.VIDEO_PATH.format(video_key=self.key, **fmt.chunk_file(self.number))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(self.path, format="FFMPEG", fps=self.fps, codec=fmt.VIDEO_CODEC,
                                         pixelformat=fmt.PIX_FMT, quality=None, macro_block_size=1,
                                         ffmpeg_log_level="error",
                                         output_params=["-crf", str(self.crf), "-g", str(fmt.GOP)])

    def add(self, image: np.ndarray) -> None:
        self.writer.append_data(image)
        self.episode_hist += channel_histogram(image)
        self.frames += 1

    def end_episode(self) -> dict:
        """The episode's columns of the episodes table: where its frames lie, their stats."""
        self.hist += self.episode_hist
        prefix = f"videos/{self.key}/"
        where = fmt.chunk_file(self.number)
        return {prefix + "chunk_index": where["chunk_index"], prefix + "file_index": where["file_index"],
                prefix + "from_timestamp": self.start / self.fps, prefix + "to_timestamp": self.frames / self.fps,
                **_stats_columns(self.key, histogram_stats(self.episode_hist, self.frames - self.start))}

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def _stats_columns(key: str, stats: dict) -> dict:
    return {f"stats/{key}/{name}": value for name, value in stats.items()}


def _frame_columns(motion: Motion, episode: int, first_index: int, task_index: int, fps: int) -> dict:
    """The episode's parquet columns as numpy arrays (features of shape [1] as scalars)."""
    rows, n = motion.data, len(motion)
    columns = {}
    for key, names in fmt.SPLIT.items():
        values = rows[:, [fmt.COLUMNS.index(name) for name in names]].astype(np.float32)
        columns[key] = values[:, 0] if len(names) == 1 else values
    columns[fmt.ROW] = rows.astype(np.float64)
    columns["timestamp"] = (np.arange(n) / fps).astype(np.float32)
    columns["frame_index"] = np.arange(n, dtype=np.int64)
    columns["episode_index"] = np.full(n, episode, np.int64)
    columns["index"] = np.arange(first_index, first_index + n, dtype=np.int64)
    columns["task_index"] = np.full(n, task_index, np.int64)
    return columns


def _arrow_table(columns: dict, feats: dict):
    """The data table: a column per non-video feature, fixed-size lists where the shape says so."""
    import pyarrow as pa

    arrays = {}
    for key, values in columns.items():
        dtype = pa.from_numpy_dtype(np.dtype(feats[key]["dtype"]))
        if values.ndim == 1:
            arrays[key] = pa.array(values, dtype)
        else:
            arrays[key] = pa.FixedSizeListArray.from_arrays(pa.array(values.ravel(), dtype), values.shape[1])
    return pa.table(arrays)


def _dataset_fps(motions: list[Motion]) -> int:
    rates = {float((m.sidecar or {}).get("camera_fps", 30.0)) for m in motions}
    if len(rates) != 1:
        raise ValueError(f"the motions were recorded at different camera rates ({sorted(rates)} Hz); "
                         "a LeRobot dataset has one fps")
    fps = rates.pop()
    if fps != int(fps):
        raise ValueError(f"camera_fps {fps:g} is not a whole number; LeRobot's info.json takes an integer fps")
    return int(fps)


def _check_frame(image: np.ndarray, shape: tuple, motion: Motion, index: int) -> np.ndarray:
    if image.shape != shape:
        raise ValueError(f"{motion.frame_name(index)}: {image.shape[1]}x{image.shape[0]} px, the dataset's "
                         f"first frame {shape[1]}x{shape[0]}; a video has one size")
    return image


def export_lerobot(src: str | Path, out: str | Path, crf: int = fmt.DEFAULT_CRF, progress=None) -> dict:
    """Write the dataset at `src` to the new folder `out` in LeRobot's format; `crf`: libx264's quality
    (lower: closer frames, larger files); progress(k, n) after each motion."""
    src, out = Path(src), Path(out)
    check_new_folder(out, src)
    motions = read_dataset(src)
    fps = _dataset_fps(motions)
    return write_new_folder(out, lambda tmp: _write(motions, src, tmp, fps, crf, progress))


def _write(motions: list[Motion], src: Path, root: Path, fps: int, crf: int, progress) -> dict:
    shape = motions[0].image(0).shape
    backgrounds = all(m.has_backgrounds for m in motions)
    feats = fmt.features(shape[0], shape[1], fps, backgrounds)
    videos = {fmt.CAMERA: VideoFiles(root, fmt.CAMERA, fps, crf)}
    if backgrounds:
        videos[fmt.BACKGROUND] = VideoFiles(root, fmt.BACKGROUND, fps, crf)
    tasks = list(dict.fromkeys(fmt.task_text(m.sidecar) for m in motions))
    episodes, parts, total = [], [], 0
    if progress is not None:
        progress(0, len(motions))
    try:
        for e, motion in enumerate(motions):
            task = fmt.task_text(motion.sidecar)
            columns = _frame_columns(motion, e, total, tasks.index(task), fps)
            for video in videos.values():
                video.start_episode()
            for i in range(len(motion)):
                videos[fmt.CAMERA].add(_check_frame(motion.image(i), shape, motion, i))
                if backgrounds:
                    videos[fmt.BACKGROUND].add(_check_frame(motion.background(i), shape, motion, i))
            motion.close()
            episodes.append(_episode_row(motion, e, task, total, columns, videos))
            parts.append(columns)
            total += len(motion)
            if progress is not None:
                progress(e + 1, len(motions))
    finally:
        for video in videos.values():
            video.close()
    data = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    _write_tables(root, feats, data, episodes, tasks)
    stats = {key: numeric_stats(values) for key, values in data.items()}
    stats.update({key: histogram_stats(video.hist, total) for key, video in videos.items()})
    write_json(root / fmt.STATS, stats)
    write_json(root / fmt.INFO, fmt.info(fps, feats, len(motions), total, len(tasks)), indent=4)
    if (src / MANIFEST).is_file():   # the frames come back from these videos: coded at crf
        copy_manifest(src / MANIFEST, root / fmt.LWR_MANIFEST, crf)
    return {"episodes": len(motions), "frames": total, "tasks": tasks, "fps": fps, "videos": list(videos),
            "video_files": {key: video.number + 1 for key, video in videos.items()}, "crf": crf}


def _episode_row(motion: Motion, e: int, task: str, first: int, columns: dict, videos: dict) -> dict:
    row = {"episode_index": e, "tasks": [task], "length": len(motion),
           "data/chunk_index": 0, "data/file_index": 0,
           "dataset_from_index": first, "dataset_to_index": first + len(motion)}
    for video in videos.values():
        row.update(video.end_episode())
    for key, values in columns.items():
        row.update(_stats_columns(key, numeric_stats(values)))
    row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0, fmt.MOTION_NAME: motion.name,
                fmt.MOTION_JSON: None if motion.sidecar is None else json.dumps(motion.sidecar)})
    return row


def _write_tables(root: Path, feats: dict, data: dict, episodes: list[dict], tasks: list[str]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    first = fmt.chunk_file(0)
    for template, table in ((fmt.DATA_PATH, _arrow_table(data, feats)),
                            (fmt.EPISODES_PATH, pa.Table.from_pylist(episodes))):
        path = root / template.format(**first)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, path, compression="snappy")
    pq.write_table(fmt.tasks_table(tasks), root / fmt.TASKS)
