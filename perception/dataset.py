"""Recorded motions in the thesis' layout (its Figure 2.1 and Table 2.1), written and read here.

    DIR/<motion>/imgs/<index>.png   640x480 RGB camera frames, index 0, 1, 2, ...
    DIR/<motion>/data.txt           one comma-separated row per frame, 15 values:
                                    clock s, 7 joint angles, 2 tool position, 2 trash position, 3 forcing terms
    DIR/<motion>/motion.json        (ours, optional) camera intrinsics and pose, the trash's true pixel
                                    position per frame (and where the calibrated camera would have seen
                                    it, when the camera was moved), object name, seed, scene, cover, ...
    DIR/<motion>/backgrounds/<index>.png   (ours, optional) the same frame rendered without the trash,
                                    for the thesis' augmentation (a real object pasted onto it)
    DIR/dataset.json                (ours, optional) the settings a generated dataset was made with

The compact format (ours) holds the same motion with the frames as videos (perception/motion_video.py:
H.264 in RGB, lossless at crf 0), read in order rather than as files:

    DIR/<motion>/frames.mkv         the camera frames; backgrounds.mkv (optional) those without the trash
    DIR/<motion>/frames.json        frame count, size, fps, codec, crf (0: lossless), backgrounds, and
                                    "effects" where the videos hold the frames as rendered and the camera's
                                    image effects are kept as a recipe (perception/effects_track.py)
    DIR/<motion>/data.txt, motion.json   as above

A motion folder with a frames.json is read as compact, any other in the thesis' layout, so a
dataset may mix them; `Motion.image` and `Motion.background` read either.

A motion is written under a temporary name (`.<motion>.partial`) and renamed when complete, so
an interrupted generation leaves no folder that looks finished. The reader accepts folders
without the sidecar (a real recording made like the thesis') and names the file and line of
any malformed row or missing image.
"""
from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import motion_video
from .conditions import levels
from .effects_track import EffectsTrack
from .imaging import Exposure
from .outputs import read_json_object, write_json

COLUMNS = (["s"] + [f"q{i}" for i in range(1, 8)] + ["tool_x", "tool_y", "trash_x", "trash_y"]
           + ["F1", "F2", "F3"])
N_COLUMNS = len(COLUMNS)
SIDECAR = "motion.json"
MANIFEST = "dataset.json"   # DIR/dataset.json: the settings a generated dataset was made with
BACKGROUNDS = "backgrounds"
FORMATS = ("png", "compact")
VIDEO_INFO = "frames.json"        # marks a compact motion (its frames are frames.mkv, backgrounds.mkv)
VIDEOS = {"imgs": "frames.mkv", BACKGROUNDS: "backgrounds.mkv"}


class DatasetError(ValueError):
    """A dataset file or folder that does not follow the layout; the message names it."""


