"""Run tracking of one overlay field: OCR only on change, ghost frames go to the new second."""

import numpy as np
import pytest

from drivelake.ingest.overlay.track import FieldTracker, Tick, block_change, ghost_alpha

H, W = 20, 120


def _glyph(value: int) -> np.ndarray:
    """A crop whose 'text' is a bright block at a value-dependent place."""
    crop = np.full((H, W), 40, np.uint8)
    x = 10 + 12 * (value % 8)
    crop[4:16, x:x + 8] = 220
    return crop


def _reader(calls):
    def read(crop):
        calls.append(1)
        x = int(np.argmax(crop[10] > 128))
        value = (x - 10) // 12 if crop.max() > 128 else None
        return value, str(value), 1.0
    return read


def _feed(crops):
    calls = []
    tracker = FieldTracker(_reader(calls))
    for i, crop in enumerate(crops):
        tracker.push(i, crop)
    return tracker.finish(), calls


def test_runs_split_where_the_value_changes_and_recognition_runs_once_per_run():
    crops = [_glyph(0)] * 10 + [_glyph(1)] * 10 + [_glyph(2)] * 5
    runs, calls = _feed(crops)
    assert [(r.start, r.end, r.value) for r in runs] == [(0, 9, 0), (10, 19, 1), (20, 24, 2)]
    assert len(calls) == 3


@pytest.mark.parametrize(("new_share", "ghost_is_new"), [(0.6, True), (0.4, False), (0.1, False)])
def test_a_ghost_frame_goes_with_the_text_it_shows_more_of(new_share, ghost_is_new):
    old, new = _glyph(3).astype(float), _glyph(4).astype(float)
    ghost = ((1 - new_share) * old + new_share * new).astype(np.uint8)  # encoder pre-echo
    runs, _ = _feed([_glyph(3)] * 8 + [ghost] + [_glyph(4)] * 8)
    first_new = 8 if ghost_is_new else 9
    assert [(r.start, r.end, r.value) for r in runs] == [(0, first_new - 1, 3),
                                                         (first_new, 16, 4)]


def test_the_scene_moving_behind_outlined_text_is_no_ghost():
    rng = np.random.default_rng(1)
    crops = []
    for i in range(17):
        crop = _glyph(3 if i < 9 else 4)
        if i == 8:  # something passes behind the text just before it changes
            crop[:, 60:] = rng.integers(100, 255, (H, W - 60), dtype=np.uint8)
        crops.append(crop)
    runs, _ = _feed(crops)
    assert [(r.start, r.end, r.value) for r in runs] == [(0, 8, 3), (9, 16, 4)]


def test_compression_noise_does_not_trigger_recognition():
    rng = np.random.default_rng(0)
    crops = [np.clip(_glyph(5) + rng.normal(0, 1.0, (H, W)), 0, 255).astype(np.uint8)
             for _ in range(60)]
    runs, calls = _feed(crops)
    assert len(runs) == 1 and len(calls) <= 2


def test_an_unreadable_stretch_is_its_own_run():
    blank = np.full((H, W), 40, np.uint8)
    runs, _ = _feed([_glyph(1)] * 5 + [blank] * 5 + [_glyph(2)] * 5)
    assert [(r.start, r.end, r.value) for r in runs] == [(0, 4, 1), (5, 9, None), (10, 14, 2)]


def test_one_changed_digit_in_a_long_field_counts_as_change():
    a = np.full((H, 600), 40, np.uint8)
    b = a.copy()
    b[4:16, 300:308] = 220
    assert block_change(b, a) > 20 and float(np.abs(b.astype(int) - a).mean()) < 2


def test_ghost_alpha_measures_progress_from_old_to_new():
    old, new = _glyph(0), _glyph(1)
    mid = ((old.astype(float) + new) / 2).astype(np.uint8)
    assert ghost_alpha(old, old, new) == 0.0
    assert abs(ghost_alpha(new, old, new) - 1.0) < 1e-6
    assert 0.4 < ghost_alpha(mid, old, new) < 0.6


def test_only_steady_pixels_count_as_a_change():
    prev = np.full((H, W), 40, np.uint8)
    crop = prev.copy()
    crop[:, 60:] = 200  # the scene behind the text changed
    steady = np.full((H, W), 255, np.uint8)
    steady[:, 60:] = 0  # ... where pixels had not been steady
    assert block_change(crop, prev) > 100
    assert block_change(crop, prev, steady) == 0.0


