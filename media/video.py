"""Video decoding shared by ingest, processors and the explorer (PyAV, threaded decode).

A camera's recording may be split into ordered segment files; `iter_frames` walks them as one
stream with a continuous frame index and container time. A camera may also be an image
sequence (stills logged at their capture times): one frame per file, in the order given, whose
container time is its index (the capture time is in the file name; ingest reads it there).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import av
import numpy as np

FINGERPRINT_CHUNK_B: Final = 1 << 20
IMAGE_SUFFIXES: Final = frozenset({".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp"})


class VideoError(RuntimeError):
    """A video file that cannot be opened or decoded; the message names the file."""

    def __init__(self, path: os.PathLike | str, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path, self.problem = str(path), problem


@dataclass(frozen=True)
class VideoInfo:
    path: str
    codec: str
    width_px: int
    height_px: int
    fps: float
    n_frames: int  # from the container header; 0 when it does not say
    duration_s: float
    creation_time: str | None = None  # the container's `creation_time` tag, as written


# planar YUV formats: (horizontal, vertical) luma pixels per chroma pixel
_CHROMA_STEPS: Final = {"yuv420p": (2, 2), "yuvj420p": (2, 2), "yuv422p": (2, 1),
                        "yuvj422p": (2, 1), "yuv444p": (1, 1), "yuvj444p": (1, 1)}
_LUMA_FIRST: Final = frozenset({*_CHROMA_STEPS, "nv12", "gray"})  # plane 0 is the luma


@dataclass(frozen=True)
class Frame:
    """One decoded frame: its index over all segments, its segment and container time."""

    index: int
    segment: int
    pts_s: float
    _frame: av.VideoFrame

    def gray(self) -> np.ndarray:
        """The luma plane as a (H, W) uint8 view (no colour conversion)."""
        plane = self._frame.planes[0]
        if self._frame.format.name in _LUMA_FIRST:
            buf = np.frombuffer(plane, np.uint8).reshape(plane.height, plane.line_size)
            return buf[:, : plane.width]
        return self._frame.to_ndarray(format="gray")

    def bgr(self) -> np.ndarray:
        return np.ascontiguousarray(self._frame.to_ndarray(format="bgr24"))

    def cb(self, box_px: tuple[int, int, int, int]) -> np.ndarray:
        """The blue-difference chroma (Cb) of a box `(x0, y0, x1, y1)`, at luma resolution:
        read from the decoder's own plane (chroma pixels repeated), no colour conversion."""
        x0, y0, x1, y1 = box_px
        name = self._frame.format.name
        steps = _CHROMA_STEPS.get(name)
        if steps is None:
            import cv2

            bgr = self.bgr()[y0:y1, x0:x1]
            return cv2.cvtColor(bgr, cv2.COLOR_BGR2YCrCb)[..., 2]
        sx, sy = steps
        plane = self._frame.planes[1]
        buf = np.frombuffer(plane, np.uint8).reshape(plane.height, plane.line_size)
        part = buf[y0 // sy:(y1 + sy - 1) // sy, x0 // sx:(x1 + sx - 1) // sx]
        full = np.repeat(np.repeat(part, sy, axis=0), sx, axis=1)
        return full[y0 % sy:y0 % sy + (y1 - y0), x0 % sx:x0 % sx + (x1 - x0)]


def fingerprint(path: os.PathLike | str) -> str:
    """A content fingerprint that is cheap on multi-GB videos: size + sha256 of 3 sampled MiB."""
    size = os.path.getsize(path)
    digest = hashlib.sha256(str(size).encode())
    with open(path, "rb") as fh:
        for offset in sorted({0, max(0, size // 2 - FINGERPRINT_CHUNK_B // 2),
                              max(0, size - FINGERPRINT_CHUNK_B)}):
            fh.seek(offset)
            digest.update(fh.read(FINGERPRINT_CHUNK_B))
    return f"fp1:{size}:{digest.hexdigest()[:32]}"


def _open(path: Path) -> av.container.InputContainer:
    if not path.exists():
        raise VideoError(path, "file not found")
    if path.stat().st_size == 0:
        raise VideoError(path, "empty file (0 bytes)")
    try:
        container = av.open(str(path))
    except av.error.FFmpegError as exc:
        raise VideoError(path, f"cannot open as video ({exc.strerror or exc})") from None
    if not container.streams.video:
        container.close()
        raise VideoError(path, "no video stream")
    return container


def _image_frame(path: Path) -> av.VideoFrame:
    container = _open(path)
    try:
        return next(container.decode(container.streams.video[0]))
    except (av.error.FFmpegError, StopIteration) as exc:
        raise VideoError(path, f"cannot decode image ({exc})") from None
    finally:
        container.close()


def is_image_sequence(paths: Sequence[os.PathLike | str]) -> bool:
    return bool(paths) and all(is_image(p) for p in paths)


def probe(path: os.PathLike | str) -> VideoInfo:
    """Codec, size, rate and frame count from the container header."""
    path = Path(path)
    container = _open(path)
    try:
        stream = container.streams.video[0]
        rate = stream.average_rate or stream.guessed_rate
        fps = float(rate) if rate else 0.0
        duration_s = float(stream.duration * stream.time_base) if stream.duration else (
            container.duration / 1e6 if container.duration else 0.0)
        created = container.metadata.get("creation_time") or stream.metadata.get("creation_time")
        return VideoInfo(str(path), stream.codec_context.name, stream.codec_context.width,
                         stream.codec_context.height, fps, int(stream.frames or 0), duration_s,
                         created)
    finally:
        container.close()


def iter_frames(paths: Sequence[os.PathLike | str]) -> Iterator[Frame]:
    """Decode ordered segment files as one stream.

    Container time is continuous: each segment starts where the previous one ended (its last
    frame time plus one frame). A decode error mid-file raises VideoError after the frames
    decoded so far have been yielded.
    """
    if is_image_sequence(paths):
        for index, raw_path in enumerate(paths):
            yield Frame(index, 0, float(index), _image_frame(Path(raw_path)))
        return
    index, offset_s = 0, 0.0
    for segment, raw_path in enumerate(paths):
        path = Path(raw_path)
        container = _open(path)
        try:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            rate = stream.average_rate or stream.guessed_rate
            frame_dt_s = 1.0 / float(rate) if rate else 0.0
            first_s, last_s = None, None
            try:
                for frame in container.decode(stream):
                    t = frame.time if frame.time is not None else (index * frame_dt_s)
                    first_s = t if first_s is None else first_s
                    last_s = t
                    yield Frame(index, segment, offset_s + (t - first_s), frame)
                    index += 1
            except av.error.FFmpegError as exc:
                raise VideoError(path, f"decode failed after frame {index} "
                                 f"({exc.strerror or exc})") from None
            if first_s is None:
                raise VideoError(path, "no decodable frames (truncated or corrupt)")
            offset_s += (last_s - first_s) + frame_dt_s
        finally:
            container.close()


def is_image(path: os.PathLike | str) -> bool:
    return Path(path).suffix.lower() in IMAGE_SUFFIXES


def iter_window(paths: Sequence[os.PathLike | str], pts_s: np.ndarray, segment: np.ndarray,
                first: int, last: int) -> Iterator[Frame]:
    """Frames `first..last` (indices over all segments, as ingest numbered them), seeking to the
    keyframe before `first` instead of decoding from the start.

    `pts_s`/`segment` are the camera's per-frame container times and segment numbers from the
    lake; decoded frames are matched to indices by their time within the segment.
    """
    if is_image_sequence(paths):
        for index in range(first, last + 1):
            yield Frame(index, 0, float(pts_s[index]), _image_frame(Path(paths[index])))
        return
    index = first
    while index <= last:
        seg = int(segment[index])
        seg_idx = np.flatnonzero(segment == seg)
        seg_rel_s = pts_s[seg_idx] - pts_s[seg_idx[0]]
        path = Path(paths[seg])
        container = _open(path)
        try:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            start_s = float(stream.start_time * stream.time_base) if stream.start_time else 0.0
            target_s = start_s + float(seg_rel_s[index - seg_idx[0]])
            container.seek(max(0, int(target_s / stream.time_base) - 1), stream=stream,
                           backward=True, any_frame=False)
            try:
                for frame in container.decode(stream):
                    rel = (frame.time if frame.time is not None else target_s) - start_s
                    k = int(seg_idx[0] + np.argmin(np.abs(seg_rel_s - rel)))
                    if k < index:
                        continue
                    if k > last:
                        return
                    yield Frame(k, seg, float(pts_s[k]), frame)
                    index = k + 1
                    if k == seg_idx[-1]:
                        break
            except av.error.FFmpegError as exc:
                raise VideoError(path, f"decode failed near frame {index} "
                                 f"({exc.strerror or exc})") from None
        finally:
            container.close()
        if index <= last and index <= seg_idx[-1]:
            raise VideoError(path, f"frames {index}..{min(last, seg_idx[-1])} not decodable")