@dataclass
class Motion:
    path: Path
    data: np.ndarray                 # (N, 15) rows of data.txt
    sidecar: dict | None = None      # motion.json, where present
    video: dict | None = None        # frames.json of a compact motion, else None
    effects: EffectsTrack | None = None   # a compact motion's image effects, kept as a recipe
    _readers: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def format(self) -> str:
        return "png" if self.video is None else "compact"

    def __len__(self) -> int:
        return self.data.shape[0]

    def image_path(self, index: int) -> Path:
        return self.path / "imgs" / f"{index}.png"

    def frame_name(self, index: int) -> str:
        """Where frame `index` lies, for messages."""
        return str(self.image_path(index)) if self.video is None else f"{self.path / VIDEOS['imgs']}, frame {index}"

    def image(self, index: int) -> np.ndarray:
        """Frame `index` as HxWx3 RGB uint8."""
        return self._frame("imgs", index)

    @property
    def has_backgrounds(self) -> bool:
        if self.video is not None:
            return bool(self.video["backgrounds"])
        return (self.path / BACKGROUNDS / "0.png").is_file()

    def background(self, index: int) -> np.ndarray:
        """Frame `index` rendered without the trash (simulation only), HxWx3 RGB uint8."""
        return self._frame(BACKGROUNDS, index)

    def _frame(self, folder: str, index: int) -> np.ndarray:
        if self.video is None:
            return _read_png(self.path / folder / f"{index}.png")
        if self.effects is not None:
            return self.exposure(index, folder).delivered
        return self._rendered(folder, index)

    def exposure(self, index: int, folder: str = "imgs") -> Exposure:
        """Frame `index` of a motion that keeps its image effects as a recipe (`effects`): as
        rendered, its noise's start and as delivered (checked against its CRC-32)."""
        rendered = self._rendered(folder, index)
        try:
            return self.effects.exposure(folder, index, rendered)
        except ValueError as exc:
            raise DatasetError(f"{self.path / VIDEO_INFO}: {exc}") from None

    def _rendered(self, folder: str, index: int) -> np.ndarray:
        if folder not in self._readers:
            shape = (self.video["height"], self.video["width"], 3)
            self._readers[folder] = motion_video.FrameReader(self.path / VIDEOS[folder], shape, self.video["frames"])
        return self._readers[folder].read(index)

    def close(self) -> None:
        """Stop the decoders of a compact motion (they start again on the next read)."""
        for reader in self._readers.values():
            reader.close()
        self._readers.clear()

    def column(self, name: str) -> np.ndarray:
        return self.data[:, COLUMNS.index(name)]

    @property
    def s(self) -> np.ndarray:
        return self.column("s")

    @property
    def forcing(self) -> np.ndarray:
        return self.data[:, 12:15]

    @property
    def cover(self):
        """The rectangle hiding the base marker in every frame (sidecar "cover", a preprocess.Cover), else None."""
        from .preprocess import cover_from_dict  # lazily: writing a dataset needs no torch

        if self.sidecar is None or "cover" not in self.sidecar:
            return None
        return cover_from_dict(self.sidecar["cover"], str(self.path / SIDECAR))

    @property
    def trash_pixels(self) -> np.ndarray | None:
        """True (u, v) of the trash per frame from the sidecar (simulation), else None."""
        return self._pixels("trash_pixels")

    @property
    def calibrated_pixels(self) -> np.ndarray | None:
        """Where the calibrated camera would have seen the trash, per frame (simulation of a camera
        moved from its calibration: sidecar "trash_pixels_calibrated"), else None."""
        return self._pixels("trash_pixels_calibrated")

    def _pixels(self, key: str) -> np.ndarray | None:
        if self.sidecar is None or key not in self.sidecar:
            return None
        return np.asarray(self.sidecar[key], dtype=float)


def _read_png(path: Path) -> np.ndarray:
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DatasetError(f"{path}: missing or unreadable image")
    return bgr[..., ::-1].copy()


