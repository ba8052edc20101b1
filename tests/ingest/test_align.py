"""`ingest.align` on plain arrays: where the video sits in its log, from motion against speed."""

from __future__ import annotations

import numpy as np

from drivelake.ingest.align import align_video_to_log


def _pattern_mps(t_s: np.ndarray) -> np.ndarray:
    """A drive with one stop and a surge: unambiguous over its 15 s."""
    return np.interp(t_s, [0, 2, 4, 5.5, 7, 9.5, 11, 15], [12, 12, 0, 0, 9, 14, 5, 11])


def test_a_few_perfect_samples_past_the_log_end_do_not_beat_the_whole_video():
    """The log holds the video's 15 s with 1 m/s noise at 20 s, then, after it, the first 9.5 s
    again without noise, and ends: placing the video there leaves 40% of it hanging off the
    log's end, yet fits its 10 samples slightly better (r 0.992) than the 16 true ones (0.991).
    Ranked by significance (Fisher z * sqrt(n - 3)), the true offset wins and is accepted;
    ranked by r, the partial one won (and had to be declined)."""
    rng = np.random.default_rng(1)
    video_t_s = np.arange(0, 15, 1 / 15)
    log_t_s = np.arange(0.0, 45.0, 1.0) + 0.3
    speed_mps = np.full(log_t_s.shape, 10.0)
    filming = (log_t_s >= 20.0) & (log_t_s <= 35.0)
    speed_mps[filming] = (_pattern_mps(log_t_s[filming] - 20.0)
                          + rng.normal(0, 1.0, filming.sum()))
    after = log_t_s > 35.0
    speed_mps[after] = _pattern_mps(log_t_s[after] - 35.5)
    found = align_video_to_log(video_t_s, _pattern_mps(video_t_s), log_t_s, speed_mps)
    assert found.ok and abs(found.offset_s - 20.0) < 0.2 and found.overlap_share > 0.99
