"""Write one simulated drive in the ingest input layout, and its truth rows.

    OUT/<participant>/profile.toml
    OUT/<participant>/<drive>/scene.mp4 | scene_000.mp4 ...   (segments when asked)
    OUT/<participant>/<drive>/cabin.mp4 | cabin_000.mp4 ...
    OUT/<participant>/<drive>/drive_log.csv
"""

from __future__ import annotations

import csv
import datetime as dt
import zoneinfo
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from drivelake.media.encode import H264Writer
from drivelake.sim import overlay
from drivelake.sim.cabin import (
    MOUNTS,
    CabinRenderer,
    Driver,
    cabin_light_of,
    head_crop_box,
    quantised_deg,
)
from drivelake.sim.lighting import lighting_for
from drivelake.sim.optics import windscreen_for
from drivelake.sim.presets import PRESETS, Preset
from drivelake.sim.scene import SceneRenderer
from drivelake.sim.traffic import plan_traffic
from drivelake.sim.truth import scan_rows, signage_box_rows, turn_rows, visit_rows
from drivelake.sim.vehicle import Vehicle, draw_vehicle, user_calibration
from drivelake.sim.world import (
    DrivePlan,
    Motion,
    Route,
    ScanHabit,
    assign_controls,
    assign_leads,
    assign_light_arrays,
    assign_map_controls,
    closest_odometer_m,
    crossing_frame,
    drive_route,
    gps_fixes,
    halt_at,
    halt_intervals,
    head_pitch_track,
    head_yaw_track,
    plan_drive,
)


