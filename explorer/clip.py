"""Cut a camera's frames first..last (every Nth) into an in-memory H.264 MP4 for the viewer.

Rerun plays H.264 MP4 natively (`AssetVideo`); each logged frame then points into the clip
by its timestamp (`VideoFrameReference`). Only the window is encoded, never a whole drive.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivelake.media.encode import H264Writer
from drivelake.media.video import iter_window


@dataclass(frozen=True)
class Clip:
    mp4: bytes
    frames: np.ndarray  # source frame number of each clip frame
    pts_ns: np.ndarray  # each clip frame's time within the clip


def cut(files: Sequence[str], all_pts_s: np.ndarray, all_segment: np.ndarray, first: int,
        last: int, fps: float, every_n: int = 1) -> Clip:
    """Frames first..last of the camera (every Nth), re-encoded at fps / every_n."""
    kept: list[int] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "clip.mp4"
        writer = None
        for frame in iter_window(files, all_pts_s, all_segment, first, last):
            if (frame.index - first) % every_n:
                continue
            bgr = frame.bgr()
            if writer is None:
                writer = H264Writer(path, fps / every_n, bgr.shape[1] // 2 * 2,
                                    bgr.shape[0] // 2 * 2, crf=26, gop=30)
            even = bgr[: bgr.shape[0] // 2 * 2, : bgr.shape[1] // 2 * 2]  # H.264 wants even sizes
            writer.write(np.ascontiguousarray(even))
            kept.append(frame.index)
        if writer is None:
            raise ValueError(f"no frames {first}..{last} could be decoded from {files[0]}")
        writer.close()
        data = path.read_bytes()
    step_ns = 1e9 * every_n / fps
    return Clip(data, np.asarray(kept), np.round(np.arange(len(kept)) * step_ns).astype(np.int64))
