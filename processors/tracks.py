"""Road users tracked across frames: one track per vehicle, person or cyclist seen in a drive,
and one per traffic-light head (`signal`).

Association in the manner of ByteTrack (Zhang et al., 2022), per group (vehicle = car, bus,
truck, motorcycle; person; cyclist = bicycle; signal = traffic light), frame by frame:
1. each open track's box is carried forward by its velocity (a smoothed per-frame change of
   its corners) to the frame at hand;
2. confident detections (score >= 0.5) are matched to those boxes by IoU with the assignment
   solver (scipy's `linear_sum_assignment` on 1 - IoU), a pair counting at IoU >= 0.2;
3. the weaker detections are matched the same way to the tracks still unmatched, so a car
   fading into glare keeps its track instead of starting a new one;
4. confident, then weak detections still left are matched to the tracks still unmatched by
   containment (the share of the smaller box inside the larger >= 0.5; our addition): a near
   car grows faster between two detection passes than its box's velocity foresees (a car
   parked at the kerb doubles its height in 0.4 s as it is passed), so its new box holds the
   old one but their IoU is under 0.2;
5. confident detections still left are matched to the tracks with no velocity yet (seen on
   one pass since they opened) by where a sideways mover would be (our addition): about the
   same height (within 1.5 times), in about the same rows (half the smaller box's height
   shared), at most 1.5 box widths to either side, the nearer the better. A car crossing the
   view at 10 m/s moves about its own width between two passes at 5 a second, so its second
   box does not overlap its first and each detection opened a track of one that was dropped;
6. a confident detection left over opens a track, and takes the weak detections that no track
   took on the passes just before it, back along its path (each overlapping the earliest box
   held so far by IoU >= 0.2 or half inside it, gaps up to 1 s; our addition, offline since the
   whole drive is at hand): a car seen weakly as it nears at night and confidently only as it
   passes is one track from its first sight, not two confident detections dropped as noise;
7. a track unseen for 1 s is closed.
Tracks seen on fewer than 0.3 s worth of detection passes (2 at 5 passes a second, 3 at 10)
are dropped as noise. Gaps from `every_n_frames` or a wiper are bridged by the prediction.

Signal heads are tracked so that the signage rule counts a light box only where it was
followed across passes (`sql/030_evidence.sql`, `on_signal_track`): a signal head stands still in
the world and is detected pass after pass, while the window grid of a near building front gives
light boxes that jump from window to window. On the simulator's `hard` seed 10707 such a facade
gave 11 detection frames of light boxes (33 frames, over the 20-frame rule) at an uncontrolled
junction; 1 of them lay on a track. Stop signs are not tracked: their rule follows the sign
itself (`int_stop_sign_track`).

No maintained tracker fits beside our dependencies (supervision dropped its ByteTrack;
`trackers` needs the non-headless OpenCV; norfair pins numpy 1.x), so the association is ours.

Per track: its first and last frame, class (the group's class with the largest summed score),
side of the road (where its median box centre lies: left or right of the middle fifth of the
frame, else ahead) and the side at its first and last detection. A track that went from left
to right or back crossed the ego's path; that is read in the image, so the `traffic_density`
view counts it only where the ego's own heading changed little meanwhile (when the ego turns,
parked cars sweep across the view too).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
from scipy.optimize import linear_sum_assignment

GROUPS: Final = {"car": "vehicle", "bus": "vehicle", "truck": "vehicle",
                 "motorcycle": "vehicle", "person": "person", "bicycle": "cyclist",
                 "traffic light": "signal"}
HIGH_SCORE: Final = 0.5
MIN_IOU: Final = 0.2
MAX_LOST_S: Final = 1.0
MIN_CONTAINMENT: Final = 0.5
MIN_TRACK_S: Final = 0.3  # of detection passes: a track needs at least 2 detections
VELOCITY_KEEP: Final = 0.6  # smoothing of the per-frame corner change
MIDDLE_SHARE: Final = 0.2  # the middle fifth of the frame is "ahead"
SIDEWAYS_WIDTHS: Final = 1.5  # how far a once-seen road user may move between two passes
SAME_HEIGHT: Final = 1.5  # ... keeping its height within this factor
SAME_ROWS: Final = 0.5  # ... and sharing this much of the smaller box's rows


def _intersection(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 2], b[None, :, 2])
    y1 = np.minimum(a[:, None, 3], b[None, :, 3])
    return np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)


def _area(boxes: np.ndarray) -> np.ndarray:
    return (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every box in a (n, 4) against every box in b (m, 4), (x0, y0, x1, y1)."""
    inter = _intersection(a, b)
    return inter / np.maximum(_area(a)[:, None] + _area(b)[None, :] - inter, 1e-9)


