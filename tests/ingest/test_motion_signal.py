"""Image motion against a known speed: a textured level road rendered in perspective."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.ingest.motion_signal import MotionSignal

FOCAL_PX, HEIGHT_M, HORIZON_PX = 300.0, 1.3, 70
WIDTH_PX, ROWS_PX, FPS = 320, 180, 30.0


def _road_texture(seed: int = 4) -> np.ndarray:
    """Asphalt-like grain at several scales on a 0.02 m grid, 40 m x 80 m, wrapping."""
    import cv2

    rng = np.random.default_rng(seed)
    grain = np.zeros((4000, 2000), np.float32)
    for cell, weight in ((1, 30.0), (4, 40.0), (16, 40.0)):
        noise = rng.normal(0, 1, (4000 // cell, 2000 // cell)).astype(np.float32)
        grain += weight * cv2.resize(noise, (2000, 4000), interpolation=cv2.INTER_LINEAR)
    return np.clip(128 + grain, 0, 255).astype(np.uint8)


def _frame(texture: np.ndarray, odometer_m: float, sky: np.ndarray) -> np.ndarray:
    """The road seen from HEIGHT_M above it, the horizon at HORIZON_PX; sky above it."""
    frame = sky.copy()
    rows = np.arange(HORIZON_PX + 1, ROWS_PX)
    ahead_m = FOCAL_PX * HEIGHT_M / (rows - HORIZON_PX)
    right_m = (np.arange(WIDTH_PX) - WIDTH_PX / 2)[None, :] * ahead_m[:, None] / FOCAL_PX
    iy = np.floor((ahead_m[:, None] + odometer_m) / 0.02).astype(int) % texture.shape[0]
    ix = np.floor((right_m + 20.0) / 0.02).astype(int) % texture.shape[1]
    frame[HORIZON_PX + 1:] = texture[iy, ix]
    return frame


@pytest.fixture(scope="module")
def ramp_drive():
    """6 s: standing 1 s, then 0 -> 12 m/s at 3 m/s^2, then steady."""
    texture = _road_texture()
    sky = np.full((ROWS_PX, WIDTH_PX), 200, np.uint8)
    t_s = np.arange(int(6 * FPS)) / FPS
    speed = np.clip(3.0 * (t_s - 1.0), 0, 12.0)
    odometer = np.concatenate([[0.0], np.cumsum(speed[1:] / FPS)])
    return t_s, speed, [_frame(texture, d, sky) for d in odometer]


def test_the_ground_measure_reads_speed_over_focal_times_height(ramp_drive):
    """On the road ahead each row's flow over its depth below the horizon squared is
    speed / (focal * height): the signal is that, in 1 / (pixel s), not just a trend."""
    t_s, speed, frames = ramp_drive
    signal = MotionSignal(None, (HORIZON_PX, ROWS_PX))
    for t, frame in zip(t_s, frames, strict=True):
        signal.push(frame, t)
    assert signal.measures == ["whole frame", "turn", "ground"]
    got = signal.values("ground")[1:]
    mid = 0.5 * (speed[1:] + speed[:-1])
    want = mid / (FOCAL_PX * HEIGHT_M)
    moving = mid > 2.0
    assert np.all(np.abs(got[~moving & (mid == 0)]) < 0.05 * want.max())  # standing: ~0
    ratio = got[moving] / want[moving]
    assert np.median(ratio) == pytest.approx(1.0, abs=0.12)
    assert np.quantile(np.abs(ratio - np.median(ratio)), 0.9) < 0.15
    assert np.corrcoef(got, mid)[0, 1] > 0.98


def test_without_a_horizon_the_whole_frame_measure_still_grows_with_speed(ramp_drive):
    t_s, speed, frames = ramp_drive
    signal = MotionSignal()
    for t, frame in zip(t_s, frames, strict=True):
        signal.push(frame, t)
    assert signal.measures == ["whole frame", "turn"]
    assert np.corrcoef(signal.values()[1:], speed[1:])[0, 1] > 0.9


def test_a_horizon_with_no_road_below_it_falls_back_to_the_whole_frame(ramp_drive):
    t_s, _, frames = ramp_drive
    signal = MotionSignal(None, (ROWS_PX - 2, ROWS_PX))  # the hood right under the horizon
    for t, frame in zip(t_s[:3], frames[:3], strict=True):
        signal.push(frame, t)
    assert signal.measures == ["whole frame", "turn"] and np.isfinite(signal.values()[1:]).all()


def test_the_turn_measure_follows_the_heading_rate_with_its_sign():
    """Distant scenery (a panorama band above the horizon) over a straight textured road,
    the camera yawing right at 20 deg/s for 1 s, holding, then left at 10 deg/s: the scene
    shifts by focal * rate, so the turn measure is focal * rate / width frame widths a second,
    + to the right; standing still or driving straight it is ~0."""
    texture = _road_texture()
    rng = np.random.default_rng(7)
    import cv2

    panorama = cv2.resize(rng.normal(128, 40, (HORIZON_PX // 4, 4000 // 4)).astype(np.float32),
                          (4000, HORIZON_PX + 1), interpolation=cv2.INTER_LINEAR)
    panorama = np.clip(panorama, 0, 255).astype(np.uint8)
    t_s = np.arange(int(3 * FPS)) / FPS
    rate_deg_s = np.select([t_s < 1.0, t_s < 2.0], [20.0, 0.0], -10.0)
    yaw_rad = np.radians(np.concatenate([[0.0], np.cumsum(rate_deg_s[:-1] / FPS)]))
    signal = MotionSignal(None, (HORIZON_PX, ROWS_PX))
    for t, yaw, d in zip(t_s, yaw_rad, 5.0 * t_s, strict=True):
        frame = _frame(texture, d, np.zeros((ROWS_PX, WIDTH_PX), np.uint8))
        columns = (1000 + np.arange(WIDTH_PX) + FOCAL_PX * yaw).astype(np.float32)
        frame[:HORIZON_PX + 1] = cv2.remap(
            panorama, np.broadcast_to(columns, (HORIZON_PX + 1, WIDTH_PX)).copy(),
            np.broadcast_to(np.arange(HORIZON_PX + 1, dtype=np.float32)[:, None],
                            (HORIZON_PX + 1, WIDTH_PX)).copy(), cv2.INTER_LINEAR)
        signal.push(frame, t)
    got = signal.values("turn")[1:]
    want = FOCAL_PX * np.radians(rate_deg_s[:-1]) / WIDTH_PX
    settled = np.abs(np.diff(rate_deg_s)) == 0  # not the frame the rate changes on
    right, straight, left = (settled & (rate_deg_s[:-1] == r) for r in (20.0, 0.0, -10.0))
    assert np.median(got[right]) == pytest.approx(want[right][0], rel=0.15)
    assert np.median(got[left]) == pytest.approx(want[left][0], rel=0.15)
    assert np.all(np.abs(got[straight]) < 0.1 * want[right][0])
