"""H.264 MP4 writing through PyAV (OpenCV's FFmpeg cannot encode H.264); used by sim and
explorer."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from types import TracebackType

import av
import numpy as np


def fps_fraction(fps: float) -> Fraction:
    """29.97 -> 30000/1001; integral rates stay integral."""
    if abs(fps - round(fps)) < 1e-6:
        return Fraction(round(fps))
    return Fraction(round(fps * 1001), 1001)


class H264Writer:
    """Append BGR frames to an H.264 (yuv420p) MP4 file; frame k gets pts k / fps."""

    def __init__(self, path: str | Path, fps: float, width_px: int, height_px: int,
                 crf: int = 23, preset: str = "veryfast", gop: int = 60,
                 metadata: dict[str, str] | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._container = av.open(str(self.path), mode="w")
        self._container.metadata.update(metadata or {})  # e.g. creation_time, as cameras write
        self._rate = fps_fraction(fps)
        self._stream = self._container.add_stream("libx264", rate=self._rate)
        self._stream.width, self._stream.height = width_px, height_px
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf), "preset": preset, "g": str(gop)}
        self.n_frames = 0

    def write(self, bgr: np.ndarray) -> None:
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(bgr), format="bgr24")
        frame.pts = self.n_frames
        frame.time_base = 1 / self._rate
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.n_frames += 1

    def close(self) -> None:
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()

    def __enter__(self) -> H264Writer:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