class MotionWriter:
    """Write one motion frame by frame, in `format` ("png": the thesis' layout; "compact": videos at
    `crf`, 0 lossless, with `fps` recorded); `close()` renames it into place, `abort()` removes it."""

    def __init__(self, root: str | Path, name: str, png_compression: int = 1, format: str = "png",
                 crf: int = 0, fps: float = 30.0, effects: EffectsTrack | None = None):
        if format not in FORMATS:
            raise DatasetError(f"unknown dataset format {format!r}; known: {', '.join(FORMATS)}")
        if effects is not None and (format != "compact" or crf != 0):
            raise DatasetError("a motion's image effects are kept as a recipe in the lossless compact format only "
                               "(crf 0: the recipe develops the frames as rendered bit for bit)")
        self.root = Path(root)
        self.name = name
        self.final = self.root / name
        if self.final.exists():
            raise DatasetError(f"{self.final} already exists; choose another output folder or remove it")
        self.tmp = self.root / f".{name}.partial"
        if self.tmp.exists():  # left by an interrupted run: it never became a motion
            shutil.rmtree(self.tmp)
        self.tmp.mkdir(parents=True)
        self.format, self.crf, self.fps, self.effects = format, crf, fps, effects
        self._data = open(self.tmp / "data.txt", "w")
        self._png = png_compression
        self._sinks: dict = {}
        self.count = 0     # data.txt rows
        self.frames = 0    # frames (with their backgrounds, where given)

    def add(self, image: np.ndarray, row, background: np.ndarray | None = None, exposures: tuple = ()) -> None:
        """The next frame, its data.txt row and its frame without the trash. `exposures`: the frame's
        and the background's imaging.Exposure, which a writer with `effects` stores instead."""
        row = np.asarray(row, dtype=float)
        if row.shape != (N_COLUMNS,):
            raise DatasetError(f"a data.txt row has {N_COLUMNS} values, got {row.shape}")
        self.add_frame(image, background, exposures)
        self._data.write(",".join(f"{v:.9g}" for v in row) + "\n")
        self.count += 1

    def add_frame(self, image: np.ndarray, background: np.ndarray | None = None, exposures: tuple = ()) -> None:
        """The next frame without its row (a conversion copies data.txt: `close(texts_from=...)`)."""
        views = [("imgs", image)] + ([(BACKGROUNDS, background)] if background is not None else [])
        if self.effects is not None:
            if len(exposures) != len(views) or any(e.delivered is not v for e, (_, v) in zip(exposures, views)):
                raise DatasetError("a writer of image effects takes each frame with its exposure")
            views = [(folder, self.effects.record(folder, e)) for e, (folder, _) in zip(exposures, views)]
        for folder, view in views:
            self._sink(folder).add(view)
        self.frames += 1

    def _sink(self, folder: str):
        if folder not in self._sinks:
            self._sinks[folder] = (_PngFolder(self.tmp / folder, self._png) if self.format == "png"
                                   else motion_video.VideoWriter(self.tmp / VIDEOS[folder], self.fps, self.crf))
        return self._sinks[folder]

    def close(self, sidecar: dict | None = None, texts_from: Path | None = None) -> Path:
        """Finish the motion with `sidecar` as its motion.json, or with the data.txt and motion.json
        of the motion folder `texts_from` copied byte for byte."""
        self._data.close()
        for sink in self._sinks.values():
            sink.close()
        if texts_from is not None:
            shutil.copyfile(texts_from / "data.txt", self.tmp / "data.txt")
            if (texts_from / SIDECAR).is_file():
                shutil.copyfile(texts_from / SIDECAR, self.tmp / SIDECAR)
        if sidecar is not None:
            (self.tmp / SIDECAR).write_text(json.dumps(sidecar, indent=1) + "\n")
        if self.format == "compact":
            video = self._sinks["imgs"] if "imgs" in self._sinks else None
            height, width = video.shape[:2] if video is not None else (0, 0)
            info = {"frames": self.frames, "width": width, "height": height, "fps": self.fps,
                    "codec": motion_video.CODEC, "crf": self.crf, "backgrounds": BACKGROUNDS in self._sinks}
            if self.effects is not None:
                info["effects"] = self.effects.as_dict()
            (self.tmp / VIDEO_INFO).write_text(json.dumps(info, indent=1) + "\n")
        os.replace(self.tmp, self.final)
        return self.final

    def abort(self) -> None:
        self._data.close()
        for sink in self._sinks.values():
            sink.close()
        shutil.rmtree(self.tmp, ignore_errors=True)


class _PngFolder:
    """Frames as folder/<index>.png."""

    def __init__(self, folder: Path, compression: int):
        self.folder, self.compression, self.count = folder, compression, 0
        folder.mkdir(exist_ok=True)

    def add(self, image: np.ndarray) -> None:
        import cv2

        cv2.imwrite(str(self.folder / f"{self.count}.png"), np.ascontiguousarray(image[..., ::-1]),
                    [cv2.IMWRITE_PNG_COMPRESSION, self.compression])
        self.count += 1

    def close(self) -> None:
        """Nothing to finish: every frame is its own file."""


