"""Truth of each visit, from the simulated geometry: two sets of bounds per visit.

`physical_*`: entry where the front bumper crosses the painted stop line, or where no line is
painted, the near curb line of the crossing road; exit where the rear bumper leaves the
junction: past the far curb line of the crossing road going straight, past the end of the
turn's arc at the exit lane when turning.

`criteria_*` (also written as `entry_frame`/`exit_frame`, the columns an annotator fills): the
paper's section 4.5 criteria applied to the exact geometry, for comparability with its Table 1;
the distances it names are stated here with their section, on the true odometer:
- stop sign: entry at the frame the sign leaves the camera's view as the ego passes; exit at the
  turn's end, or 30 m on going straight;
- traffic light: entry at the stop-line crossing or the first movement after the ego's halt
  for this light (behind the line, or behind a car waiting there), whichever is later;
  without a painted line, 15 m before the vehicle passes a single mid-intersection signal (it
  leaves the view), or when it passes the near array of several; exit at the turn's end,
  else 15 m after passing a single array, 2.5 m after passing the last of several;
- none: the turn's start and end; going straight there is no objective entry (the paper
  excludes these): no bounds.
A turn starts and ends where the route's arc does; road bends between intersections are
listed beside the turns so that a detector's false turns on them can be counted.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from drivelake.sim.layout import signal_xys, stop_sign_xy
from drivelake.sim.network import ROAD_HALF_WIDTH_M
from drivelake.sim.scene import (
    SIGNAL_SHAPE,
    STOP_SIGN_SHAPE,
    VIEW_RANGE_M,
    SceneCamera,
    signal_in_view,
    stop_sign_in_view,
)
from drivelake.sim.world import (
    BUMPER_AHEAD_M,
    REAR_BEHIND_M,
    Intersection,
    Motion,
    closest_odometer_m,
    crossing_frame,
    frame_at_odometer,
    halt_at,
)

# the distances the paper's section 4.5 names for its entry and exit criteria
STOP_EXIT_AFTER_M: Final = 30.0  # stop sign, no turn: exit 30 m after entry
SIGNAL_ENTRY_BEFORE_M: Final = 15.0  # one array, no line: entry 15 m before passing it
SIGNAL_EXIT_AFTER_M: Final = 15.0  # one array, no turn: exit 15 m after passing it
SIGNAL_MULTI_EXIT_AFTER_M: Final = 2.5  # several arrays, no turn: 2.5 m after the last


PASS_WINDOW_M: Final = (100.0, 60.0)  # before and after the closest approach


def passed_frame(motion: Motion, x: Intersection, in_view: np.ndarray) -> int | None:
    """The frame an object leaves the view for good as the ego passes the intersection: the
    last in-view -> out-of-view change within 100 m before to 60 m after the closest approach
    (objects of a coming intersection can sweep through the view during an earlier turn)."""
    closest_m = closest_odometer_m(motion, x)
    if closest_m is None:
        return None
    near = ((motion.odometer_m >= closest_m - PASS_WINDOW_M[0])
            & (motion.odometer_m <= closest_m + PASS_WINDOW_M[1]))
    leaves = np.flatnonzero(in_view[:-1] & ~in_view[1:] & near[1:])
    return int(leaves[-1]) + 1 if leaves.size else None


def release_frame(motion: Motion, x: Intersection) -> int | None:
    """First moving frame after the ego's halt for this intersection (at its line, or behind
    the car waiting there): the world knows why it halted, no distance rule needed."""
    halt = halt_at(motion, x)
    return halt[1] + 1 if halt is not None and halt[1] + 1 < motion.n_frames else None


def turn_frames(motion: Motion, x: Intersection) -> tuple[int | None, int | None]:
    """(start, end) frames of the intersection's turn; (None, None) going straight."""
    if x.turn_start_m is None or x.turn_end_m is None:
        return None, None
    return frame_at_odometer(motion, x.turn_start_m), frame_at_odometer(motion, x.turn_end_m)


def _signal_entry(motion: Motion, x: Intersection, passed: list[int]) -> int | None:
    if x.stop_line_contrast > 0:
        crossing = crossing_frame(motion, x.stop_line_m)
        entry = max(crossing, release_frame(motion, x) or crossing)
        return entry if entry < motion.n_frames else None
    if len(passed) > 1:
        return passed[0]
    return frame_at_odometer(motion, motion.odometer_m[passed[0]] - SIGNAL_ENTRY_BEFORE_M)


