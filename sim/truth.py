"""Truth of each visit as an annotator applying the paper's section 4.5 criteria would mark it.

The simulator knows the geometry exactly, so the criteria are applied to it directly:
- stop sign: entry at the first frame the sign is out of the camera's view; exit 30 m on;
- traffic light: entry at the stop-line crossing or the first movement after a halt near
  the line, whichever is later; without a painted line, 15 m before the vehicle passes a
  single mid-intersection signal (it leaves the view), or when it passes the near array of
  several; exit 15 m after passing a single array, 2.5 m after passing the last of several;
- none: no objective entry going straight (the paper excludes these): no bounds.
All roads are straight for now, so every manoeuvre is `straight`.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from sim.scene import (STOP_SIGN_BEFORE_LINE_M, SceneCamera, signal_in_view,
                       stop_sign_in_view)
from sim.world import Intersection, Motion, crossing_frame, halt_intervals

STOP_EXIT_AFTER_M: Final = 30.0
SIGNAL_ENTRY_BEFORE_M: Final = 15.0
SIGNAL_EXIT_AFTER_M: Final = 15.0
SIGNAL_MULTI_EXIT_AFTER_M: Final = 2.5
HALT_NEAR_LINE_M: Final = 10.0


def _first_out_of_view(in_view: np.ndarray) -> int | None:
    """First frame not in view after one that was."""
    seen = np.flatnonzero(in_view[:-1] & ~in_view[1:])
    return int(seen[0]) + 1 if seen.size else None


def _frame_at_odometer(motion: Motion, odometer_m: float) -> int | None:
    k = int(np.searchsorted(motion.odometer_m, odometer_m))
    return k if 0 <= k < motion.n_frames else None


def release_frame(motion: Motion, x: Intersection) -> int | None:
    """First moving frame after a halt that ended within HALT_NEAR_LINE_M before the line."""
    for a, b in halt_intervals(motion):
        stop_at = motion.odometer_m[a]
        if x.stop_line_m - HALT_NEAR_LINE_M <= stop_at <= x.stop_line_m and b + 1 < motion.n_frames:
            return b + 1
    return None


def entry_exit(motion: Motion, x: Intersection, camera: SceneCamera) -> tuple[int | None, int | None]:
    """Truth (entry frame, exit frame) of one intersection; None where the criteria give none."""
    if x.control == "stop_sign":
        z = x.stop_line_m - STOP_SIGN_BEFORE_LINE_M - motion.odometer_m
        entry = _first_out_of_view(np.array([stop_sign_in_view(camera, v) for v in z]))
        if entry is None:
            return None, None
        return entry, _frame_at_odometer(motion, motion.odometer_m[entry] + STOP_EXIT_AFTER_M)
    if x.control == "traffic_light":
        arrays = x.arrays_m or (x.centre_m,)
        passed = [_first_out_of_view(np.array([signal_in_view(camera, v)
                                               for v in a - motion.odometer_m])) for a in arrays]
        if any(p is None for p in passed):
            return None, None
        several = len(arrays) > 1
        last_m = motion.odometer_m[passed[-1]]
        exit_frame = _frame_at_odometer(
            motion, last_m + (SIGNAL_MULTI_EXIT_AFTER_M if several else SIGNAL_EXIT_AFTER_M))
        if x.stop_line_contrast > 0:
            crossing = crossing_frame(motion, x.stop_line_m)
            entry = max(crossing, release_frame(motion, x) or crossing)
            return (entry if entry < motion.n_frames else None), exit_frame
        if several:
            return passed[0], exit_frame
        return _frame_at_odometer(motion, last_m - SIGNAL_ENTRY_BEFORE_M), exit_frame
    return None, None


def visit_rows(motion: Motion, camera: SceneCamera, keys: dict[str, str],
               ts_of_frame, last_mark_m: float) -> list[dict[str, object]]:
    """One truth row per intersection the drive reaches (centre before its end)."""
    rows = []
    for x in motion.intersections:
        if x.centre_m >= last_mark_m:
            continue
        entry, exit_frame = entry_exit(motion, x, camera)
        if entry is None or exit_frame is None:
            entry = exit_frame = None
        rows.append({**keys, "mark_id": x.mark_id, "signage": x.control, "maneuver": "straight",
                     "entry_frame": entry, "exit_frame": exit_frame,
                     "entry_ts_utc": ts_of_frame(entry) if entry is not None else None,
                     "exit_ts_utc": ts_of_frame(exit_frame) if exit_frame is not None else None,
                     "entry_dist_m": float(motion.odometer_m[entry]) if entry is not None else None,
                     "exit_dist_m": float(motion.odometer_m[exit_frame])
                     if exit_frame is not None else None,
                     "stop_line": x.stop_line_contrast > 0, "light_arrays": len(x.arrays_m)})
    return rows