def containment_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The share of the smaller box inside the larger, for every box in a against every box in
    b ((n, 4) and (m, 4))."""
    return _intersection(a, b) / np.maximum(np.minimum(_area(a)[:, None], _area(b)[None, :]),
                                            1e-9)


def sideways_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """How well each box in b (m, 4) sits where the road user of each box in a (n, 4) would be
    had it moved sideways (see the module note, stage 5): 1 at the same place, falling to 0 at
    SIDEWAYS_WIDTHS of the wider box's width; 0 where the heights or rows differ."""
    wa, ha = a[:, 2] - a[:, 0], a[:, 3] - a[:, 1]
    wb, hb = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
    ratio = hb[None, :] / np.maximum(ha[:, None], 1e-9)
    shared = (np.clip(np.minimum(a[:, None, 3], b[None, :, 3])
                      - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
              / np.maximum(np.minimum(ha[:, None], hb[None, :]), 1e-9))
    dx = np.abs((a[:, None, 0] + a[:, None, 2]) - (b[None, :, 0] + b[None, :, 2])) / 2
    near = 1.0 - dx / (SIDEWAYS_WIDTHS * np.maximum(wa[:, None], wb[None, :]))
    alike = (ratio >= 1 / SAME_HEIGHT) & (ratio <= SAME_HEIGHT) & (shared >= SAME_ROWS)
    return np.where(alike, np.clip(near, 0.0, None), 0.0)


@dataclass
class Track:
    group: str
    box: np.ndarray  # last seen (x0, y0, x1, y1)
    last_frame: int
    rows: list[int] = field(default_factory=list)  # indices of the detection rows it holds
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(4))
    moving: bool = False  # a change of box seen since it opened, so `velocity` holds one

    def predicted(self, frame: int) -> np.ndarray:
        return self.box + self.velocity * (frame - self.last_frame)

    def take(self, frame: int, box: np.ndarray, row: int) -> None:
        """Add a detection; the velocity smooths the per-frame change of the corners, except
        that the first change is taken whole (there was no velocity to smooth, and a share of
        the change would foresee an oncoming car sweeping past at a third of its pace, and
        lose it on the next pass)."""
        step = (box - self.box) / max(frame - self.last_frame, 1)
        keep = VELOCITY_KEEP if self.moving else 0.0
        self.velocity = keep * self.velocity + (1 - keep) * step
        self.moving = True
        self.box, self.last_frame = box, frame
        self.rows.append(row)


def _match(tracks: list[Track], frame: int, boxes: np.ndarray, rows: list[int],
           similarity=iou_matrix, least: float = MIN_IOU) -> tuple[list[Track], list[int]]:
    """Rows (indices into `boxes`) matched to tracks by the assignment solver on `similarity`,
    a pair counting at >= `least`; each matched track takes its row. Returns the tracks and the
    rows left unmatched."""
    if not tracks or not rows:
        return tracks, rows
    predicted = np.stack([t.predicted(frame) for t in tracks])
    overlap = similarity(predicted, boxes[rows])
    ti, di = linear_sum_assignment(1.0 - overlap)
    pairs = [(int(t), int(d)) for t, d in zip(ti, di, strict=True) if overlap[t, d] >= least]
    for t, d in pairs:
        tracks[t].take(frame, boxes[rows[d]], rows[d])
    taken, used = {t for t, _d in pairs}, {d for _t, d in pairs}
    return ([t for k, t in enumerate(tracks) if k not in taken],
            [row for k, row in enumerate(rows) if k not in used])