@dataclass(frozen=True)
class DriveSpec:
    participant_id: str
    folder: str
    start_local: dt.datetime  # wall time of frame 0 (naive, in `time_zone`)
    time_zone: str
    duration_s: float
    fps: float
    scene_size: tuple[int, int]
    style: overlay.OverlayStyle
    route: Route
    seed: int
    segment_s: float | None = None
    preset: Preset = PRESETS["default"]
    # the `easy` preset's one fixed camera unless the cohort draws the participant's own
    vehicle: Vehicle = field(
        default_factory=lambda: draw_vehicle(np.random.default_rng(0), PRESETS["easy"]))
    scan_habit: ScanHabit = ScanHabit()
    driver: Driver = Driver()

    @property
    def cabin_size(self) -> tuple[int, int]:
        w, h = self.scene_size
        return (int(w * 2 / 3) // 2 * 2, int(h * 2 / 3) // 2 * 2)

    @property
    def start_utc(self) -> dt.datetime:
        return self.start_local.replace(tzinfo=zoneinfo.ZoneInfo(self.time_zone)).astimezone(dt.UTC)

    @property
    def drive_id(self) -> str:
        return f"{self.participant_id}_{self.start_utc.strftime('%Y%m%dT%H%M%S')}"


class _SegmentedWriter:
    """Start a new segment file every `segment_frames` frames (None: one file)."""

    def __init__(self, folder: Path, stem: str, spec: DriveSpec, size: tuple[int, int]):
        self.folder, self.stem, self.spec, self.size = folder, stem, spec, size
        self.segment_frames = int(round(spec.segment_s * spec.fps)) if spec.segment_s else None
        self._writer: H264Writer | None = None
        self._count = 0

    def write(self, bgr: np.ndarray) -> None:
        if self._writer is None or (self.segment_frames and self._count % self.segment_frames == 0):
            if self._writer is not None:
                self._writer.close()
            name = (f"{self.stem}_{self._count // self.segment_frames:03d}.mp4"
                    if self.segment_frames else f"{self.stem}.mp4")
            self._writer = H264Writer(self.folder / name, self.spec.fps, *self.size,
                                      crf=self.spec.vehicle.crf)
        self._writer.write(bgr)
        self._count += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()


def _overlay_ticks(motion: Motion, spec: DriveSpec) -> np.ndarray:
    """Time each frame's overlay values were sampled: the start of its overlay second, less
    the camera's lag."""
    frac = spec.start_local.microsecond / 1e6
    tick_of_frame = np.floor(frac + motion.t_s)  # overlay second index of each frame
    return np.clip(tick_of_frame - frac - spec.vehicle.speed_lag_s, 0.0, None)


def shown_speeds(motion: Motion, spec: DriveSpec) -> np.ndarray:
    """Speed the overlay shows per frame (m/s): sampled lagged at each overlay tick, held a
    second; NaN (dashes) before a GPS-fed camera's first fix."""
    sample_t = _overlay_ticks(motion, spec)
    true_at_tick = np.interp(sample_t, motion.t_s, motion.speed_mps)
    shown = np.array([spec.style.shown_speed(v) for v in true_at_tick])
    shown[motion.t_s < spec.style.first_fix_s] = np.nan
    return shown


def shown_positions(motion: Motion, spec: DriveSpec) -> np.ndarray | None:
    """(lat, lon) the overlay shows per frame, rounded as shown; None if it shows none."""
    if not spec.style.position:
        return None
    x_m, y_m, _ = motion.path.pose(np.interp(_overlay_ticks(motion, spec), motion.t_s,
                                             motion.odometer_m))
    lat, lon = spec.route.lat_lon(x_m, y_m)
    return np.round(np.column_stack([lat, lon]), 5)


def planned_drive(spec: DriveSpec) -> tuple[DrivePlan, np.random.Generator]:
    """The drive's route and intersections with their controls (true and as mapped), and the
    drive's generator as the plan leaves it: the same for the renderer and the map export."""
    rng = np.random.default_rng(spec.seed)
    plan = plan_drive(rng, spec.duration_s, f"{spec.participant_id}_{spec.folder}_i", spec.preset)
    controlled = assign_controls(np.random.default_rng([spec.seed, 3]), plan.intersections)
    controlled = assign_light_arrays(np.random.default_rng([spec.seed, 4]), controlled)
    controlled = assign_leads(np.random.default_rng([spec.seed, 7]), controlled,
                              spec.preset.lead_share)
    controlled = assign_map_controls(np.random.default_rng([spec.seed, 14]), controlled,
                                     spec.preset.map_wrong_share)
    return replace(plan, intersections=controlled), rng


def write_drive_log(path: Path, fixes: list[dict[str, object]]) -> Path:
    """The GPS log as a phone app writes it: ISO UTC time, latitude, longitude."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["ts_utc", "lat", "lon"])
        for fix in fixes:
            writer.writerow([fix["ts_utc"].strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z",
                             f"{fix['lat']:.7f}", f"{fix['lon']:.7f}"])
    return path


def passed_marks(motion: Motion, route: Route,
                 keys: dict[str, str]) -> list[dict[str, object]]:
    """Truth marks: the intersections the drive passes, at their nodes, with the true control
    and the one the map gives."""
    marks = []
    for x in motion.intersections:
        closest_m = closest_odometer_m(motion, x)
        if closest_m is not None:
            lat, lon = route.lat_lon(*x.node_xy)
            marks.append({"mark_id": x.mark_id, "lat": float(lat), "lon": float(lon),
                          "centre_odometer_m": closest_m, "kind": x.kind,
                          "control": x.control, "map_control": x.map_control, **keys})
    return marks


def write_drive(out: Path, spec: DriveSpec) -> dict[str, list[dict[str, object]]]:
    """Render and write one drive; returns its truth rows by table."""
    plan, rng = planned_drive(spec)
    motion = drive_route(rng, plan, spec.duration_s, spec.fps)
    folder = out / spec.participant_id / spec.folder
    folder.mkdir(parents=True, exist_ok=True)
    camera = spec.vehicle.scene_camera(spec.scene_size)
    traffic = plan_traffic(np.random.default_rng([spec.seed, 5]), motion)
    lighting = lighting_for(np.random.default_rng([spec.seed, 12]), spec.preset.dusk_share,
                            spec.preset.night_share, spec.preset.vignette)
    windscreen = windscreen_for(np.random.default_rng([spec.seed, 6]), spec.preset.glare_share,
                                spec.preset.wiper_share, sun_up=lighting.name != "night")
    scene_r = SceneRenderer(camera, rng, motion.intersections, motion.path, traffic, lighting)
    red_until = {x.mark_id: halt[1] + 1 for x in motion.intersections
                 if x.control == "traffic_light" and (halt := halt_at(motion, x))}
    cabin_rng = np.random.default_rng([spec.seed, 2])  # the cabin's own stream
    # the truth is the pose drawn: on the cabin renderer's grid
    motion = replace(motion, yaw_deg=quantised_deg(
        head_yaw_track(cabin_rng, motion, spec.scan_habit)))
    pitch_deg = quantised_deg(head_pitch_track(np.random.default_rng([spec.seed, 8]), motion.t_s))
    mount = MOUNTS[spec.vehicle.cabin_mount]
    # a windscreen camera's bearing is the preset's (0 for `easy`); other mounts have their own
    offset_range = (spec.preset.camera_offset_deg if mount.name == "windscreen"
                    else mount.offset_deg)
    camera_offset_deg = float(cabin_rng.uniform(*offset_range))
    cabin_light = cabin_light_of(lighting.name)
    cabin_r = CabinRenderer(*spec.cabin_size, cabin_rng, camera_offset_deg,
                            float(cabin_rng.uniform(*spec.preset.cabin_light)), spec.driver.look,
                            mount.tilt_deg, cabin_light, spec.driver.seat_shift)
    scene_lay = overlay.layout(*spec.scene_size, spec.style)
    cabin_lay = overlay.layout(*spec.cabin_size, spec.style)
    speeds = shown_speeds(motion, spec)
    positions = shown_positions(motion, spec)
    keys = {"participant_id": spec.participant_id, "drive_id": spec.drive_id}
    x_m, y_m, _ = motion.pose()
    true_lat_deg, true_lon_deg = spec.route.lat_lon(x_m, y_m)  # the camera's own place
    frames: list[dict[str, object]] = []
    road_users: list[dict[str, object]] = []
    scene_w = _SegmentedWriter(folder, "scene", spec, spec.scene_size)
    cabin_w = _SegmentedWriter(folder, "cabin", spec, spec.cabin_size)
    try:
        for k in range(motion.n_frames):
            t = dt.timedelta(seconds=float(motion.t_s[k]))
            wall = (spec.start_local + t).replace(microsecond=0)
            speed = None if np.isnan(speeds[k]) else float(speeds[k])
            position = None if positions is None else tuple(positions[k])
            red = frozenset(m for m, until in red_until.items() if k < until)
            scene = scene_r.render(float(motion.odometer_m[k]), red, float(motion.t_s[k]))
            road_users += [{**keys, "frame": k, "user_id": uid, "kind": kind,
                            **dict(zip(("x0_px", "y0_px", "x1_px", "y1_px"), box, strict=True)),
                            "visible_share": share}
                           for uid, kind, box, share in scene_r.road_users(
                               float(motion.odometer_m[k]), float(motion.t_s[k]))]
            scene = windscreen.apply(scene, float(motion.t_s[k]))
            overlay.draw(scene, scene_lay, wall, speed, position)
            scene_w.write(scene)
            cabin = cabin_r.render(float(motion.yaw_deg[k]), float(pitch_deg[k]))
            overlay.draw(cabin, cabin_lay, wall, speed, position)
            cabin_w.write(cabin)
            for cam in ("scene", "cabin"):
                frames.append({**keys, "camera": cam, "frame": k, "ts_utc": spec.start_utc + t,
                               "shown_time": wall, "shown_speed_mps": speed,
                               "shown_lat_deg": None if position is None else position[0],
                               "shown_lon_deg": None if position is None else position[1],
                               "speed_mps": float(motion.speed_mps[k]),
                               "odometer_m": float(motion.odometer_m[k]),
                               "lat_deg": float(true_lat_deg[k]),
                               "lon_deg": float(true_lon_deg[k]),
                               "yaw_deg": float(motion.yaw_deg[k]) if cam == "cabin" else None,
                               "pitch_deg": float(pitch_deg[k]) if cam == "cabin" else None})
    finally:
        scene_w.close()
        cabin_w.close()
    fixes = gps_fixes(rng, motion, spec.route, spec.start_utc, noise_m=spec.preset.gps_noise_m,
                      outlier_share=spec.preset.gps_outlier_share)
    write_drive_log(folder / "drive_log.csv", fixes)
    stoplines = []
    for x in motion.intersections:
        crossing = crossing_frame(motion, x.stop_line_m)
        if crossing < motion.n_frames and x.stop_line_contrast > 0:  # painted lines only
            stoplines.append({**keys, "mark_id": x.mark_id, "stop_line_m": x.stop_line_m,
                              "contrast": x.stop_line_contrast, "crossing_frame": crossing,
                              "halts": x.halts})
    marks = passed_marks(motion, spec.route, keys)
    drive = {**keys, "folder": spec.folder, "start_utc": spec.start_utc, "fps": spec.fps,
             "n_frames": motion.n_frames, "time_zone": spec.time_zone,
             "dist_m": float(motion.odometer_m[-1]), "date_order": spec.style.date_order,
             "speed_unit": spec.style.speed_unit, "cabin_yaw_offset_deg": camera_offset_deg,
             "cabin_mount": mount.name, "cabin_light": cabin_light,
             "driver_face": spec.driver.look.face,
             "lighting": lighting.name, "glare": windscreen.glare,
             "wiper_period_s": windscreen.wiper_period_s, "camera_height_m": camera.height_m,
             "hfov_deg": camera.hfov_deg, "horizon_row_px": camera.horizon_px,
             "hood_row_px": camera.hood_row_px, "speed_lag_s": spec.vehicle.speed_lag_s,
             "crf": spec.vehicle.crf,
             "scene_clock_box_px": list(scene_lay.clock_box_px),
             "scene_speed_box_px": list(scene_lay.speed_box_px)}
    halts = [{**keys, "start_frame": a, "end_frame": b} for a, b in halt_intervals(motion)]
    visits = visit_rows(motion, camera, keys, lambda k: spec.start_utc + dt.timedelta(
        seconds=float(motion.t_s[k])), lighting.name)
    return {"drives": [drive], "frames": frames, "stoplines": stoplines, "marks": marks,
            "halts": halts, "visits": visits, "turns": turn_rows(motion, keys),
            "scans": scan_rows(motion, keys),
            "headpose": [{**keys, "frame": k, "yaw_deg": float(motion.yaw_deg[k]),
                          "pitch_deg": float(pitch_deg[k])} for k in range(motion.n_frames)],
            "signage_boxes": signage_box_rows(motion, camera, keys, red_until),
            "road_users": road_users,
            "waypoints": [{**keys, **f} for f in fixes]}


def _box(box) -> str:
    return "[" + ", ".join(str(int(v)) for v in box) + "]"


def _camera_toml(name: str, size: tuple[int, int], style: overlay.OverlayStyle) -> str:
    """A camera's size, file pattern and overlay section, as a user reads them off a frame;
    the overlay's lag is left at the tool's default (no user measures it)."""
    lay = overlay.layout(*size, style)
    position = (f"position_box_px = {_box(lay.position_box_px)}\n" if lay.position_box_px
                else "")
    segments = "seven_segment = true\n" if style.font == "segments" else ""  # LED digits seen
    colour = 'text_colour = "yellow"\n' if style.colour == "yellow" else ""
    return f"""[{name}]
size_px = [{size[0]}, {size[1]}]
file_glob = "{name}*"
[{name}.overlay]
clock_box_px = {_box(lay.clock_box_px)}
date_box_px = {_box(lay.date_box_px)}
speed_box_px = {_box(lay.speed_box_px)}
{position}date_order = "{style.date_order}"
speed_unit = "{style.speed_unit}"
{segments}{colour}"""


def profile_toml(spec: DriveSpec) -> str:
    """The participant's vehicle profile as its study team would write it (sim.vehicle): the
    spec sheet's camera values with their errors, a stop-line box drawn by eye."""
    user = user_calibration(np.random.default_rng([spec.seed, 13]), spec.vehicle, spec.scene_size)
    cw, ch = spec.cabin_size
    head = head_crop_box(cw, ch)
    return f"""# drivelake vehicle profile (written by drivelake sim)
vehicle = "sim {spec.participant_id}"
time_zone = "{spec.time_zone}"

{_camera_toml("scene", spec.scene_size, spec.style)}[scene.stopline]
box_px = {_box(user.stopline_box_px)}
[scene.camera]
height_m = {user.height_m}
hfov_deg = {user.hfov_deg}
bumper_ahead_m = {user.bumper_ahead_m}

{_camera_toml("cabin", spec.cabin_size, spec.style)}[cabin.head_crop]
box_px = {_box(head)}
"""
