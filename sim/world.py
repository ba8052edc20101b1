"""A simulated drive's world and motion: a straight road with controlled intersections.

Everything here is exact truth: the ego's odometer and speed per frame, where each stop line
lies, when it is crossed, when the ego halts, and where the GPS receiver really was.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field, replace
from typing import Final

import numpy as np

from sim.presets import PRESETS, Preset

M_PER_DEG_LAT: Final = 111_320.0
CRUISE_MPS: Final = (9.0, 14.0)
ACCEL_MPS2: Final = 1.5
DECEL_MPS2: Final = 2.0
HALT_S: Final = (1.5, 3.5)
INTERSECTION_SPACING_M: Final = (120.0, 220.0)
HALT_BEFORE_LINE_M: Final = 1.0  # the front bumper stops this far before the line
BUMPER_AHEAD_M: Final = 2.8  # the front bumper is this far ahead of the scene camera


@dataclass(frozen=True)
class Intersection:
    mark_id: str
    stop_line_m: float  # odometer position of the stop line
    centre_m: float  # odometer position of the intersection centre
    halts: bool
    stop_line_contrast: float  # 0 = no line, 1 = fresh white paint
    control: str = "none"  # stop_sign | traffic_light | none (assign_controls)
    arrays_m: tuple[float, ...] = ()  # odometer of each signal head (assign_light_arrays)

    @property
    def far_edge_m(self) -> float:
        """Where the intersection ends: as far past the centre as the line is before it."""
        return 2 * self.centre_m - self.stop_line_m


CONTROLS: Final = ("stop_sign", "traffic_light", "none")


ARRAY_PAST_LINE_M: Final = 2.0  # near- and far-side signal heads stand this far past an edge


def assign_light_arrays(rng: np.random.Generator,
                        intersections: list[Intersection]) -> list[Intersection]:
    """Signal heads of each traffic-light intersection: one over the centre, or (half of them)
    a near-side array just past the stop line and a far-side one past the far edge."""
    out = []
    for x in intersections:
        arrays: tuple[float, ...] = ()
        if x.control == "traffic_light":
            arrays = ((x.centre_m,) if rng.random() < 0.5 else
                      (x.stop_line_m + ARRAY_PAST_LINE_M, x.far_edge_m + ARRAY_PAST_LINE_M))
        out.append(replace(x, arrays_m=arrays))
    return out


def assign_controls(rng: np.random.Generator, intersections: list[Intersection]) -> list[Intersection]:
    """Signage by whether the ego halts there: a halt is at a stop sign or a red light, a
    pass-through at a green light or an uncontrolled crossing."""
    out = []
    for x in intersections:
        pick = ("stop_sign", "traffic_light") if x.halts else ("traffic_light", "none")
        out.append(replace(x, control=str(pick[int(rng.integers(0, 2))])))
    return out


@dataclass
class Motion:
    """Per-frame truth of one drive (odometer: the scene camera's position along the road)."""

    fps: float
    t_s: np.ndarray  # since the first frame
    odometer_m: np.ndarray
    speed_mps: np.ndarray
    yaw_deg: np.ndarray  # driver head yaw, positive to the driver's left (head_yaw_track)
    intersections: list[Intersection] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class Route:
    """Where the straight road lies on Earth."""

    lat0_deg: float
    lon0_deg: float
    heading_deg: float  # clockwise from north

    def lat_lon(self, odometer_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        heading = math.radians(self.heading_deg)
        north = np.asarray(odometer_m) * math.cos(heading)
        east = np.asarray(odometer_m) * math.sin(heading)
        lat = self.lat0_deg + north / M_PER_DEG_LAT
        lon = self.lon0_deg + east / (M_PER_DEG_LAT * math.cos(math.radians(self.lat0_deg)))
        return lat, lon


def plan_intersections(rng: np.random.Generator, length_m: float, prefix: str,
                       preset: Preset = PRESETS["default"]) -> list[Intersection]:
    out, pos = [], rng.uniform(*INTERSECTION_SPACING_M) * 0.6
    while pos < length_m:
        out.append(Intersection(f"{prefix}{len(out):02d}", pos, pos + rng.uniform(6.0, 10.0),
                                bool(rng.random() < preset.halt_share),
                                float(rng.choice(preset.line_contrasts, p=preset.line_weights))))
        pos += rng.uniform(*INTERSECTION_SPACING_M)
    return out


def _bump(t_s: np.ndarray, centre_s: float, sigma_s: float) -> np.ndarray:
    return np.exp(-0.5 * ((t_s - centre_s) / sigma_s) ** 2)


def head_yaw_track(rng: np.random.Generator, motion: Motion) -> np.ndarray:
    """Driver head yaw per frame (deg, + = driver's left): ahead, small glances, and scans.

    Around each stop-line crossing 1-3 scans in the 4 s before to 2 s after it; most go beyond
    20 deg, some past 90; some are compound (a second push out on the same side before the
    head comes back).
    """
    t = motion.t_s
    yaw = np.convolve(rng.normal(0.0, 1.5, t.size), np.ones(9) / 9, mode="same")
    for centre_s in rng.uniform(0, max(t[-1], 1.0), int(t[-1] / 6) + 1):
        yaw += rng.uniform(-12, 12) * _bump(t, centre_s, 0.3)  # glances inside the threshold
    for x in motion.intersections:
        crossing = int(np.searchsorted(motion.odometer_m + BUMPER_AHEAD_M, x.stop_line_m))
        if not 0 < crossing < t.size:
            continue
        side = 1 if rng.random() < 0.5 else -1
        for centre_s in np.sort(t[crossing] + rng.uniform(-4.0, 2.0, rng.integers(1, 4))):
            amplitude = rng.choice([rng.uniform(25, 60), rng.uniform(60, 95), rng.uniform(95, 130)],
                                   p=[0.6, 0.3, 0.1])
            sigma_s = rng.uniform(0.35, 0.7)
            yaw += side * amplitude * _bump(t, centre_s, sigma_s)
            if rng.random() < 0.3:  # compound: out again before returning inside 20 deg
                yaw += side * amplitude * 0.6 * _bump(t, centre_s + 2.2 * sigma_s, sigma_s * 0.7)
            side = -side
    return yaw


def simulate_motion(rng: np.random.Generator, duration_s: float, fps: float,
                    prefix: str, preset: Preset = PRESETS["default"]) -> Motion:
    """Integrate the ego's speed frame by frame, halting at the planned stop lines."""
    n = int(round(duration_s * fps))
    dt_s = 1.0 / fps
    cruise = rng.uniform(*CRUISE_MPS)
    intersections = plan_intersections(rng, cruise * duration_s * 1.2, prefix, preset)
    halts = [x for x in intersections if x.halts]
    odo, v = np.zeros(n), np.zeros(n)
    s, speed, hold_s, next_halt = 0.0, rng.uniform(0.0, cruise), 0.0, 0
    for k in range(n):
        odo[k], v[k] = s, speed
        if hold_s > 0:
            hold_s -= dt_s
            if hold_s <= 0:
                next_halt += 1
            continue
        target = cruise
        if next_halt < len(halts):
            to_stop = halts[next_halt].stop_line_m - HALT_BEFORE_LINE_M - BUMPER_AHEAD_M - s
            target = min(cruise, math.sqrt(2 * DECEL_MPS2 * max(to_stop, 0.0)))
            if to_stop <= 0.05 and speed < 0.3:
                speed, hold_s = 0.0, rng.uniform(*HALT_S)
                continue
        rate = ACCEL_MPS2 if target > speed else DECEL_MPS2 * 1.5
        speed = float(np.clip(target, speed - rate * dt_s, speed + rate * dt_s))
        s += speed * dt_s
    t = np.arange(n) * dt_s
    return Motion(fps, t, odo, v, np.zeros(n), intersections)


def gps_fixes(rng: np.random.Generator, motion: Motion, route: Route, start_utc: dt.datetime,
              interval_s: float = 2.0, noise_m: float = 2.5,
              outlier_share: float = 0.03) -> list[dict[str, object]]:
    """Waypoints every ~`interval_s` with jitter, metre-level noise and rare 15-30 m outliers."""
    fixes, t = [], rng.uniform(0.0, interval_s)
    end_s = motion.t_s[-1] if motion.n_frames else 0.0
    while t <= end_s:
        odo = float(np.interp(t, motion.t_s, motion.odometer_m))
        lat, lon = route.lat_lon(odo)
        err_m = rng.normal(0.0, noise_m, 2)
        if rng.random() < outlier_share:
            angle = rng.uniform(0, 2 * math.pi)
            err_m = rng.uniform(15.0, 30.0) * np.array([math.cos(angle), math.sin(angle)])
        lat += err_m[0] / M_PER_DEG_LAT
        lon += err_m[1] / (M_PER_DEG_LAT * math.cos(math.radians(route.lat0_deg)))
        fixes.append({"ts_utc": start_utc + dt.timedelta(seconds=t), "lat": float(lat),
                      "lon": float(lon), "true_odometer_m": odo})
        t += interval_s + rng.uniform(-0.3, 0.3)
    return fixes


def crossing_frame(motion: Motion, stop_line_m: float) -> int:
    """First frame at which the front bumper is at or past the stop line."""
    return int(np.searchsorted(motion.odometer_m + BUMPER_AHEAD_M, stop_line_m))


def halt_intervals(motion: Motion, still_mps: float = 0.05) -> list[tuple[int, int]]:
    """(first, last) frames of each interval the ego stands still."""
    still = np.concatenate([[False], motion.speed_mps <= still_mps, [False]])
    edges = np.flatnonzero(np.diff(still.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]