def read_motion(path: str | Path, check_images: bool = True) -> Motion:
    """Load one motion folder; DatasetError names the file and line of what is wrong."""
    path = Path(path)
    data_file = path / "data.txt"
    if not data_file.is_file():
        raise DatasetError(f"{data_file}: missing (every motion folder holds a data.txt)")
    rows = []
    for line_no, line in enumerate(_read_text(data_file).splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != N_COLUMNS:
            raise DatasetError(f"{data_file}, line {line_no}: {len(fields)} values, expected {N_COLUMNS} "
                               f"({', '.join(COLUMNS)})")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise DatasetError(f"{data_file}, line {line_no}: not a number in {line.strip()!r}") from None
        if not all(np.isfinite(values)):
            raise DatasetError(f"{data_file}, line {line_no}: non-finite value in {line.strip()!r}")
        rows.append(values)
    if not rows:
        raise DatasetError(f"{data_file}: no rows")
    data = np.array(rows)
    video = _read_video_info(path, len(rows)) if (path / VIDEO_INFO).is_file() else None
    if check_images and video is None:
        for i in range(len(rows)):
            if not (path / "imgs" / f"{i}.png").is_file():
                raise DatasetError(f"{path / 'imgs' / f'{i}.png'}: missing image for line {i + 1} of {data_file}")
    sidecar = None
    if (path / SIDECAR).is_file():
        sidecar = read_sidecar(path / SIDECAR, len(rows))
    return Motion(path, data, sidecar, video, None if video is None else _read_effects(path, video))


def _read_video_info(path: Path, n_rows: int) -> dict:
    """A compact motion's frames.json, checked against its data.txt and its video files."""
    info_path = path / VIDEO_INFO
    info = _json_object(info_path)
    for key in ("frames", "width", "height"):
        value = info.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise DatasetError(f"{info_path}: field '{key}' must be a positive integer, got {value!r}")
    if info["frames"] != n_rows:
        raise DatasetError(f"{info_path}: {info['frames']} frames, but data.txt has {n_rows} rows")
    if not isinstance(info.get("backgrounds"), bool):
        raise DatasetError(f"{info_path}: field 'backgrounds' must be true or false")
    for folder in ("imgs", BACKGROUNDS) if info["backgrounds"] else ("imgs",):
        if not (path / VIDEOS[folder]).is_file():
            raise DatasetError(f"{path / VIDEOS[folder]}: missing (named by {info_path})")
    return info


def _read_effects(path: Path, info: dict) -> EffectsTrack | None:
    """A compact motion's image effects (frames.json's "effects"), checked; None where it has none."""
    if "effects" not in info:
        return None
    folders = ("imgs", BACKGROUNDS) if info["backgrounds"] else ("imgs",)
    try:
        return EffectsTrack.from_dict(info["effects"], (info["height"], info["width"], 3),
                                      {folder: info["frames"] for folder in folders})
    except ValueError as exc:
        raise DatasetError(f"{path / VIDEO_INFO}: {exc}") from None


def _read_text(path: Path) -> str:
    try:
        return path.read_text()
    except OSError as exc:
        raise DatasetError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise DatasetError(f"{path}: not a text file") from None


def _json_object(path: Path) -> dict:
    try:
        value = json.loads(_read_text(path))
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise DatasetError(f"{path}: not a JSON object")
    return value


def read_sidecar(path: Path, n_frames: int) -> dict:
    """motion.json, with the fields this package reads checked: a field that is wrong is named."""
    sidecar = _json_object(path)
    fps = sidecar.get("camera_fps", 30.0)
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps < float("inf"):
        raise DatasetError(f"{path}: field 'camera_fps' must be a positive number, got {fps!r}")
    if not isinstance(sidecar.get("object", ""), str):
        raise DatasetError(f"{path}: field 'object' must be a string, got {sidecar['object']!r}")
    if "cover" in sidecar:
        from .preprocess import cover_from_dict

        cover_from_dict(sidecar["cover"], str(path))
    for key in ("trash_pixels", "trash_pixels_calibrated"):
        if key not in sidecar:
            continue
        try:
            pixels = np.asarray(sidecar[key], dtype=float)
        except (TypeError, ValueError):
            pixels = None
        if pixels is None or pixels.shape != (n_frames, 2) or not np.all(np.isfinite(pixels)):
            raise DatasetError(f"{path}: field '{key}' must hold one finite (u, v) pair per frame "
                               f"({n_frames} frames in data.txt)")
    if sidecar.get("scenery") is not None:   # scored per condition (conditions.py): read now, not after scoring
        try:
            levels(sidecar["scenery"])
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            raise DatasetError(f"{path}: field 'scenery' is not a recorded scenery ({type(exc).__name__}: "
                               f"{exc})") from None
    return sidecar


def read_dataset(root: str | Path, check_images: bool = True) -> list[Motion]:
    """All motion folders of a dataset, in name order (temporary `.partial` folders are skipped)."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder")
    motions = [read_motion(p, check_images) for p in sorted(root.iterdir())
               if p.is_dir() and not p.name.startswith(".")]
    if not motions:
        raise DatasetError(f"{root}: no motion folders")
    return motions


def copy_manifest(manifest: Path, out: Path, crf: int) -> None:
    """A dataset's settings (its MANIFEST) for a copy `out` of it whose frames were coded at `crf`:
    byte for byte where lossless (0), else with its `crf` set to it, so that a generation into the
    copy adds no motions of another coding (a lossy dataset's MANIFEST has its crf already)."""
    if not crf:
        shutil.copyfile(manifest, out)
        return
    write_json(out, {**read_json_object(manifest), "crf": crf})
