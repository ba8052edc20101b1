"""A simulated drive's world and motion: a route through controlled intersections.

Everything here is exact truth: the ego's odometer, pose and speed per frame, where each stop
line lies, when it is crossed, when the ego halts and turns, and where the GPS receiver
really was. The road network itself is planned in `sim.network`.
"""

from __future__ import annotations

import datetime as dt
import functools
import math
from dataclasses import dataclass, field, replace
from typing import Final

import numpy as np
from pyproj import CRS, Transformer

from drivelake.sim.network import EGO_LATERAL_M, ROAD_HALF_WIDTH_M, Junction, plan_network
from drivelake.sim.path import Path, Piece
from drivelake.sim.presets import PRESETS, Preset

CRUISE_MPS: Final = (9.0, 14.0)
ACCEL_MPS2: Final = 1.5
DECEL_MPS2: Final = 2.0
HALT_S: Final = (1.5, 3.5)
LATERAL_ACCEL_MPS2: Final = 2.0  # the ego slows to sqrt(this * radius) in a turn
HALT_BEFORE_LINE_M: Final = 1.0  # the front bumper stops this far before the line
BUMPER_AHEAD_M: Final = 2.8  # the front bumper is this far ahead of the scene camera
REAR_BEHIND_M: Final = 1.7  # and the rear bumper this far behind it (a 4.5 m car)
STRAIGHT_NORTH: Final = Piece(0.0, 1.0, 0.0, 0.0, math.pi / 2)  # the default ego line
STRAIGHT_ROUTE: Final = Path((replace(STRAIGHT_NORTH, length_m=1e6),))


@dataclass(frozen=True)
class Intersection:
    mark_id: str
    stop_line_m: float  # odometer position of the stop line
    centre_m: float  # odometer position of the intersection centre
    halts: bool
    stop_line_contrast: float  # 0 = no line, 1 = fresh white paint
    control: str = "none"  # stop_sign | traffic_light | none (assign_controls)
    arrays_m: tuple[float, ...] = ()  # approach station of each signal head (assign_light_arrays)
    kind: str = "4way"  # 4way | T | Y
    maneuver: str = "straight"  # left | right | straight
    approach: Piece = STRAIGHT_NORTH  # the approach lane's line; stations along it are odometers
    arms_rad: tuple[float, ...] = ()  # world headings of the streets leaving the node
    turn_start_m: float | None = None  # odometer where the turn's arc begins
    turn_end_m: float | None = None
    turn_deg: float = 0.0  # heading change through the intersection, + = left
    turn_radius_m: float | None = None
    pause_m: tuple[float, float] | None = None  # piecemeal turns: the creep between the halves
    line_wear: float = 0.0  # share of the stop line worn away, in patches
    lead_gap_m: float = 0.0  # > 0: the ego halts this much further back, behind a lead car
    crosswalk: bool = False  # zebra bars between the stop line and the cross street
    lane_arrow: bool = False  # a straight-ahead arrow painted before the stop line
    road_text: bool = False  # "STOP" painted in the lane before the line
    map_control: str = "none"  # what the study's map says (assign_map_controls): may be wrong

    @property
    def far_edge_m(self) -> float:
        """Where the intersection ends on the approach line: as far past the centre as the line
        is before it."""
        return 2 * self.centre_m - self.stop_line_m

    def approach_point(self, station_m: float, right_m: float = 0.0) -> tuple[float, float]:
        """World (x, y) on the approach line at `station_m`, `right_m` right of the ego lane."""
        x, y, h = self.approach.pose(np.array(station_m))
        return float(x + right_m * math.sin(h)), float(y - right_m * math.cos(h))

    @property
    def node_xy(self) -> tuple[float, float]:
        """Where the street centre lines meet: the intersection's true centre."""
        return self.approach_point(self.centre_m, -EGO_LATERAL_M)


def intersection_of(mark_id: str, junction: Junction, halts: bool, contrast: float) -> Intersection:
    return Intersection(mark_id, junction.stop_line_m, junction.node_station_m, halts, contrast,
                        kind=junction.kind, maneuver=junction.maneuver, approach=junction.approach,
                        arms_rad=junction.arms_rad, turn_start_m=junction.turn_start_m,
                        turn_end_m=junction.turn_end_m, turn_deg=junction.turn_deg,
                        turn_radius_m=junction.turn_radius_m, pause_m=junction.pause_m)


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


HALT_STOP_SIGN_SHARE: Final = 0.32  # of halts: at a stop sign, else at a red light
PASS_LIGHT_SHARE: Final = 0.56  # of pass-throughs: on green, else uncontrolled
# with half the intersections halted: 16% stop signs, 62% lights, 22% none (the paper's mix)


