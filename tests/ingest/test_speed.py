"""Overlay speed: plausibility checks and distance along the drive clock."""

import numpy as np
import pytest

from drivelake.ingest.overlay.track import Run
from drivelake.ingest.speed import speed_track


def _runs(values_kmh, frames_each=30):
    return [Run(i * frames_each, (i + 1) * frames_each - 1, v if v is None or v == "dashes"
                else (float(v), "km/h"), score=1.0)
            for i, v in enumerate(values_kmh)]


def _clean(runs):
    for r in runs:
        if r.value == "dashes":
            r.value = ("dashes", "km/h")
    return runs


def test_constant_speed_integrates_to_speed_times_time():
    runs = _runs([36] * 10)
    t = np.arange(300) / 30.0
    track = speed_track(runs, t, 70, 8)
    assert track.dist_m[-1] == pytest.approx(10.0 * t[-1], rel=1e-6)
    assert set(track.speed_flag) == {"ok"}


def test_out_of_range_and_implausible_jumps_are_rejected():
    runs = _runs([36, 36, 300, 36, 36, 36])  # 300 km/h = 83 m/s, beyond 70 m/s
    track = speed_track(runs, np.arange(180) / 30.0, 70, 8)
    assert set(track.speed_flag[60:90]) == {"out_of_range"}
    runs = _runs([36, 36, 90, 36, 36])
    track = speed_track(runs, np.arange(150) / 30.0, 70, 8)
    assert set(track.speed_flag[60:90]) == {"accel"} and np.isnan(track.speed_mps[60:90]).all()
    assert set(track.speed_flag[90:]) == {"ok"}


def test_dashes_and_unreadable_give_no_speed_and_distance_is_bridged():
    runs = _clean(_runs([36, "dashes", None, 36]))
    track = speed_track(runs, np.arange(120) / 30.0, 70, 8)
    assert track.speed_flag[30] == "dashes" and track.speed_flag[60] == "unreadable"
    assert np.isnan(track.speed_mps[30:90]).all()
    assert track.dist_m[-1] == pytest.approx(10.0 * 119 / 30.0, rel=1e-6)


def test_speed_lag_shifts_the_reconstruction_earlier():
    runs = _runs([0, 0, 36, 36, 36])
    t = np.arange(150) / 30.0
    late = speed_track(runs, t, 70, 20, lag_s=0.0).dist_m[-1]
    early = speed_track(runs, t, 70, 20, lag_s=0.5).dist_m[-1]
    assert early == pytest.approx(late + 10.0 * 0.5, rel=1e-3)


def test_no_overlay_means_no_speed_and_no_distance():
    track = speed_track(None, np.arange(10) / 30.0, 70, 8)
    assert set(track.speed_flag) == {"no_overlay"} and np.isnan(track.dist_m).all()


def test_readings_that_agree_with_each_other_restart_the_filter_after_a_bad_first_one():
    runs = _runs([120, 30, 30, 30, 30, 30])  # a misread first value must not poison the rest
    track = speed_track(runs, np.arange(180) / 30.0, 70, 8)
    assert set(track.speed_flag[30:]) == {"ok"}


def _true_drive(t_s: np.ndarray, rest_from_s: float, rest_until_s: float, accel_mps2: float):
    """Speed of a car braking to rest and setting off again at a constant rate, from 10 m/s."""
    braking = np.clip(10.0 - accel_mps2 * (t_s - (rest_from_s - 10.0 / accel_mps2)), 0.0, 10.0)
    leaving = np.clip(accel_mps2 * (t_s - rest_until_s), 0.0, 10.0)
    return np.where(t_s < rest_until_s, braking, leaving)


@pytest.mark.parametrize("release_s", [15.1, 15.35, 15.85])
@pytest.mark.parametrize("accel_mps2", [1.0, 2.5])
def test_the_odometer_sets_off_from_rest_when_the_car_does(release_s, accel_mps2):
    # the overlay updates on whole seconds with the speed 0.4 s before, in whole km/h; the car
    # halts at 10.3 s and sets off between two readings. A ramp from the last 0 read ran the
    # odometer up to 0.44 m ahead in the 3 s after.
    fps, lag_s = 30, 0.4
    t = np.arange(25 * fps) / fps
    fine_t = np.arange(0, 25, 1e-3)
    fine_v = _true_drive(fine_t, 10.3, release_s, accel_mps2)
    true_dist = np.interp(t, fine_t, np.concatenate([[0], np.cumsum(fine_v[1:] * 1e-3)]))
    shown = np.round(np.interp(np.floor(t) - lag_s, fine_t, fine_v) * 3.6)
    runs, start = [], 0
    for k in range(1, len(t) + 1):
        if k == len(t) or shown[k] != shown[start]:
            runs.append(Run(start, k - 1, (float(shown[start]), "km/h"), score=1.0))
            start = k
    err = speed_track(runs, t, 70, 8, lag_s=lag_s).dist_m - true_dist
    err -= err[int((release_s - 0.5) * fps)]  # from where the car stood
    assert np.abs(err[int(release_s * fps):int((release_s + 3) * fps)]).max() < 0.25


def test_a_reading_the_recogniser_was_unsure_of_is_shown_but_not_used():
    """A speed read at 0.4 confidence (noise made into text) is kept as shown, flagged
    `low_confidence`, and neither accepted nor bridged over as if measured."""
    runs = _runs([36, 36, 99, 36])
    runs[2].score = 0.4
    track = speed_track(runs, np.arange(120) / 30.0, 70, 8)
    assert set(track.speed_flag[60:90]) == {"low_confidence"}
    assert np.isnan(track.speed_mps[60:90]).all() and (track.overlay_speed[60:90] == 99).all()
    assert set(track.speed_flag[:60] + track.speed_flag[90:]) == {"ok"}
