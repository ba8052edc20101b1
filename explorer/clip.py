"""Cut a camera's frames first..last (every Nth) into an in-memory H.264 MP4 for the viewer.

Rerun plays H.264 MP4 natively (`AssetVideo`); each logged frame then points into the clip
by its timestamp (`VideoFrameReference`). Only the window goes into the clip, never a whole
drive. Where the camera already wrote H.264 and the window lies in one file, its packets are
copied from the keyframe before `first` (no decode, no encode: a 30 s visit takes a fraction of
a second); otherwise (other codecs, a window across two segment files, a decimated drive
view) the frames are decoded and re-encoded.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import av
import numpy as np

from drivelake.media.encode import H264Writer
from drivelake.media.video import VideoError, is_image_sequence, iter_window

COPYABLE_CODECS = frozenset({"h264"})


@dataclass(frozen=True)
class Clip:
    mp4: bytes
    frames: np.ndarray  # source frame number of each clip frame, in display order
    copied: bool  # packets copied from the camera's file (else re-encoded)


def cut(files: Sequence[str], all_pts_s: np.ndarray, all_segment: np.ndarray, first: int,
        last: int, fps: float, every_n: int = 1) -> Clip:
    """The clip of frames first..last. A copied clip may start a few frames early (at the
    keyframe) and end a few late (B-frames); `frames` says which source frame each one is."""
    if every_n == 1 and not is_image_sequence(files) and all_segment[first] == all_segment[last]:
        copied = _copy(Path(files[int(all_segment[first])]), all_pts_s, all_segment, first, last)
        if copied is not None:
            return copied
    return reencode(files, all_pts_s, all_segment, first, last, fps, every_n)


def _nearest(sorted_s: np.ndarray, at_s: np.ndarray) -> np.ndarray:
    """Index of the nearest value in ascending `sorted_s` for each of `at_s` (a segment can
    hold an hour of frames: no frames x packets matrix)."""
    if len(sorted_s) == 1:
        return np.zeros(len(at_s), dtype=np.int64)
    right = np.clip(np.searchsorted(sorted_s, at_s), 1, len(sorted_s) - 1)
    left = right - 1
    return np.where(np.abs(sorted_s[left] - at_s) <= np.abs(sorted_s[right] - at_s), left, right)


def _copy(path: Path, all_pts_s: np.ndarray, all_segment: np.ndarray, first: int,
          last: int) -> Clip | None:
    """The window's packets from the keyframe before `first`, remuxed; None where the file's
    codec is not one the viewer plays."""
    seg_idx = np.flatnonzero(all_segment == all_segment[first])
    seg_rel_s = all_pts_s[seg_idx] - all_pts_s[seg_idx[0]]
    try:
        source = av.open(str(path))
    except av.error.FFmpegError as exc:
        raise VideoError(path, f"cannot open as video ({exc.strerror or exc})") from None
    with source:
        stream = source.streams.video[0]
        if stream.codec_context.name not in COPYABLE_CODECS:
            return None
        tb = stream.time_base
        start_s = float(stream.start_time * tb) if stream.start_time else 0.0
        first_s = start_s + float(seg_rel_s[first - seg_idx[0]])
        last_s = start_s + float(seg_rel_s[last - seg_idx[0]])
        source.seek(max(0, int(first_s / tb) - 1), stream=stream, backward=True,
                    any_frame=False)
        packets = []
        for packet in source.demux(stream):
            if packet.dts is None or packet.pts is None:
                continue  # the demuxer's flush packet
            if not packets and not packet.is_keyframe:
                continue
            if float(packet.dts * tb) > last_s + 1e-6:
                break  # decode order has passed the last frame shown
            packets.append(packet)
        if not packets:
            return None
        shown_s = np.sort([float(p.pts * tb) for p in packets]) - start_s
        frames = seg_idx[0] + _nearest(seg_rel_s, shown_s)
        offset = min(p.dts for p in packets)
        with tempfile.TemporaryDirectory() as tmp:
            out_path = Path(tmp) / "clip.mp4"
            with av.open(str(out_path), mode="w") as out:
                target = out.add_stream_from_template(stream)
                for packet in packets:
                    packet.pts -= offset
                    packet.dts -= offset
                    packet.stream = target
                    out.mux(packet)
            data = out_path.read_bytes()
    return Clip(data, frames.astype(np.int64), True)


def reencode(files: Sequence[str], all_pts_s: np.ndarray, all_segment: np.ndarray, first: int,
              last: int, fps: float, every_n: int) -> Clip:
    """Frames first..last (every Nth), decoded and encoded again at fps / every_n."""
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
                                    bgr.shape[0] // 2 * 2, crf=26, preset="ultrafast", gop=30)
            even = bgr[: bgr.shape[0] // 2 * 2, : bgr.shape[1] // 2 * 2]  # H.264 wants even sizes
            writer.write(np.ascontiguousarray(even))
            kept.append(frame.index)
        if writer is None:
            raise ValueError(f"no frames {first}..{last} could be decoded from {files[0]}")
        writer.close()
        data = path.read_bytes()
    return Clip(data, np.asarray(kept), False)