def entry_exit(motion: Motion, x: Intersection,
               camera: SceneCamera) -> tuple[int | None, int | None]:
    """Truth (entry frame, exit frame) of one intersection; None where the criteria give none."""
    pose = motion.pose()
    turn_start, turn_end = turn_frames(motion, x)
    turning = x.turn_start_m is not None
    if x.control == "stop_sign":
        entry = passed_frame(motion, x, stop_sign_in_view(camera, pose, x))
        if entry is None:
            return None, None
        if turning:
            return entry, turn_end
        return entry, frame_at_odometer(motion, motion.odometer_m[entry] + STOP_EXIT_AFTER_M)
    if x.control == "traffic_light":
        passed = [passed_frame(motion, x, signal_in_view(camera, pose, xy)) for xy in signal_xys(x)]
        if any(p is None for p in passed):
            return None, None
        entry = _signal_entry(motion, x, passed)  # type: ignore[arg-type]
        if turning:
            return entry, turn_end
        after_m = SIGNAL_MULTI_EXIT_AFTER_M if len(passed) > 1 else SIGNAL_EXIT_AFTER_M
        return entry, frame_at_odometer(motion, motion.odometer_m[passed[-1]] + after_m)
    if turning:
        return turn_start, turn_end
    return None, None


def physical_bounds(motion: Motion, x: Intersection) -> tuple[int | None, int | None]:
    """(entry, exit) frames by the vehicle's body: the front bumper over the painted stop line,
    else over the near curb line of the crossing road; the rear bumper past its far curb line
    going straight, or past the end of the turn's arc at the exit lane; None outside the drive."""
    if closest_odometer_m(motion, x) is None:
        return None, None
    if x.stop_line_contrast > 0:
        entry: int | None = crossing_frame(motion, x.stop_line_m)
    else:
        px, py, h = motion.pose()
        station_m, _ = x.approach.local(px + BUMPER_AHEAD_M * np.cos(h),
                                        py + BUMPER_AHEAD_M * np.sin(h))
        over = np.flatnonzero(station_m >= x.centre_m - ROAD_HALF_WIDTH_M)
        entry = int(over[0]) if over.size else None
    if x.turn_end_m is not None:
        exit_frame = frame_at_odometer(motion, x.turn_end_m + REAR_BEHIND_M)
    else:
        exit_frame = frame_at_odometer(motion, x.centre_m + ROAD_HALF_WIDTH_M + REAR_BEHIND_M)
    if entry is None or entry >= motion.n_frames or exit_frame is None:
        return None, None
    return entry, exit_frame


def visit_rows(motion: Motion, camera: SceneCamera, keys: dict[str, str],
               ts_of_frame, lighting: str = "day") -> list[dict[str, object]]:
    """One truth row per intersection the drive reaches (passes its closest point)."""
    rows = []
    for x in motion.intersections:
        if closest_odometer_m(motion, x) is None:
            continue
        entry, exit_frame = entry_exit(motion, x, camera)
        if entry is None or exit_frame is None:
            entry = exit_frame = None
        turn_start, turn_end = turn_frames(motion, x)
        physical_entry, physical_exit = physical_bounds(motion, x)
        rows.append({**keys, "mark_id": x.mark_id, "kind": x.kind, "lighting": lighting,
                     "signage": x.control,
                     "maneuver": x.maneuver, "entry_frame": entry, "exit_frame": exit_frame,
                     "criteria_entry_frame": entry, "criteria_exit_frame": exit_frame,
                     "physical_entry_frame": physical_entry, "physical_exit_frame": physical_exit,
                     "entry_ts_utc": ts_of_frame(entry) if entry is not None else None,
                     "exit_ts_utc": ts_of_frame(exit_frame) if exit_frame is not None else None,
                     "entry_dist_m": float(motion.odometer_m[entry]) if entry is not None else None,
                     "exit_dist_m": float(motion.odometer_m[exit_frame])
                     if exit_frame is not None else None,
                     "stop_line": x.stop_line_contrast > 0, "light_arrays": len(x.arrays_m),
                     "turn_start_frame": turn_start, "turn_end_frame": turn_end,
                     "crosswalk": x.crosswalk, "lane_arrow": x.lane_arrow,
                     "road_text": x.road_text})
    return rows


