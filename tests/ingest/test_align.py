"""`ingest.align` on plain arrays: where the video sits in its log, from motion against speed."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_a_course_rate_is_wrapped_and_leaves_out_a_standing_car_and_glitches():
    from drivelake.ingest.align import course_rate

    t_s = np.arange(6.0)
    course = np.array([358.0, 2.0, 6.0, 200.0, 10.0, 14.0])  # a 190 deg jump at 10 m/s: glitch
    speed = np.array([10.0, 10.0, 10.0, 10.0, 10.0, 1.0])  # the last fix stands
    t, rate = course_rate(t_s, course, speed)
    assert t.tolist() == [0.5, 1.5] and rate == pytest.approx([4.0, 4.0])


def test_a_turn_in_the_course_settles_an_offset_the_speed_leaves_open():
    """A 40 s video whose speed swells and ebbs with a 10 s period fits its log's speed as well
    10 s either side, so speed alone declines; the one right turn in the log's course (and
    the video's turn measure) leaves a single offset, within 0.1 s."""
    from drivelake.ingest.align import Pairing, align_pairings, course_rate

    rng = np.random.default_rng(3)
    video_t_s = np.arange(0, 40, 1 / 15)

    def speed(t):
        return 10.0 + 3.0 * np.sin(2 * np.pi * t / 10.0)

    def rate(t):  # deg/s: a 90 deg right turn over 6 s at t = 22 s of the video
        return np.where(np.abs(t - 22.0) < 3.0, 15.0, 0.0)

    log_t_s = np.arange(-30.0, 70.0, 1.0) + 0.4
    log_speed = speed(log_t_s) + rng.normal(0, 0.3, log_t_s.size)
    fine = np.arange(-30.0, 70.0, 0.01)
    course = np.interp(log_t_s, fine, np.cumsum(rate(fine)) * 0.01) % 360 + rng.normal(
        0, 1.0, log_t_s.size)
    video_speed = speed(video_t_s) * (1 + rng.normal(0, 0.1, video_t_s.size))
    video_turn = rate(video_t_s) * 0.01 + rng.normal(0, 0.02, video_t_s.size)
    offset_s = 1000.0
    by_speed = Pairing(video_t_s, video_speed, log_t_s + offset_s, log_speed)
    alone = align_pairings([by_speed])
    assert not alone.ok and alone.spread_s > 5.0
    turn_t, turn_rate = course_rate(log_t_s + offset_s, course, log_speed)
    both = align_pairings([by_speed, Pairing(video_t_s, video_turn, turn_t, turn_rate)],
                          "log speed and course")
    assert both.ok and abs(both.offset_s - offset_s) < 0.1
    assert both.evidence().startswith("log speed and course vs image motion")