def track(detections: list[dict[str, Any]], fps: float, step_frames: int = 1) -> list[list[int]]:
    """Group detection rows (`frame`, `class`, `score`, `x0_px` .. `y1_px`, in frame order,
    detected on every `step_frames`-th frame) into tracks: per track, the indices of its rows
    (see the module note)."""
    max_lost = max(1, round(MAX_LOST_S * fps))
    min_detections = max(2, round(MIN_TRACK_S * fps / step_frames))
    boxes = np.array([[d["x0_px"], d["y0_px"], d["x1_px"], d["y1_px"]] for d in detections],
                     dtype=float).reshape(-1, 4)
    by_frame: dict[int, list[int]] = defaultdict(list)
    for i, d in enumerate(detections):
        if d["class"] in GROUPS:
            by_frame[int(d["frame"])].append(i)
    open_tracks: list[Track] = []
    done: list[Track] = []
    spare: dict[str, list[tuple[int, int]]] = defaultdict(list)  # weak (frame, row) no track took
    for frame in sorted(by_frame):
        still = [t for t in open_tracks if frame - t.last_frame <= max_lost]
        done += [t for t in open_tracks if frame - t.last_frame > max_lost]
        open_tracks = still
        for group in {GROUPS[detections[i]["class"]] for i in by_frame[frame]}:
            here = [i for i in by_frame[frame] if GROUPS[detections[i]["class"]] == group]
            strong = [i for i in here if detections[i]["score"] >= HIGH_SCORE]
            weak = [i for i in here if detections[i]["score"] < HIGH_SCORE]
            rest = [t for t in open_tracks if t.group == group]
            rest, strong_left = _match(rest, frame, boxes, strong)
            rest, weak_left = _match(rest, frame, boxes, weak)
            rest, opening = _match(rest, frame, boxes, strong_left, containment_matrix,
                                   MIN_CONTAINMENT)
            rest, weak_left = _match(rest, frame, boxes, weak_left, containment_matrix,
                                     MIN_CONTAINMENT)
            _, opening = _match([t for t in rest if not t.moving], frame, boxes, opening,
                                sideways_matrix, 1e-9)
            spare[group] = [(f, r) for f, r in spare[group] if frame - f <= max_lost]
            for row in opening:
                new = Track(group, boxes[row], frame)
                new.rows = _reached_back(spare[group], boxes, row, frame, max_lost)
                open_tracks.append(new)
            spare[group] += [(frame, row) for row in weak_left]
    return [t.rows for t in done + open_tracks if len(t.rows) >= min_detections]


def _reached_back(spare: list[tuple[int, int]], boxes: np.ndarray, row: int, frame: int,
                  max_lost: int) -> list[int]:
    """A new track's rows: `row` and, before it, the spare weak detections ((frame, row),
    taken out of `spare`) that lead back to it, each overlapping the earliest box held so far
    (IoU >= MIN_IOU or MIN_CONTAINMENT inside) within `max_lost` frames before it; of several,
    the latest pass and there the best overlap."""
    rows, first, first_frame = [row], boxes[row][None], frame
    while True:
        near = [(f, r) for f, r in spare if first_frame - max_lost <= f < first_frame]
        if not near:
            return rows
        candidates = boxes[[r for _f, r in near]]
        overlap = iou_matrix(first, candidates)[0]
        fits = (overlap >= MIN_IOU) | (containment_matrix(first, candidates)[0] >= MIN_CONTAINMENT)
        if not fits.any():
            return rows
        k = max(np.flatnonzero(fits), key=lambda i: (near[i][0], overlap[i]))
        spare.remove(near[k])
        first_frame, taken = near[k]
        first = boxes[taken][None]
        rows.insert(0, taken)


def side_of(centre_x_share: float) -> str:
    if centre_x_share < 0.5 - MIDDLE_SHARE / 2:
        return "left"
    return "right" if centre_x_share > 0.5 + MIDDLE_SHARE / 2 else "ahead"


def track_rows(detections: list[dict[str, Any]], fps: float, width_px: int,
               step_frames: int = 1) -> tuple[list[dict[str, Any]], dict[int, int]]:
    """The `object_tracks` rows (without keys) and, per detection row index, its track_no."""
    out, track_of = [], {}
    tracks = sorted(track(detections, fps, step_frames),
                    key=lambda rows: (detections[rows[0]]["frame"], rows[0]))
    for no, rows in enumerate(tracks):
        dets = [detections[i] for i in rows]
        score_of: dict[str, float] = defaultdict(float)
        for d in dets:
            score_of[d["class"]] += float(d["score"])
        centres = np.array([(d["x0_px"] + d["x1_px"]) / 2 for d in dets]) / width_px
        sides = [side_of(c) for c in centres]
        out.append({"track_no": no, "kind": GROUPS[dets[0]["class"]],
                    "class": max(score_of, key=score_of.get),
                    "first_frame": int(dets[0]["frame"]), "last_frame": int(dets[-1]["frame"]),
                    "n_detections": len(dets),
                    "max_height_px": float(max(d["y1_px"] - d["y0_px"] for d in dets)),
                    "side": side_of(float(np.median(centres))),
                    "first_side": sides[0], "last_side": sides[-1]})
        track_of.update({i: no for i in rows})
    return out, track_of
