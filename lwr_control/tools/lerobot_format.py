"""LeRobot's dataset format, version 3.0, as `lwr dataset export` writes it and `lwr dataset import` reads it.

The layout (LeRobot's src/lerobot/datasets/utils.py defines the paths):

    meta/info.json                               codebase_version "v3.0", fps, counts, path templates, features
    meta/stats.json                              per feature: min, max, mean, std, count, q01 q10 q50 q90 q99
    meta/tasks.parquet                           one row per task text: task (the pandas index), task_index
    meta/episodes/chunk-000/file-000.parquet     one row per episode: length, tasks, where its rows and
                                                 video frames lie, its stats (stats/<feature>/<stat>)
    data/chunk-000/file-000.parquet              one row per frame, a column per non-video feature
    videos/<key>/chunk-000/file-NNN.mp4          the frames of every episode in turn; a new file past
                                                 VIDEO_FILE_MB, as LeRobot's writer does

Our data.txt row maps onto LeRobot's names: observation.state (the 7 joint angles and the tool's
planar position), observation.environment_state (the trash's true position, the teacher's input),
observation.clock (the DMP's clock s), action (the three forcing terms F1-F3, the thesis' network
output). LeRobot keeps float32 there, so the exact float64 row rides along as `lwr.row` (a key
LeRobot's policies leave alone, as they do `lwr.images.background`, the frame rendered without the
trash); the episodes table carries each motion's folder name and motion.json text, and
meta/lwr_dataset.json the dataset's manifest, so an import rebuilds the dataset as it was.
"""
from __future__ import annotations

import json
from pathlib import Path

from perception.dataset import COLUMNS
from perception.outputs import read_json_object

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "kuka_lwr4plus"
CHUNKS_SIZE = 1000          # files per chunk folder (LeRobot's default)
DATA_FILE_MB = 100          # LeRobot's defaults, recorded in info.json; our row tables stay far below
VIDEO_FILE_MB = 200
CHUNK_FILE = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE + ".mp4"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE + ".parquet"
INFO, STATS, TASKS, LWR_MANIFEST = "meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/lwr_dataset.json"

CAMERA = "observation.images.camera"
BACKGROUND = "lwr.images.background"
ROW = "lwr.row"
MOTION_NAME, MOTION_JSON = "lwr/motion", "lwr/motion_json"   # episodes-table columns of ours
# the data.txt columns behind each float32 feature LeRobot's policies read
SPLIT = {"observation.state": COLUMNS[1:10], "observation.environment_state": COLUMNS[10:12],
         "observation.clock": COLUMNS[0:1], "action": COLUMNS[12:15]}
INDEX_FEATURES = ("frame_index", "episode_index", "index", "task_index")   # int64, LeRobot's DEFAULT_FEATURES
# libx264 in 4:4:4 with a key frame every 2 frames (LeRobot's own g=2: quick random access);
# at CRF 18 the decoded frames differed from the PNGs by about 1 grey level in the mean (0.9-1.0
# measured on rendered datasets, the round-trip test holds it under 2)
VIDEO_CODEC, PIX_FMT, GOP = "libx264", "yuv444p", 2
DEFAULT_CRF = 18


def require_pyarrow() -> None:
    """One line, not a traceback, where the optional extra is missing."""
    import importlib.util

    if importlib.util.find_spec("pyarrow") is None:
        raise ValueError("LeRobot's format needs pyarrow: pip install 'lwr-deep-dmp-sweep[lerobot]'")


def chunk_file(file_number: int) -> dict:
    """The chunk and file index of the `file_number`-th file of a kind (CHUNKS_SIZE files a chunk)."""
    return {"chunk_index": file_number // CHUNKS_SIZE, "file_index": file_number % CHUNKS_SIZE}


def task_text(sidecar: dict | None) -> str:
    """The episode's instruction: its object from motion.json, "trash" for a recording without one."""
    name = (sidecar or {}).get("object", "trash").replace("_", " ")
    return f"sweep the {name} into the dustpan"


def video_feature(height: int, width: int, fps: int) -> dict:
    return {"dtype": "video", "shape": [height, width, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": height, "video.width": width, "video.codec": "h264",
                     "video.pix_fmt": PIX_FMT, "video.is_depth_map": False, "video.fps": fps,
                     "video.channels": 3, "has_audio": False}}


def features(height: int, width: int, fps: int, backgrounds: bool) -> dict:
    """info.json's features: the videos, our row split into LeRobot's names, the exact row, the indices."""
    out = {CAMERA: video_feature(height, width, fps)}
    if backgrounds:
        out[BACKGROUND] = video_feature(height, width, fps)
    for key, names in SPLIT.items():
        out[key] = {"dtype": "float32", "shape": [len(names)], "names": list(names)}
    out[ROW] = {"dtype": "float64", "shape": [len(COLUMNS)], "names": list(COLUMNS)}
    out["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for key in INDEX_FEATURES:
        out[key] = {"dtype": "int64", "shape": [1], "names": None}
    return out


def info(fps: int, feats: dict, episodes: int, frames: int, tasks: int) -> dict:
    has_video = any(f["dtype"] == "video" for f in feats.values())
    return {"codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE, "total_episodes": episodes,
            "total_frames": frames, "total_tasks": tasks, "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": DATA_FILE_MB, "video_files_size_in_mb": VIDEO_FILE_MB, "fps": fps,
            "splits": {"train": f"0:{episodes}"}, "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if has_video else None, "features": feats}


def read_info(root: Path) -> dict:
    """meta/info.json of a version 3 dataset; ValueError (one line) naming what is wrong."""
    path = root / INFO
    if not root.is_dir():
        raise ValueError(f"{root}: not a folder")
    if not path.is_file():
        raise ValueError(f"{root}: not a LeRobot dataset (no {INFO})")
    meta = read_json_object(path)
    version = str(meta.get("codebase_version", ""))
    if not version.startswith("v3."):
        raise ValueError(f"{path}: codebase_version {version or '(none)'}; this reads LeRobot's version 3 format")
    for key in ("fps", "features", "data_path"):
        if key not in meta:
            raise ValueError(f"{path}: field {key!r} missing")
    fps, features = meta["fps"], meta["features"]
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps < float("inf"):
        raise ValueError(f"{path}: field 'fps' must be a positive number, got {fps!r}")
    if not (isinstance(features, dict) and all(isinstance(f, dict) for f in features.values())):
        raise ValueError(f"{path}: field 'features' must map each feature's name to an object")
    videos = any(f.get("dtype") == "video" for f in features.values())
    for key in ("data_path",) + (("video_path",) if videos else ()):
        if not isinstance(meta.get(key), str):
            raise ValueError(f"{path}: field {key!r} must be a path pattern, got {meta.get(key)!r}")
    return meta


def tasks_table(tasks: list[str]):
    """meta/tasks.parquet as LeRobot's pandas writes it: the task text is the frame's index, so the
    pandas metadata names it (LeRobot looks tasks up by that index)."""
    import pyarrow as pa

    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    pandas = {"index_columns": ["task"], "column_indexes": [], "pandas_version": "2.2.3",
              "creator": {"library": "pyarrow", "version": pa.__version__},
              "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                           "numpy_type": "int64", "metadata": None},
                          {"name": "task", "field_name": "task", "pandas_type": "unicode",
                           "numpy_type": "object", "metadata": None}]}
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas).encode()})
