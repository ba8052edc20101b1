"""Follow one overlay field through a video, reading it only when its crop changes.

Frames are grouped into runs of unchanged crop (the mean absolute difference to the previous
frame, over the most-changed character-sized square and only on pixels that were steady the
frames before, stays below a noise-adaptive threshold: one changed digit in a long field still
counts, the scene moving behind the text does not); one settled frame per run is recognised and
neighbouring runs that read the same are merged. Where the reading changes, the boundary is
refined: a last frame of the old run that shows more of the new text than of the old, and
jumped toward it from the frame before, goes to the new run (video encoders often show the new
digits as a ghost over the old ones for a frame, and that frame belongs to the new second). A
frame that got there by drifting over several frames is the scene changing behind the text.

Memory is bounded: only a few crops per open run are kept, never the video.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from typing import Final

import cv2
import numpy as np

MIN_CHANGE_GRAY: Final = 3.0  # block-mean |diff| that always counts as a change
NOISE_FACTOR: Final = 4.0  # ... or this many times the recent median frame-to-frame diff
NOISE_WINDOW: Final = 31
SETTLE_FRAMES: Final = 2  # recognise the frame this far into a run (past any ghost)
PIPELINE_DEPTH: Final = 3  # closed runs whose recognition may still be running
GHOST_ALPHA: Final = 0.5  # a frame more than half way from the old text to the new is new
GHOST_JUMP: Final = 0.25  # ... if it moved at least this far toward it from the frame before
GHOST_CLEAN: Final = 0.15  # ... and that frame showed the old text (no further toward the new)
STEADY_GRAY: Final = 10  # a pixel within this of the frame before is unchanged
STEADY_HISTORY: Final = 4  # a pixel unchanged on at least STEADY_FRAMES of its last
STEADY_FRAMES: Final = 2  # STEADY_HISTORY frames is part of the overlay, not the scene
_LESS_NOISE_LUT: Final = np.maximum(np.arange(256) - STEADY_GRAY, 0).astype(np.uint8)
_HISTORY_BITS: Final = (1 << STEADY_HISTORY) - 1


def _history_lut(min_unchanged: int) -> np.ndarray:
    """History byte -> 255 where the pixel was unchanged on at least `min_unchanged` of its
    last STEADY_HISTORY frames."""
    return np.array([255 if bin(i & _HISTORY_BITS).count("1") >= min_unchanged else 0
                     for i in range(256)], np.uint8)


_STEADY_LUT: Final = _history_lut(STEADY_FRAMES)
# unchanged on every one of the last frames: text over a moving scene, without the scene
# between its letters that flickers in and out of the steady mask (whose noise can hide a
# one-segment change, '5' -> '6'); right after a ghost frame the new text is not yet settled,
# so both masks are tested
_SETTLED_LUT: Final = _history_lut(STEADY_HISTORY)
TAIL_FRAMES: Final = 3  # a run's last frames kept: two ghost candidates and the one before
CHANGED_PIXEL_GRAY: Final = 20  # pixels whose old/new difference exceeds this decide alpha

MIN_READ_SCORE: Final = 0.6  # a reading less sure than this is noise made into text: flagged
ReadFn = Callable[[np.ndarray], tuple[Hashable, str, float]]  # crop -> (value, text, score)
TICK_SLACK_FRAMES: Final = 1.5  # a run this close to one tick long is one tick of the field
MAX_PREDICTED: Final = 2  # runs in a row that may be predicted between two that are read


@dataclass
class Run:
    """A span of frames [start, end] whose field reads `value` (None: unreadable)."""

    start: int
    end: int
    value: Hashable = None
    text: str = ""
    score: float = 0.0
    sample: np.ndarray | None = field(default=None, repr=False)
    tail: list[tuple[int, np.ndarray]] = field(default_factory=list, repr=False)
    steady: np.ndarray | None = field(default=None, repr=False)  # overlay pixels at `sample`
    reading: Future | None = field(default=None, repr=False)  # None: predicted, not read

    @property
    def n_frames(self) -> int:
        return self.end - self.start + 1

    @property
    def unsure(self) -> bool:
        """Read as something, but less surely than MIN_READ_SCORE: flagged, never used."""
        return self.value is not None and self.score < MIN_READ_SCORE


def block_change(crop: np.ndarray, prev: np.ndarray, steady: np.ndarray | None = None,
                 diff: np.ndarray | None = None) -> float:
    """Largest mean |difference| over a character-sized square (side half the crop's height).

    With `steady` (uint8 0/255: pixels unchanged over the last frames: text, outline, band),
    only those count, less STEADY_GRAY of noise: the scene moving behind outlined text
    or through a translucent band is not a change of the field, a lit segment turning off is.
    `diff`: |crop - prev| where the caller has it already.
    """
    diff = cv2.absdiff(crop, prev) if diff is None else diff
    if steady is not None:
        diff = cv2.bitwise_and(cv2.LUT(diff, _LESS_NOISE_LUT), steady)
    side = max(2, min(crop.shape[0], crop.shape[1]) // 2)
    blurred = cv2.boxFilter(diff, cv2.CV_32F, (side, side), borderType=cv2.BORDER_CONSTANT)
    return float(cv2.minMaxLoc(blurred)[1])


def ghost_alpha(crop: np.ndarray, old: np.ndarray, new: np.ndarray,
                steady: np.ndarray | None = None) -> float:
    """How far `crop` has moved from `old` toward `new` (0 = old, 1 = new), on the pixels that
    change between them (and, given `steady`, belong to the overlay, not the scene)."""
    old_f, new_f = old.astype(np.float32), new.astype(np.float32)
    delta = new_f - old_f
    mask = np.abs(delta) > CHANGED_PIXEL_GRAY
    if steady is not None:
        mask &= steady
    if mask.sum() < 4:
        return 0.0
    d = delta[mask]
    return float(((crop.astype(np.float32)[mask] - old_f[mask]) * d).sum() / (d * d).sum())


class _ChangeTest:
    """Whether a frame changed the field: its block change (on the pixels of one history
    mask) exceeds MIN_CHANGE_GRAY and NOISE_FACTOR times the median change of recent frames
    that did not change it."""

    def __init__(self):
        self._diffs: deque[float] = deque(maxlen=NOISE_WINDOW)
        self._noise = 0.0  # median of self._diffs, refreshed every few frames

    def exceeds(self, diff: float) -> bool:
        return diff > max(MIN_CHANGE_GRAY, NOISE_FACTOR * self._noise)

    def record(self, diff: float, refresh: bool) -> None:
        """Note the diff of a frame that changed nothing (and refresh the noise level)."""
        self._diffs.append(diff)
        if refresh:
            self._noise = float(np.median(self._diffs))


class _Inline(Executor):
    """Runs each call at once: a tracker without a thread goes the same way as one with."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        done: Future = Future()
        done.set_result(fn(*args, **kwargs))
        return done


@dataclass(frozen=True)
class Tick:
    """A field that steps by a known amount at a known rate (a clock: one second a second):
    a run that lasts one tick between two runs that were read is told, not read, where the
    readings on both sides agree with it (see `FieldTracker._predicted`)."""

    frames: float  # frames per tick
    step: Callable[[Hashable], Hashable | None]  # value -> the value one tick later


class FieldTracker:
    """Feed crops of one field frame by frame; `finish()` returns the merged runs.

    With an `executor`, recognition of a closed run runs beside decoding; runs are merged in
    order once their reading is back, at most PIPELINE_DEPTH runs behind. With a `tick`, up to
    MAX_PREDICTED runs in a row are not recognised at all where their values follow from the
    runs read before and after them.
    """

    def __init__(self, read: ReadFn, executor: Executor | None = None,
                 min_run_frames: int = 1, tick: Tick | None = None):
        """`min_run_frames`: a reading shown on fewer frames is a misreading (on video of
        10 fps or more, an overlay value lasts about a second)."""
        self._read = read
        self._min_run_frames = min_run_frames
        self._executor = executor or _Inline()
        self._tick = tick
        self._last_start: int | None = None  # of the run closed last
        self._predicted_in_row = 0
        self._pending: deque[Run] = deque()
        self._runs: list[Run] = []
        self._open: Run | None = None
        self._prev: np.ndarray | None = None
        self._history: np.ndarray | None = None  # per pixel: bits of the last frames unchanged
        self._tests = (_ChangeTest(), _ChangeTest())  # on steady, on settled pixels
        self.n_recognised = 0

    def push(self, index: int, crop: np.ndarray) -> None:
        crop = np.array(crop, dtype=np.uint8, copy=True)
        if self._open is None or self._prev is None:
            self._open = Run(index, index, sample=crop, tail=[(index, crop)])
            self._prev = crop
            self._history = np.zeros(crop.shape, np.uint8)
            return
        raw = cv2.absdiff(crop, self._prev)
        steady = cv2.LUT(self._history, _STEADY_LUT)
        on_steady = block_change(crop, self._prev, steady, raw)
        # settled pixels are steady ones, so their change is no larger: measured only where
        # the steady change could be one (most frames of a field on a band change nothing)
        on_settled = (block_change(crop, self._prev, cv2.LUT(self._history, _SETTLED_LUT), raw)
                      if on_steady > MIN_CHANGE_GRAY else 0.0)
        diffs = (on_steady, on_settled)
        unchanged = (raw < STEADY_GRAY).view(np.uint8)
        self._history = ((self._history << 1) | unchanged) & _HISTORY_BITS
        self._prev = crop
        if any(test.exceeds(d) for test, d in zip(self._tests, diffs, strict=True)):
            self._close()
            self._open = Run(index, index, sample=crop, tail=[(index, crop)],
                             steady=steady > 0)
            return
        for test, d in zip(self._tests, diffs, strict=True):
            test.record(d, refresh=index % 8 == 0)
        run = self._open
        run.end = index
        if run.n_frames <= SETTLE_FRAMES + 1:
            run.sample, run.steady = crop, cv2.LUT(self._history, _STEADY_LUT) > 0
        run.tail = (run.tail + [(index, crop)])[-TAIL_FRAMES:]

    def finish(self) -> list[Run]:
        self._close()
        self._drain(keep=0)
        for run in self._runs:
            run.sample, run.tail, run.steady = None, [], None
        return self._runs

    def _one_tick_after(self, start: int, before_start: int | None) -> bool:
        return (self._tick is not None and before_start is not None
                and abs(start - before_start - self._tick.frames) <= TICK_SLACK_FRAMES)

    def _close(self) -> None:
        run, self._open = self._open, None
        if run is None:
            return
        predict = (self._predicted_in_row < MAX_PREDICTED
                   and self._one_tick_after(run.start, self._last_start))
        self._predicted_in_row = self._predicted_in_row + 1 if predict else 0
        self._last_start = run.start
        if not predict:
            self.n_recognised += 1
            run.reading = self._executor.submit(self._read, run.sample)
        self._pending.append(run)
        self._drain(keep=PIPELINE_DEPTH)

    def _drain(self, keep: int) -> None:
        while len(self._pending) > keep:
            run = self._pending.popleft()
            if run.reading is None:
                run.value, run.text, run.score = self._predicted(run)
            else:
                run.value, run.text, run.score = run.reading.result()
            self._settle(run)

    def _predicted(self, run: Run) -> tuple[Hashable, str, float]:
        """The value of a run closed one tick after the one before it: one tick on from the
        run settled last, where the next run that was read shows the same number of ticks
        on again and every run between began one tick after the one before. Otherwise (a
        split by the scene behind the text, a missed tick, the end of the video) it is read."""
        assert self._tick is not None
        last = self._runs[-1] if self._runs else None
        value = self._tick.step(last.value) if last and last.value is not None else None
        expected, before = value, run
        for after in self._pending:
            if expected is None or not self._one_tick_after(after.start, before.start):
                break
            expected = self._tick.step(expected)
            if after.reading is not None:  # the first run read after: it decides
                shown = after.reading.result()
                if shown[0] == expected:
                    return value, "", min(last.score, shown[2])
                break
            before = after
        self.n_recognised += 1
        return self._read(run.sample)

    def _settle(self, run: Run) -> None:
        """Merge a recognised run into the run list (or refine the boundary before it)."""
        runs = self._runs
        if runs and runs[-1].value == run.value:
            self._merge_into_last(run)
            return
        if (run.value is not None and len(runs) >= 2 and runs[-2].value is not None
                and (runs[-1].value is None or runs[-1].n_frames < self._min_run_frames)
                and runs[-1].n_frames <= 2):
            self._absorb_transient(run)
            if runs[-1].value == run.value:
                self._merge_into_last(run)
                return
        if runs and runs[-1].value is not None and run.value is not None:
            self._refine_boundary(runs[-1], run)
        runs.append(run)
        if len(runs) > 3:  # only the newest runs can still take part in a refinement
            runs[-4].sample, runs[-4].tail, runs[-4].steady = None, [], None

    def _merge_into_last(self, run: Run) -> None:
        last = self._runs[-1]
        last.end = run.end
        last.tail = (last.tail + run.tail)[-TAIL_FRAMES:]
        if run.n_frames > SETTLE_FRAMES:  # a settled sample nearer the next boundary
            last.sample, last.steady = run.sample, run.steady

    def _absorb_transient(self, run: Run) -> None:
        """Split a short unreadable or misread run (a mid-change frame, clutter behind the
        text for a frame) between its two neighbours."""
        transient = self._runs.pop()
        before = self._runs[-1]
        overlay = _overlay_pixels(before, run)
        to_new = []
        for index, crop in transient.tail:
            if ghost_alpha(crop, before.sample, run.sample, overlay) > GHOST_ALPHA:
                run.start = min(run.start, index)
                to_new.append((index, crop))
            else:
                before.end = index
                before.tail = (before.tail + [(index, crop)])[-TAIL_FRAMES:]
        run.tail = (to_new + run.tail)[-TAIL_FRAMES:]  # a later split may hand them on again
        if before.value == run.value:
            return
        self._refine_boundary(before, run)

    @staticmethod
    def _refine_boundary(before: Run, after: Run) -> None:
        """Move the last frames of `before` to `after` where each shows more of the new text
        than of the old (a ghost) and jumped there from the frame before it, measured where
        the text changes, on overlay pixels: the scene drifting behind outlined text or a
        translucent band is no ghost."""
        if before.sample is None or after.sample is None:
            return
        tail, overlay = before.tail, _overlay_pixels(before, after)
        alphas = [ghost_alpha(crop, before.sample, after.sample, overlay) for _, crop in tail]
        for i in range(len(tail) - 1, 0, -1):
            if tail[i][0] <= before.start or tail[i][0] != before.end:
                break
            if (alphas[i] <= GHOST_ALPHA or alphas[i] - alphas[i - 1] <= GHOST_JUMP
                    or alphas[i - 1] > GHOST_CLEAN):  # a drift over frames: the scene behind
                break
            before.end, after.start = tail[i][0] - 1, tail[i][0]


def _overlay_pixels(before: Run, after: Run) -> np.ndarray:
    """Where a ghost of the new text would show: the character-wide column window where the
    two runs' samples differ most, on pixels steady at both samples (the text and any band,
    not the scene moving behind them)."""
    old, new = before.sample, after.sample
    mask = np.ones(old.shape, bool)
    if before.steady is not None and after.steady is not None:
        mask = before.steady & after.steady
    column = np.where(mask, cv2.absdiff(new, old), 0).sum(axis=0).astype(np.float64)
    width = max(2, min(len(column), old.shape[0]))
    sums = np.convolve(column, np.ones(width), mode="valid")
    x0 = int(np.argmax(sums))
    window = np.zeros(old.shape, bool)
    window[:, x0:x0 + width] = True
    return mask & window


def score_per_frame(runs: list[Run], n_frames: int) -> np.ndarray:
    """The OCR score of the reading each frame shows; NaN where its run read nothing."""
    out = np.full(n_frames, np.nan)
    for run in runs:
        if run.value is not None:
            out[max(run.start, 0):min(run.end, n_frames - 1) + 1] = run.score
    return out


def value_per_frame(runs: list[Run], n_frames: int) -> list[Run | None]:
    """The run that covers each frame index 0..n_frames-1."""
    out: list[Run | None] = [None] * n_frames
    for run in runs:
        for i in range(max(run.start, 0), min(run.end, n_frames - 1) + 1):
            out[i] = run
    return out
