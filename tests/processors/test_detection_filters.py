"""Cleaning detections: one box per vehicle, clipped, none on the ego; the hood from the frames."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.processors.detection_filters import EgoMask, clean, looks_like_ego, same_vehicle
from drivelake.processors.detectors import Detection
from drivelake.processors.hood import HoodRows
from drivelake.processors.objects import off_the_hood

W, H = 1280, 720


def test_a_car_and_a_truck_on_one_vehicle_are_one_vehicle_with_the_better_label():
    car = Detection("car", 0.8, 800, 400, 950, 500)
    truck = Detection("truck", 0.5, 805, 395, 955, 505)
    assert clean([truck, car], W, H) == [car]


def test_a_box_nested_in_another_of_comparable_size_is_a_double():
    outer = Detection("car", 0.6, 816, 419, 944, 493)  # the Udacity clip's black car, frame 20
    inner = Detection("car", 0.4, 819, 414, 903, 467)  # IoU 0.47, 75 % of it inside
    assert same_vehicle(outer, inner)
    assert clean([outer, inner], W, H) == [outer]


def test_a_far_car_seen_past_a_near_one_stays():
    near = Detection("car", 0.9, 700, 350, 1000, 560)
    far = Detection("car", 0.4, 820, 380, 850, 400)  # inside the near box, 1 % of its size
    assert clean([near, far], W, H) == [near, far]


def test_a_person_beside_a_car_is_not_suppressed_by_it():
    car = Detection("car", 0.9, 700, 350, 1000, 560)
    person = Detection("person", 0.5, 710, 360, 990, 550)
    assert clean([car, person], W, H) == [car, person]


def test_boxes_are_clipped_to_the_frame_and_slivers_dropped():
    off = Detection("car", 0.7, -9, 1020 - 500, 437, 1519 - 500)
    sliver = Detection("person", 0.6, 1279.5, 300, 1300, 400)
    [kept] = clean([off, sliver], W, H)
    assert (kept.x0_px, kept.y0_px, kept.x1_px, kept.y1_px) == (0, 520, 437, 720)


def test_a_frame_sized_box_is_no_road_user():
    assert clean([Detection("car", 0.4, 20, 10, 1270, 700)], W, H) == []


def test_the_hood_shaped_vehicle_box_is_the_ego_but_a_close_car_is_not():
    hood = Detection("car", 0.5, 300, 600, 1200, 718)  # wide, at the bottom, top low
    close_car = Detection("car", 0.9, 300, 250, 1000, 720)  # rises above the horizon
    assert looks_like_ego(hood, W, H) and not looks_like_ego(close_car, W, H)
    assert clean([hood, close_car], W, H) == [close_car]


def test_the_ego_mask_drops_boxes_mostly_on_the_hood_or_an_overlay_band():
    mask = EgoMask(hood_row_px=640, boxes_px=((0, 560, 400, 600),))
    on_hood = Detection("car", 0.5, 500, 600, 600, 700)  # 60 of 100 rows below the hood line
    above = Detection("car", 0.5, 700, 560, 800, 660)  # 20 of 100
    on_band = Detection("stop sign", 0.5, 100, 500, 140, 580)  # only 25 % on the band
    in_band = Detection("stop sign", 0.5, 100, 565, 140, 595)
    assert mask.share(on_hood) == pytest.approx(0.6)
    assert clean([on_hood, above, on_band, in_band], W, H, mask) == [above, on_band]


def _drive(hood_row: int, n: int = 20, moving: bool = True) -> list[np.ndarray]:
    """Frames whose rows above `hood_row` are fresh texture each frame (the road sliding
    past) and whose rows below stay put but for noise and a slow drift (the hood)."""
    rng = np.random.default_rng(3)
    still = rng.integers(40, 90, (H - hood_row, W)).astype(np.float32)
    scene = rng.integers(0, 255, (hood_row, W)).astype(np.float32)
    frames = []
    for k in range(n):
        if moving:
            scene = rng.integers(0, 255, (hood_row, W)).astype(np.float32)
        hood = still + k * 0.3 + rng.normal(0, 1.0, still.shape)
        frames.append(np.clip(np.vstack([scene, hood]), 0, 255).astype(np.uint8))
    return frames


def test_the_hood_row_is_where_the_still_bottom_band_begins():
    rows = HoodRows(fps=1.0)
    for i, gray in enumerate(_drive(600)):
        rows.add(i, gray)
    assert rows.hood_row_px() == pytest.approx(600, abs=H / 90 + 1)  # one sample row


def test_no_hood_from_a_parked_car_or_too_few_frames():
    parked, short = HoodRows(fps=1.0), HoodRows(fps=1.0)
    for i, gray in enumerate(_drive(600, moving=False)):
        parked.add(i, gray)
    for i, gray in enumerate(_drive(600, n=5)):
        short.add(i, gray)
    assert parked.hood_row_px() is None and short.hood_row_px() is None


def test_a_view_without_a_hood_gives_none():
    rows = HoodRows(fps=1.0)
    for i, gray in enumerate(_drive(H - 2)):
        rows.add(i, gray)
    assert rows.hood_row_px() is None


def test_rows_on_the_estimated_hood_are_dropped_and_renumbered():
    def row(frame, n, y0, y1):
        return {"frame": frame, "det_no": n, "class": "car", "score": 0.5, "x0_px": 10.0,
                "y0_px": y0, "x1_px": 50.0, "y1_px": y1}
    rows = [row(0, 0, 650, 700), row(0, 1, 300, 350), row(1, 0, 300, 350)]
    kept = off_the_hood(rows, 640)
    assert [(r["frame"], r["det_no"], r["y0_px"]) for r in kept] == [(0, 0, 300), (1, 0, 300)]