def assign_controls(rng: np.random.Generator,
                    intersections: list[Intersection]) -> list[Intersection]:
    """Signage by whether the ego halts there: a halt is at a stop sign or a red light, a
    pass-through at a green light or an uncontrolled crossing."""
    out = []
    for x in intersections:
        if x.halts:
            control = "stop_sign" if rng.random() < HALT_STOP_SIGN_SHARE else "traffic_light"
        else:
            control = "traffic_light" if rng.random() < PASS_LIGHT_SHARE else "none"
        out.append(replace(x, control=control))
    return out


def assign_map_controls(rng: np.random.Generator, intersections: list[Intersection],
                        wrong_share: float) -> list[Intersection]:
    """What the study's map says about each control: the truth, except at `wrong_share` of the
    intersections one of the other two (a light mapped as a stop sign, a stop sign not mapped,
    signals mapped at an uncontrolled crossing), as the paper found of OpenStreetMap."""
    out = []
    for x in intersections:
        mapped = x.control
        if rng.random() < wrong_share:
            mapped = str(rng.choice([c for c in CONTROLS if c != x.control]))
        out.append(replace(x, map_control=mapped))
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
    path: Path = STRAIGHT_ROUTE

    def pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-frame (x, y, heading) of the scene camera."""
        return self.path.pose(self.odometer_m)

    @property
    def n_frames(self) -> int:
        return len(self.t_s)


@functools.cache
def _local_to_lon_lat(lat0_deg: float, lon0_deg: float) -> Transformer:
    """Metres east/north of the origin to lon/lat: an azimuthal equidistant projection there."""
    local = CRS.from_proj4(f"+proj=aeqd +lat_0={lat0_deg} +lon_0={lon0_deg} +ellps=WGS84 "
                           "+units=m")
    return Transformer.from_crs(local, CRS.from_epsg(4326), always_xy=True)


@dataclass(frozen=True)
class Route:
    """Where the drive's local frame lies on Earth: its origin and the compass bearing of the
    starting heading (the frame's +y)."""

    lat0_deg: float
    lon0_deg: float
    heading_deg: float  # clockwise from north

    def lat_lon(self, x_m: np.ndarray | float,
                y_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) of local points (x right of the start heading, y along it), turned to
        east/north by the bearing and projected with pyproj (exact on the ellipsoid)."""
        bearing = math.radians(self.heading_deg)
        x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
        east = x * math.cos(bearing) + y * math.sin(bearing)
        north = -x * math.sin(bearing) + y * math.cos(bearing)
        lon, lat = _local_to_lon_lat(self.lat0_deg, self.lon0_deg).transform(east, north)
        return np.asarray(lat), np.asarray(lon)


def plan_intersections(rng: np.random.Generator, length_m: float, prefix: str,
                       preset: Preset = PRESETS["default"]) -> tuple[Path, list[Intersection]]:
    """The route and its intersections: where the ego halts and how fresh each stop line is."""
    path, junctions = plan_network(rng, length_m, preset)
    out = []
    for k, j in enumerate(junctions):
        x = intersection_of(f"{prefix}{k:02d}", j, bool(rng.random() < preset.halt_share),
                            float(rng.choice(preset.line_contrasts, p=preset.line_weights)))
        room_m = x.centre_m - ROAD_HALF_WIDTH_M - x.stop_line_m  # between line and cross street
        worn = rng.uniform(0.2, 0.5) if rng.random() < preset.worn_share else 0.0
        arrow = bool(rng.random() < preset.arrow_share)
        out.append(replace(x, crosswalk=bool(room_m > 3.9
                                             and rng.random() < preset.crosswalk_share),
                           lane_arrow=arrow, line_wear=worn,
                           road_text=bool(not arrow and rng.random() < preset.text_share)))
    return path, out


def _bump(t_s: np.ndarray, centre_s: float, sigma_s: float) -> np.ndarray:
    return np.exp(-0.5 * ((t_s - centre_s) / sigma_s) ** 2)


@dataclass(frozen=True)
class ScanHabit:
    """How a driver scans at intersections: how many scans per crossing (inclusive range), how
    far (weights of 25-60, 60-95 and 95-130 deg), and how often the first goes left. Groups of
    a simulated study differ in it (sim.cohort.GROUP_HABITS)."""

    scans_per_crossing: tuple[int, int] = (1, 3)
    amplitude_weights: tuple[float, float, float] = (0.6, 0.3, 0.1)
    left_first_share: float = 0.5


def head_yaw_track(rng: np.random.Generator, motion: Motion,
                   habit: ScanHabit = ScanHabit()) -> np.ndarray:
    """Driver head yaw per frame (deg, + = driver's left): ahead, small glances, and scans.

    Around each stop-line crossing `habit.scans_per_crossing` scans (1-3 by default) in the 4 s
    before to 2 s after it, alternating sides; most go beyond 20 deg, some past 90; some are
    compound (a second push out on the same side before the head comes back).
    """
    t = motion.t_s
    yaw = np.convolve(rng.normal(0.0, 1.5, t.size), np.ones(9) / 9, mode="same")
    for centre_s in rng.uniform(0, max(t[-1], 1.0), int(t[-1] / 6) + 1):
        yaw += rng.uniform(-12, 12) * _bump(t, centre_s, 0.3)  # glances inside the threshold
    for x in motion.intersections:
        crossing = int(np.searchsorted(motion.odometer_m + BUMPER_AHEAD_M, x.stop_line_m))
        if not 0 < crossing < t.size:
            continue
        side = 1 if rng.random() < habit.left_first_share else -1
        lo, hi = habit.scans_per_crossing
        for centre_s in np.sort(t[crossing] + rng.uniform(-4.0, 2.0, rng.integers(lo, hi + 1))):
            amplitude = rng.choice([rng.uniform(25, 60), rng.uniform(60, 95), rng.uniform(95, 130)],
                                   p=list(habit.amplitude_weights))
            sigma_s = rng.uniform(0.35, 0.7)
            yaw += side * amplitude * _bump(t, centre_s, sigma_s)
            if rng.random() < 0.3:  # compound: out again before returning inside 20 deg
                yaw += side * amplitude * 0.6 * _bump(t, centre_s + 2.2 * sigma_s, sigma_s * 0.7)
            side = -side
    return yaw


CREEP_MPS: Final = 1.2  # through the pause of a piecemeal turn


def speed_zones(x: Intersection) -> list[tuple[float, float, float]]:
    """(start, end, speed) stretches where the ego must go slowly: the turn, and the creep of a
    piecemeal one."""
    if x.turn_start_m is None or x.turn_end_m is None or not x.turn_radius_m:
        return []
    zones = [(x.turn_start_m, x.turn_end_m, math.sqrt(LATERAL_ACCEL_MPS2 * x.turn_radius_m))]
    if x.pause_m:
        zones.append((x.pause_m[0], x.pause_m[1], CREEP_MPS))
    return zones


def _zone_limit(zones: list[tuple[float, float, float]], s_m: float) -> float:
    """Highest speed from which the ego can still slow to each coming zone's speed."""
    limit = math.inf
    for start_m, end_m, speed in zones:
        if s_m <= end_m:
            to_zone = max(start_m - s_m, 0.0)
            limit = min(limit, math.sqrt(speed ** 2 + 2 * DECEL_MPS2 * to_zone))
    return limit


@dataclass(frozen=True)
class DrivePlan:
    """A drive before it is driven: the ego's cruising speed, its route and intersections."""

    cruise_mps: float
    start_speed_mps: float
    path: Path
    intersections: list[Intersection]


def plan_drive(rng: np.random.Generator, duration_s: float, prefix: str,
               preset: Preset = PRESETS["default"]) -> DrivePlan:
    cruise = rng.uniform(*CRUISE_MPS)
    path, intersections = plan_intersections(rng, cruise * duration_s * 1.2, prefix, preset)
    return DrivePlan(cruise, rng.uniform(0.0, cruise), path, intersections)


def halt_target_m(x: Intersection) -> float:
    """Camera odometer where the ego stands at a halt: the bumper 1 m before the line, or
    behind the lead vehicle waiting there."""
    return x.stop_line_m - HALT_BEFORE_LINE_M - BUMPER_AHEAD_M - x.lead_gap_m


def drive_route(rng: np.random.Generator, plan: DrivePlan, duration_s: float, fps: float) -> Motion:
    """Integrate the ego's speed frame by frame along the planned route, halting at the
    planned stop lines (or behind a lead vehicle) and slowing for turns."""
    n = int(round(duration_s * fps))
    dt_s = 1.0 / fps
    halts = [x for x in plan.intersections if x.halts]
    zones = [z for x in plan.intersections for z in speed_zones(x)]
    odo, v = np.zeros(n), np.zeros(n)
    s, speed, hold_s, next_halt = 0.0, plan.start_speed_mps, 0.0, 0
    for k in range(n):
        odo[k], v[k] = s, speed
        if hold_s > 0:
            hold_s -= dt_s
            if hold_s <= 0:
                next_halt += 1
            continue
        target = min(plan.cruise_mps, _zone_limit(zones, s))
        if next_halt < len(halts):
            to_stop = halt_target_m(halts[next_halt]) - s
            target = min(target, math.sqrt(2 * DECEL_MPS2 * max(to_stop, 0.0)))
            if to_stop <= 0.05 and speed < 0.3:
                speed, hold_s = 0.0, rng.uniform(*HALT_S)
                continue
        rate = ACCEL_MPS2 if target > speed else DECEL_MPS2 * 1.5
        speed = float(np.clip(target, speed - rate * dt_s, speed + rate * dt_s))
        s += speed * dt_s
    t = np.arange(n) * dt_s
    return Motion(fps, t, odo, v, np.zeros(n), plan.intersections, plan.path)


def head_pitch_track(rng: np.random.Generator, t_s: np.ndarray) -> np.ndarray:
    """Driver head pitch per frame (deg, + = up): small nods, and glances down at the
    instruments (12-20 deg for about half a second) every 5-12 s."""
    pitch = np.convolve(rng.normal(0.0, 1.0, t_s.size), np.ones(9) / 9, mode="same")
    t = rng.uniform(2.0, 8.0)
    while t < (t_s[-1] if t_s.size else 0.0):
        pitch -= rng.uniform(12.0, 20.0) * _bump(t_s, t, rng.uniform(0.2, 0.35))
        t += rng.uniform(5.0, 12.0)
    return pitch


def simulate_motion(rng: np.random.Generator, duration_s: float, fps: float,
                    prefix: str, preset: Preset = PRESETS["default"]) -> Motion:
    """Plan a drive and drive it (no lead vehicles)."""
    return drive_route(rng, plan_drive(rng, duration_s, prefix, preset), duration_s, fps)


LEAD_GAP_M: Final = (6.5, 9.0)  # a lead car (4.4 m) and the space left to it


def assign_leads(rng: np.random.Generator, intersections: list[Intersection],
                 share: float) -> list[Intersection]:
    """At `share` of the red lights the ego halts behind a car already waiting at the line."""
    return [replace(x, lead_gap_m=float(rng.uniform(*LEAD_GAP_M)))
            if x.halts and x.control == "traffic_light" and rng.random() < share else x
            for x in intersections]


def gps_fixes(rng: np.random.Generator, motion: Motion, route: Route, start_utc: dt.datetime,
              interval_s: float = 2.0, noise_m: float = 2.5,
              outlier_share: float = 0.03) -> list[dict[str, object]]:
    """Waypoints every ~`interval_s` with jitter, metre-level noise and rare 15-30 m outliers."""
    fixes, t = [], rng.uniform(0.0, interval_s)
    end_s = motion.t_s[-1] if motion.n_frames else 0.0
    while t <= end_s:
        odo = float(np.interp(t, motion.t_s, motion.odometer_m))
        x_m, y_m, _ = motion.path.pose(odo)
        err_m = rng.normal(0.0, noise_m, 2)  # isotropic: the same in any local axes
        if rng.random() < outlier_share:
            angle = rng.uniform(0, 2 * math.pi)
            err_m = rng.uniform(15.0, 30.0) * np.array([math.cos(angle), math.sin(angle)])
        lat, lon = route.lat_lon(float(x_m[0]) + err_m[1], float(y_m[0]) + err_m[0])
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


PASS_WITHIN_M: Final = 20.0


def closest_odometer_m(motion: Motion, x: Intersection) -> float | None:
    """Odometer of the drive's closest approach to the node; None unless the drive passes it:
    it comes within PASS_WITHIN_M and is moving away again by the end."""
    px, py, _ = motion.pose()
    d = np.hypot(px - x.node_xy[0], py - x.node_xy[1])
    k = int(np.argmin(d))
    passed = k > 0 and d[k] < PASS_WITHIN_M and d[-1] > d[k] + 2.0
    return float(motion.odometer_m[k]) if passed else None


def frame_at_odometer(motion: Motion, odometer_m: float) -> int | None:
    """First frame at or past `odometer_m`; None past the end of the drive."""
    k = int(np.searchsorted(motion.odometer_m, odometer_m))
    return k if 0 <= k < motion.n_frames else None


def halt_at(motion: Motion, x: Intersection) -> tuple[int, int] | None:
    """(first, last) frames of the ego's planned halt at this intersection, if it made it."""
    target = halt_target_m(x)
    for a, b in halt_intervals(motion):
        if abs(motion.odometer_m[a] - target) < 1.0:
            return a, b
    return None
