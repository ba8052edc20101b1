"""Video decoding across segment files: continuous indices and window seeking."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.media.encode import H264Writer
from drivelake.media.video import VideoError, iter_frames, iter_window


@pytest.fixture(scope="module")
def segments(tmp_path_factory):
    """Three 40-frame segments whose frames carry their global index as brightness."""
    folder = tmp_path_factory.mktemp("seg")
    paths = []
    for s in range(3):
        path = folder / f"scene_{s:03d}.mp4"
        with H264Writer(path, 30, 64, 48, crf=0, gop=12) as writer:
            for k in range(40):
                writer.write(np.full((48, 64, 3), 2 * (40 * s + k), np.uint8))
        paths.append(path)
    return paths


def _index(frame) -> int:
    """Undo the limited-range luma of yuv420p (Y = 16 + 219/255 * gray)."""
    return int(round((float(frame.gray().mean()) - 16) * 255 / 219 / 2))


def test_segments_decode_as_one_stream_with_continuous_time(segments):
    frames = list(iter_frames(segments))
    assert [f.index for f in frames] == list(range(120))
    assert np.abs(np.array([_index(f) for f in frames]) - np.arange(120)).max() <= 1
    assert np.allclose(np.diff([f.pts_s for f in frames]), 1 / 30, atol=1e-3)


@pytest.mark.parametrize("first, last", [(5, 9), (30, 85), (79, 80), (100, 119)])
def test_a_window_seeks_and_yields_exactly_its_frames(segments, first, last):
    frames = [(f.pts_s, f.segment, f.gray().copy()) for f in iter_frames(segments)]
    pts = np.array([f[0] for f in frames])
    seg = np.array([f[1] for f in frames])
    got = [(f.index, f.gray().copy()) for f in iter_window(segments, pts, seg, first, last)]
    assert [k for k, _ in got] == list(range(first, last + 1))
    assert all(np.array_equal(gray, frames[k][2]) for k, gray in got)  # the very same pictures


def test_a_missing_segment_is_a_video_error_naming_it(segments, tmp_path):
    with pytest.raises(VideoError, match="file not found"):
        list(iter_frames([segments[0], tmp_path / "gone.mp4"]))


def test_the_blue_chroma_of_a_box_is_read_from_the_decoders_plane(tmp_path):
    """Left half yellow, right half blue: `Frame.cb` at odd box edges gives each half's Cb
    (low for yellow, high for blue) at luma resolution, as a colour conversion would."""
    path = tmp_path / "halves.mp4"
    image = np.zeros((48, 64, 3), np.uint8)
    image[:, :32] = (40, 215, 250)
    image[:, 32:] = (220, 60, 30)
    with H264Writer(path, 30, 64, 48, crf=0, gop=12) as writer:
        writer.write(image)
    frame = next(iter_frames([path]))
    cb = frame.cb((27, 5, 39, 20))
    assert cb.shape == (15, 12)
    assert cb[:, :5].max() < 60 and cb[:, 5:].min() > 180