def test_a_frame_that_drifted_toward_the_new_text_over_frames_is_no_ghost():
    """Text over the moving scene: the last frames of the old value drift toward the new one
    (a quarter, then 0.6 of the way) as the background changes; an encoder ghost jumps there
    from the clean old text in one frame. The drift stays with the value it was read as."""
    old, new = _glyph(3).astype(float), _glyph(4).astype(float)
    drift = [((1 - k) * old + k * new).astype(np.uint8) for k in (0.25, 0.6)]

    def read(crop):  # a recogniser that still sees the old stroke in both
        return (int(np.argmax(crop[10] > 100)) - 10) // 12, "", 1.0

    tracker = FieldTracker(read)
    for i, crop in enumerate([_glyph(3)] * 8 + drift + [_glyph(4)] * 8):
        tracker.push(i, crop)
    assert [(r.start, r.end, r.value) for r in tracker.finish()] == [(0, 9, 3), (10, 17, 4)]


def test_a_misread_frame_after_a_change_loses_no_frame():
    """The new value's first frame, then one frame misread (a speck over it), then the new
    value again: short runs are split between their neighbours and every frame keeps a run."""
    speck = _glyph(4)
    speck[0:4, 0:4] = 255

    def read(crop):
        if crop[0, 0] == 255:
            return 99, "", 1.0  # '117 MPH' for '17 MPH'
        return (int(np.argmax(crop[10] > 128)) - 10) // 12, "", 1.0

    tracker = FieldTracker(read, min_run_frames=3)
    for i, crop in enumerate([_glyph(3)] * 8 + [_glyph(4), speck] + [_glyph(4)] * 8):
        tracker.push(i, crop)
    runs = tracker.finish()
    assert [(r.start, r.end, r.value) for r in runs] == [(0, 7, 3), (8, 17, 4)]


def test_one_segment_changing_over_a_flickering_scene_counts_as_change():
    """Text drawn over a moving scene: the scene between the letters flickers in and out of
    the steady mask, and its noise is larger than one LED segment lighting up ('5' -> '6').
    Pixels unchanged over all the last frames are text only, so the segment is seen."""
    rng = np.random.default_rng(3)
    text = np.zeros((H, W), bool)
    text[4:16, 46:54] = True
    segment = np.zeros((H, W), bool)
    segment[12:16, 45] = True

    def frame(lit: bool) -> np.ndarray:  # each scene pixel 40, or 60 on 15% of frames
        crop = np.where(rng.random((H, W)) < 0.15, 60, 40).astype(np.uint8)
        crop[text] = 220
        crop[segment] = 220 if lit else 40
        return crop

    def read(crop):
        return bool(crop[12, 45] > 128), "", 1.0

    tracker = FieldTracker(read)
    for i in range(40):  # the noise level settles over the first frames
        tracker.push(i, frame(lit=i >= 30))
    assert [(r.start, r.end, r.value) for r in tracker.finish()] == [(0, 29, False),
                                                                     (30, 39, True)]


def _feed_ticking(values, frames_each=10):
    calls = []
    tracker = FieldTracker(_reader(calls), tick=Tick(frames_each, lambda v: v + 1))
    crops = [_glyph(v) for v in values for _ in range(frames_each)]
    for i, crop in enumerate(crops):
        tracker.push(i, crop)
    return [(r.start, r.end, r.value) for r in tracker.finish()], calls


def test_a_ticking_field_is_read_only_around_the_runs_it_can_tell():
    """Runs one tick long between runs read on both sides are told, two at most in a row;
    the last run has nothing read after it and is read."""
    runs, calls = _feed_ticking(range(8))
    assert runs == [(10 * v, 10 * v + 9, v) for v in range(8)]
    assert len(calls) == 4  # runs 0, 3, 6 and the last


def test_a_tick_the_field_skipped_is_read_not_told():
    """The shown value jumps two steps (frames dropped): the runs before the jump, told
    from the reading after it, disagree with it and are read."""
    values = [0, 1, 3, 4, 5, 6]
    runs, _ = _feed_ticking(values)
    assert runs == [(10 * i, 10 * i + 9, v) for i, v in enumerate(values)]


def test_a_split_within_a_tick_is_read_not_told():
    """Something passes behind the text one frame before it changes: the split it causes
    lands one tick after the run before, but the value still shows the old reading."""
    rng = np.random.default_rng(3)
    crops = [_glyph(v) for v in range(4) for _ in range(10)]
    crops[19] = crops[19].copy()
    crops[19][:, 100:] = rng.integers(100, 255, (H, W - 100), dtype=np.uint8)
    calls = []
    tracker = FieldTracker(_reader(calls), tick=Tick(10, lambda v: v + 1))
    for i, crop in enumerate(crops):
        tracker.push(i, crop)
    runs = [(r.start, r.end, r.value) for r in tracker.finish()]
    assert runs == [(0, 9, 0), (10, 19, 1), (20, 29, 2), (30, 39, 3)]
