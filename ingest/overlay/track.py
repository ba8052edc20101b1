"""Follow one overlay field through a video, reading it only when its crop changes.

Frames are grouped into runs of unchanged crop (the mean absolute difference to the previous
frame, over the most-changed character-sized square and only on pixels that were steady the
frames before, stays below a noise-adaptive threshold: one changed digit in a long field still
counts, the scene moving behind the text does not); one settled frame per run is recognised and
neighbouring runs that read the same are merged. Where the reading changes, the boundary is
refined to the first frame whose crop has moved noticeably from the old text toward the new
one: video encoders often show the new digits as a faint ghost over the old ones for a frame,
and that frame already belongs to the new second.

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
GHOST_ALPHA: Final = 0.25  # share of the old->new change that moves a frame to the new run
STEADY_GRAY: Final = 10  # a pixel within this of the frame before is unchanged
STEADY_HISTORY: Final = 4  # a pixel unchanged on at least STEADY_FRAMES of its last
STEADY_FRAMES: Final = 2  # STEADY_HISTORY frames is part of the overlay, not the scene
_POPCOUNT: Final = np.array([bin(i).count("1") for i in range(1 << STEADY_HISTORY)], np.uint8)
TAIL_FRAMES: Final = 3  # a run's last frames kept: two ghost candidates and the one before
CHANGED_PIXEL_GRAY: Final = 20  # pixels whose old/new difference exceeds this decide alpha

ReadFn = Callable[[np.ndarray], tuple[Hashable, str, float]]  # crop -> (value, text, score)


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
    reading: Future | None = field(default=None, repr=False)

    @property
    def n_frames(self) -> int:
        return self.end - self.start + 1


def block_change(crop: np.ndarray, prev: np.ndarray, steady: np.ndarray | None = None) -> float:
    """Largest mean |difference| over a character-sized square (side half the crop's height).

    With `steady` (pixels unchanged over the last frames: text, outline, band), only those
    count, less STEADY_GRAY of noise: the scene moving behind outlined text or through a
    translucent band is not a change of the field, a lit segment turning off is.
    """
    diff = cv2.absdiff(crop, prev)
    if steady is not None:
        diff = np.where(steady, cv2.subtract(diff, STEADY_GRAY), 0).astype(np.uint8)
    side = max(2, min(crop.shape[0], crop.shape[1]) // 2)
    blurred = cv2.boxFilter(diff.astype(np.float32), -1, (side, side), normalize=True,
                            borderType=cv2.BORDER_CONSTANT)
    return float(blurred.max())


def ghost_alpha(crop: np.ndarray, old: np.ndarray, new: np.ndarray) -> float:
    """How far `crop` has moved from `old` toward `new` (0 = old, 1 = new), on changed pixels."""
    old_f, new_f = old.astype(np.float32), new.astype(np.float32)
    delta = new_f - old_f
    mask = np.abs(delta) > CHANGED_PIXEL_GRAY
    if mask.sum() < 4:
        return 0.0
    d = delta[mask]
    return float(((crop.astype(np.float32)[mask] - old_f[mask]) * d).sum() / (d * d).sum())


class FieldTracker:
    """Feed crops of one field frame by frame; `finish()` returns the merged runs.

    With an `executor`, recognition of a closed run runs beside decoding; runs are merged in
    order once their reading is back, at most PIPELINE_DEPTH runs behind.
    """

    def __init__(self, read: ReadFn, executor: Executor | None = None):
        self._read = read
        self._executor = executor
        self._pending: deque[Run] = deque()
        self._runs: list[Run] = []
        self._open: Run | None = None
        self._prev: np.ndarray | None = None
        self._history: np.ndarray | None = None  # per pixel: bits of the last frames unchanged
        self._diffs: deque[float] = deque(maxlen=NOISE_WINDOW)
        self._noise = 0.0  # median of recent unchanged-frame diffs, refreshed every few frames
        self.n_recognised = 0

    def push(self, index: int, crop: np.ndarray) -> None:
        crop = np.array(crop, dtype=np.uint8, copy=True)
        if self._open is None or self._prev is None:
            self._open = Run(index, index, sample=crop, tail=[(index, crop)])
            self._prev = crop
            self._history = np.zeros(crop.shape, np.uint8)
            return
        diff = block_change(crop, self._prev, _POPCOUNT[self._history] >= STEADY_FRAMES)
        unchanged = cv2.absdiff(crop, self._prev) < STEADY_GRAY
        self._history = ((self._history << 1) | unchanged) & ((1 << STEADY_HISTORY) - 1)
        self._prev = crop
        if index % 8 == 0 and self._diffs:
            self._noise = float(np.median(self._diffs))
        if diff > max(MIN_CHANGE_GRAY, NOISE_FACTOR * self._noise):
            self._close()
            self._open = Run(index, index, sample=crop, tail=[(index, crop)])
            return
        self._diffs.append(diff)
        run = self._open
        run.end = index
        if run.n_frames <= SETTLE_FRAMES + 1:
            run.sample = crop
        run.tail = (run.tail + [(index, crop)])[-TAIL_FRAMES:]

    def finish(self) -> list[Run]:
        self._close()
        self._drain(keep=0)
        for run in self._runs:
            run.sample, run.tail = None, []
        return self._runs

    def _close(self) -> None:
        run, self._open = self._open, None
        if run is None:
            return
        self.n_recognised += 1
        if self._executor is None:
            run.value, run.text, run.score = self._read(run.sample)
            self._settle(run)
            return
        run.reading = self._executor.submit(self._read, run.sample)
        self._pending.append(run)
        self._drain(keep=PIPELINE_DEPTH)

    def _drain(self, keep: int) -> None:
        while len(self._pending) > keep:
            run = self._pending.popleft()
            run.value, run.text, run.score = run.reading.result()
            run.reading = None
            self._settle(run)

    def _settle(self, run: Run) -> None:
        """Merge a recognised run into the run list (or refine the boundary before it)."""
        runs = self._runs
        if runs and runs[-1].value == run.value:
            self._merge_into_last(run)
            return
        if (run.value is not None and len(runs) >= 2 and runs[-1].value is None
                and runs[-1].n_frames <= 2 and runs[-2].value is not None):
            self._absorb_transient(run)
            if runs[-1].value == run.value:
                self._merge_into_last(run)
                return
        if runs and runs[-1].value is not None and run.value is not None:
            self._refine_boundary(runs[-1], run)
        runs.append(run)
        if len(runs) > 3:  # only the newest runs can still take part in a refinement
            runs[-4].sample, runs[-4].tail = None, []

    def _merge_into_last(self, run: Run) -> None:
        last = self._runs[-1]
        last.end = run.end
        last.tail = (last.tail + run.tail)[-TAIL_FRAMES:]
        if run.n_frames > SETTLE_FRAMES:  # a settled sample nearer the next boundary
            last.sample = run.sample

    def _absorb_transient(self, run: Run) -> None:
        """Split a short unreadable run (a mid-change frame) between its two neighbours."""
        transient = self._runs.pop()
        before = self._runs[-1]
        for index, crop in transient.tail:
            if ghost_alpha(crop, before.sample, run.sample) > GHOST_ALPHA:
                run.start = min(run.start, index)
            else:
                before.end = index
                before.tail = (before.tail + [(index, crop)])[-TAIL_FRAMES:]
        if before.value == run.value:
            return
        self._refine_boundary(before, run)

    @staticmethod
    def _refine_boundary(before: Run, after: Run) -> None:
        """Move the last frames of `before` to `after` where each is a ghost of the new text:
        it jumps toward the new text from the frame before it. A steady drift (a scene seen
        through a translucent band or around outlined text) is no ghost."""
        if before.sample is None or after.sample is None:
            return
        tail = before.tail
        for i in range(len(tail) - 1, 0, -1):
            index, crop = tail[i]
            if index <= before.start or index != before.end:
                break
            jump = (ghost_alpha(crop, before.sample, after.sample)
                    - ghost_alpha(tail[i - 1][1], before.sample, after.sample))
            if jump <= GHOST_ALPHA:
                break
            before.end, after.start = index - 1, index


def value_per_frame(runs: list[Run], n_frames: int) -> list[Run | None]:
    """The run that covers each frame index 0..n_frames-1."""
    out: list[Run | None] = [None] * n_frames
    for run in runs:
        for i in range(max(run.start, 0), min(run.end, n_frames - 1) + 1):
            out[i] = run
    return out
