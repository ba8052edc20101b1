"""Waypoints from the positions a scene overlay shows, for drives without a GPS log."""

from __future__ import annotations

import datetime as dt

import numpy as np

from drivelake.ingest.drivelog import DriveLog, Waypoint
from drivelake.ingest.overlay.reader import OverlayRead

OVERLAY_SOURCE = "overlay"  # DriveLog.log_format and waypoints.source of such fixes


def overlay_waypoints(read: OverlayRead | None, utc_s: np.ndarray, video: str) -> DriveLog | None:
    """One waypoint per position shown (a run of frames reading the same position), timed by
    the run's first frame on the drive clock; None where the overlay shows no position."""
    if read is None or not read.position_runs:
        return None
    points: list[Waypoint] = []
    for run in read.position_runs:
        if run.value is None or run.start >= len(utc_s) or np.isnan(utc_s[run.start]):
            continue
        lat_deg, lon_deg = run.value
        points.append(Waypoint(len(points), dt.datetime.fromtimestamp(float(utc_s[run.start]),
                                                                      dt.UTC), lat_deg, lon_deg))
    return DriveLog(video, points, log_format=OVERLAY_SOURCE) if points else None
