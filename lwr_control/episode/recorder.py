"""Writing an episode to disk as it runs: log.csv (flushed), episode.mp4, summary.json.

Partial outputs carry a temporary name and are renamed once complete, so a crash or a stop never
leaves a file that looks finished but is not; the log is flushed every FLUSH_ROWS rows (0.1 s of a
500 Hz episode), so a crash leaves a readable log.
"""
from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from perception.outputs import write_json

FLUSH_ROWS = 50
# what a run leaves in its folder (forcing.png is plots.py's), temporary names included
OUTPUTS = ("summary.json", "log.csv", "episode.mp4", "forcing.png", "*.partial", "*.partial.*")
# the thesis' data.txt columns (Table 2.1), then ours
THESIS_COLUMNS = (["s"] + [f"q{i}" for i in range(1, 8)] + ["tool_x", "tool_y", "trash_x", "trash_y"]
                  + ["F1", "F2", "F3"])


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


MARK_COLOUR = (255, 40, 40)


def draw_marks(image: np.ndarray, marks, labels=()) -> np.ndarray:
    """A copy of the frame with a circle and a cross hair at each (u, v), and each of `labels` (if
    given, one per mark) written beside its mark."""
    import cv2

    out = image.copy()
    for i, (u, v) in enumerate(marks):
        centre = (int(round(u)), int(round(v)))
        cv2.circle(out, centre, 9, MARK_COLOUR, 2, lineType=cv2.LINE_AA)
        cv2.drawMarker(out, centre, MARK_COLOUR, cv2.MARKER_CROSS, 6, 1)
        if i < len(labels):
            cv2.putText(out, labels[i], (centre[0] + 11, centre[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                        MARK_COLOUR, 1, lineType=cv2.LINE_AA)
    return out


class EpisodeRecorder:
    """Log rows at the control rate and camera frames at the camera rate into `out_dir`."""

    def __init__(self, out_dir: str | Path, extra_columns: list[str], fps: float, video: bool = True):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.columns = THESIS_COLUMNS + list(extra_columns)
        self._log_tmp = self.out_dir / "log.csv.partial"
        self._log_file = open(self._log_tmp, "w", newline="")
        self._csv = csv.writer(self._log_file)
        self._csv.writerow(self.columns)
        self._rows = 0
        self._video_tmp = self.out_dir / "episode.partial.mp4"
        self._video = None
        if video:
            import imageio.v2 as imageio

            self._video = imageio.get_writer(self._video_tmp, fps=fps, codec="libx264", quality=7,
                                             macro_block_size=8, ffmpeg_log_level="error")

    @property
    def wants_frames(self) -> bool:
        return self._video is not None

    def row(self, values) -> None:
        if len(values) != len(self.columns):
            raise ValueError(f"log row has {len(values)} values for {len(self.columns)} columns")
        # 10 significant digits: replaying a log differentiates it, and 6 digits made 600 rad/s^3 of jerk
        self._csv.writerow([f"{v:.10g}" if isinstance(v, (float, np.floating)) else v for v in values])
        self._rows += 1
        if self._rows % FLUSH_ROWS == 0:
            self._log_file.flush()

    def frame(self, image: np.ndarray, marks=(), labels=()) -> None:
        """A camera frame for the video; `marks` are full-frame (u, v) pixel positions to circle
        (the predicted trash position, as the thesis' Fig. 3.18 shows it), `labels` text beside them."""
        if self._video is not None:
            self._video.append_data(draw_marks(image, marks, labels) if len(marks) else image)

    def abort(self) -> None:
        """After an episode that raised: close the files under their temporary names, the log
        flushed, as a crash would leave them (lwr replay reads such a log)."""
        self._log_file.close()
        if self._video is not None:
            self._video.close()

    def close(self, summary: dict) -> None:
        """Finish the files, rename them to their final names, write summary.json."""
        self._log_file.close()
        os.replace(self._log_tmp, self.out_dir / "log.csv")
        if self._video is not None:
            self._video.close()
            os.replace(self._video_tmp, self.out_dir / "episode.mp4")
        write_json(self.out_dir / "summary.json", summary, indent=2, default=_json_default)
