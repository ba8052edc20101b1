"""Drive clock fit: frame-accurate wall time from where the overlay second ticks."""

import datetime as dt

import numpy as np
import pytest

from drivelake.ingest.clock import EPOCH, fit_clock

FPS = 30.0
T0 = dt.datetime(2026, 5, 4, 8, 0, 0)


def _shown(n: int, start_frac_s: float, fps: float = FPS, rate: float = 1.0):
    """What an overlay shows on each frame when frame 0 is `start_frac_s` into second T0."""
    pts = np.arange(n) / fps
    wall = start_frac_s + rate * pts
    return [T0 + dt.timedelta(seconds=int(np.floor(w))) for w in wall], pts


def test_fitted_second_matches_the_shown_second_on_every_frame():
    shown, pts = _shown(300, 0.37)
    fit = fit_clock(shown, pts, np.zeros(300, np.int16), "UTC")
    assert fit.n_ticks == 10 and fit.n_mismatched_frames == 0
    truth_s = (T0 - EPOCH).total_seconds() + 0.37 + pts
    assert np.max(np.abs(fit.local_s - truth_s)) < 0.5 / FPS


def test_utc_applies_the_profile_time_zone_including_dst():
    shown, pts = _shown(60, 0.5)
    summer = fit_clock(shown, pts, np.zeros(60, np.int16), "America/New_York")
    assert summer.local_s[0] - summer.utc_s[0] == pytest.approx(-4 * 3600)
    winter = [t.replace(month=1) for t in shown]
    assert fit_clock(winter, pts, np.zeros(60, np.int16), "America/New_York").local_s[0] \
        - fit_clock(winter, pts, np.zeros(60, np.int16), "America/New_York").utc_s[0] == -5 * 3600


def test_misread_second_is_rejected_and_the_clock_bridges_it():
    shown, pts = _shown(150, 0.2)
    for k in range(40, 70):  # a whole second read as 7 s later
        shown[k] = shown[k] + dt.timedelta(seconds=7)
    for k in range(100, 110):
        shown[k] = None  # unreadable
    fit = fit_clock(shown, pts, np.zeros(150, np.int16), "UTC")
    assert set(fit.time_flag[40:70]) == {"rejected"}
    assert set(fit.time_flag[100:110]) == {"unreadable"}
    good, _ = _shown(150, 0.2)
    assert all(np.floor(fit.local_s[k]) == (good[k] - EPOCH).total_seconds() for k in range(150))


def test_clock_rate_is_fitted_over_a_long_segment():
    shown, pts = _shown(30 * 120, 0.5, rate=1.002)  # a camera clock running 2000 ppm fast
    fit = fit_clock(shown, pts, np.zeros(len(pts), np.int16), "UTC")
    assert fit.n_mismatched_frames <= 2


def test_segments_get_their_own_offset():
    a, pts_a = _shown(90, 0.1)
    b, _ = _shown(90, 0.8)
    b = [t + dt.timedelta(seconds=60) for t in b]  # recording resumed a minute later
    pts = np.concatenate([pts_a, pts_a + 3.0])
    fit = fit_clock(a + b, pts, np.repeat(np.array([0, 1], np.int16), 90), "UTC")
    assert fit.n_mismatched_frames == 0


def test_a_reading_the_recogniser_was_unsure_of_is_left_out_and_flagged():
    """A second read 7 s off but unsure is flagged `low_confidence`, not fitted (nor even
    weighed as a rejection), and the clock bridges it."""
    shown, pts = _shown(150, 0.2)
    for k in range(40, 70):
        shown[k] = shown[k] + dt.timedelta(seconds=7)
    unsure = np.zeros(150, bool)
    unsure[40:70] = True
    fit = fit_clock(shown, pts, np.zeros(150, np.int16), "UTC", unsure)
    assert set(fit.time_flag[40:70]) == {"low_confidence"} and fit.n_rejected_frames == 0
    assert set(fit.time_flag[:40] + fit.time_flag[70:]) == {"ok"}
    good, _ = _shown(150, 0.2)
    assert all(np.floor(fit.local_s[k]) == (good[k] - EPOCH).total_seconds() for k in range(150))