def turn_rows(motion: Motion, keys: dict[str, str]) -> list[dict[str, object]]:
    """Every turn and road bend the drive enters: the intersection turns (a piecemeal turn is
    one, from its first arc's start to its second's end) and the arcs outside them."""
    rows = []
    spans = []
    for x in motion.intersections:
        start, end = turn_frames(motion, x)
        if x.turn_start_m is None or x.turn_end_m is None:
            continue
        spans.append((x.turn_start_m, x.turn_end_m))
        if start is not None:
            rows.append({**keys, "kind": "turn", "mark_id": x.mark_id,
                         "direction": "left" if x.turn_deg > 0 else "right",
                         "start_frame": start, "end_frame": end, "heading_change_deg": x.turn_deg,
                         "radius_m": x.turn_radius_m})
    for piece in motion.path.pieces:
        inside = any(a - 1e-6 <= piece.s0_m <= b + 1e-6 for a, b in spans)
        start = frame_at_odometer(motion, piece.s0_m)
        if piece.curvature_per_m == 0.0 or inside or start is None:
            continue
        turn_deg = float(np.degrees(piece.heading1_rad - piece.heading0_rad))
        rows.append({**keys, "kind": "bend", "mark_id": None,
                     "direction": "left" if turn_deg > 0 else "right", "start_frame": start,
                     "end_frame": frame_at_odometer(motion, piece.s1_m),
                     "heading_change_deg": turn_deg,
                     "radius_m": float(1.0 / abs(piece.curvature_per_m))})
    return sorted(rows, key=lambda r: r["start_frame"])


SCAN_THRESHOLD_DEG: Final = 20.0
SCAN_MIN_FRAMES: Final = 5
SCAN_NEAR_CROSSING_S: Final = 6.0


def scan_rows(motion: Motion, keys: dict[str, str]) -> list[dict[str, object]]:
    """The true head scans: |yaw| beyond 20 deg on >= 5 consecutive cabin frames on one side,
    each with its peak and the intersection whose stop line the ego crosses nearest to it
    (within 6 s), as an annotator watching the driver would list them."""
    yaw = motion.yaw_deg
    side = np.where(yaw > SCAN_THRESHOLD_DEG, 1, np.where(yaw < -SCAN_THRESHOLD_DEG, -1, 0))
    edges = np.flatnonzero(np.diff(np.concatenate([[0], side, [0]])) != 0)
    crossings = [(crossing_frame(motion, x.stop_line_m), x.mark_id) for x in motion.intersections]
    rows = []
    for start, stop in zip(edges[:-1], edges[1:], strict=True):
        if side[start] == 0 or stop - start < SCAN_MIN_FRAMES:
            continue
        peak = int(start + np.argmax(np.abs(yaw[start:stop])))
        near = min(crossings, key=lambda c: abs(c[0] - peak), default=None)
        close = near is not None and abs(near[0] - peak) <= SCAN_NEAR_CROSSING_S * motion.fps
        mark = near[1] if close else None
        rows.append({**keys, "mark_id": mark, "direction": "left" if side[start] > 0 else "right",
                     "start_frame": int(start), "peak_frame": peak, "end_frame": int(stop - 1),
                     "peak_yaw_deg": float(yaw[peak])})
    return rows


def signage_box_rows(motion: Motion, camera: SceneCamera, keys: dict[str, str],
                     red_until: dict[str, int] | None = None) -> list[dict]:
    """Each frame's stop-sign faces and signal heads as drawn, clipped to the frame: what an
    object detector should find (signs are drawn last, so nothing hides them). A signal head's
    `light_state` is red before `red_until[mark_id]` (the frame after the ego's halt there),
    else green; NULL for a stop sign."""
    pose = motion.pose()
    rows = []
    for x in motion.intersections:
        if x.control == "stop_sign":
            objects = [("stop sign", stop_sign_xy(x), STOP_SIGN_SHAPE)]
        elif x.control == "traffic_light":
            objects = [("traffic light", xy, SIGNAL_SHAPE) for xy in signal_xys(x)]
        else:
            continue
        drawn = np.hypot(pose[0] - x.node_xy[0], pose[1] - x.node_xy[1]) < VIEW_RANGE_M
        for cls, xy, shape in objects:
            box = camera.upright_box(pose, xy, *shape[:3])
            x0, y0, x1, y1, _ = box
            until = (red_until or {}).get(x.mark_id, 0)
            for k in np.flatnonzero(camera.shows(box, shape[3]) & drawn):
                state = None if cls == "stop sign" else ("red" if k < until else "green")
                rows.append({**keys, "mark_id": x.mark_id, "frame": int(k), "class": cls,
                             "light_state": state,
                             "x0_px": float(max(x0[k], 0.0)), "y0_px": float(max(y0[k], 0.0)),
                             "x1_px": float(min(x1[k], camera.width_px)),
                             "y1_px": float(min(y1[k], camera.height_px))})
    return rows
