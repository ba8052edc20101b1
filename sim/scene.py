"""Render the road-facing camera: a pinhole camera at a known height over a textured road.

Each ground pixel is mapped to its point on the road (distance ahead and lateral offset), so
paint (lane lines, stop lines) and asphalt texture move exactly as the odometer says, and a
stop line lands on the image row the geometry predicts (`row_of_distance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np

from sim.world import Intersection

ROAD_HALF_WIDTH_M: Final = 3.6
EGO_LATERAL_M: Final = 1.8  # the ego drives in the middle of the right lane
LANE_LINE_HALF_WIDTH_M: Final = 0.06
DASH_PERIOD_M: Final = 9.0
DASH_LENGTH_M: Final = 3.0
STOP_LINE_DEPTH_M: Final = 0.3
POLE_SPACING_M: Final = 18.0
POLE_OFFSET_M: Final = 5.5
POLE_HEIGHT_M: Final = 4.0
TEXTURE_PX: Final = 512
TEXTURE_PER_M: Final = 6.0
FACADE_OFFSET_M: Final = 9.0  # building fronts this far either side of the road centre
FACADE_MAX_HEIGHT_M: Final = 14.0
BUILDING_LENGTH_M: Final = 14.0
CROSS_STREET_HALF_M: Final = 10.0  # no buildings this close to an intersection centre
FACADE_TEXTURE_PER_M: Final = 3.0
FACADE_MAX_AHEAD_M: Final = 400.0  # farther cross streets cannot show
# controls (MUTCD-like sizes): a 75 cm stop sign right of the road just before the line, on a
# 2.1 m post; one signal head (with backplate) over the ego lane at the intersection centre
STOP_SIGN_RADIUS_M: Final = 0.38
STOP_SIGN_LATERAL_M: Final = 4.6
STOP_SIGN_HEIGHT_M: Final = 2.1
STOP_SIGN_BEFORE_LINE_M: Final = 0.3
SIGNAL_WIDTH_M: Final = 0.45
SIGNAL_HEIGHT_M: Final = 1.25
SIGNAL_BOTTOM_M: Final = 4.9
SIGNAL_LATERAL_M: Final = EGO_LATERAL_M
RED_BGR: Final = (40, 40, 230)
GREEN_BGR: Final = (120, 230, 60)


def stop_sign_in_view(camera: "SceneCamera", z_m: float) -> bool:
    """Whether any of the stop sign `z_m` ahead shows in the frame."""
    if not 1.0 < z_m < 120.0:
        return False
    u = camera.width_px / 2 + camera.focal_px * (STOP_SIGN_LATERAL_M - EGO_LATERAL_M) / z_m
    return u - camera.focal_px * STOP_SIGN_RADIUS_M / z_m <= camera.width_px


def signal_in_view(camera: "SceneCamera", z_m: float) -> bool:
    """Whether any of the signal head `z_m` ahead shows in the frame (it leaves at the top)."""
    if not 1.0 < z_m < 150.0:
        return False
    return camera.horizon_px - camera.focal_px * (SIGNAL_BOTTOM_M - camera.height_m) / z_m >= 0


@dataclass(frozen=True)
class SceneCamera:
    width_px: int
    height_px: int
    height_m: float = 1.3
    hfov_deg: float = 120.0
    horizon_share: float = 0.42  # horizon row as a share of the frame height
    hood_share: float = 0.60  # the hood starts here: the ground 3.7 m ahead and nearer is hidden

    @property
    def focal_px(self) -> float:
        return (self.width_px / 2) / math.tan(math.radians(self.hfov_deg / 2))

    @property
    def horizon_px(self) -> float:
        return self.height_px * self.horizon_share

    @property
    def hood_row_px(self) -> int:
        return int(self.height_px * self.hood_share)

    def row_of_distance(self, dist_m: float) -> float:
        """Image row of a ground point `dist_m` ahead of the camera."""
        return self.horizon_px + self.focal_px * self.height_m / dist_m

    def distance_of_row(self, row_px: float) -> float:
        return self.focal_px * self.height_m / (row_px - self.horizon_px)


class SceneRenderer:
    def __init__(self, camera: SceneCamera, rng: np.random.Generator):
        self.camera = camera
        h, w = camera.height_px, camera.width_px
        first_row = int(math.floor(camera.horizon_px)) + 2
        self._rows = np.arange(first_row, camera.hood_row_px)
        z = camera.distance_of_row(self._rows.astype(float))[:, None]
        self._z_m = np.broadcast_to(z, (len(self._rows), w))
        self._x_m = (np.arange(w)[None, :] - w / 2) * z / camera.focal_px + EGO_LATERAL_M
        self._tx = (np.floor((self._x_m + 50) * TEXTURE_PER_M).astype(np.int64)) % TEXTURE_PX
        self._texture = rng.normal(0, 1, (TEXTURE_PX, TEXTURE_PX)).astype(np.float32)
        sky = np.linspace(235, 170, int(camera.horizon_px) + 2)[:, None, None]
        self._sky = (sky * np.array([1.0, 0.93, 0.85])[None, None, :]).astype(np.uint8)
        self._sky = np.broadcast_to(self._sky, (len(sky), w, 3)).copy()
        hood_h = h - camera.hood_row_px
        shade = np.linspace(70, 35, hood_h)[:, None, None]
        self._hood = np.broadcast_to(shade, (hood_h, w, 1)).repeat(3, axis=2).astype(np.uint8)
        self._road_mask = np.abs(self._x_m) < ROAD_HALF_WIDTH_M
        self._road_tint = rng.uniform(75, 105)
        # texture fades where a cell is smaller than a pixel (no aliasing shimmer far away)
        self._gain = np.clip(camera.focal_px / (TEXTURE_PER_M * self._z_m), 0.0, 1.0)
        self._init_facades(rng)

    def _init_facades(self, rng: np.random.Generator) -> None:
        """Pixels whose ray meets a building front (either side) before the ground."""
        cam = self.camera
        v, u = np.mgrid[0:cam.hood_row_px, 0:cam.width_px].astype(np.float64)
        dx = (u - cam.width_px / 2) / cam.focal_px
        dy = (v - cam.horizon_px) / cam.focal_px
        side_x = np.where(dx < 0, -FACADE_OFFSET_M - EGO_LATERAL_M, FACADE_OFFSET_M - EGO_LATERAL_M)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = side_x / dx
            height = cam.height_m - dy * z
        ground_z = np.where(dy > 0, cam.height_m / np.maximum(dy, 1e-9), np.inf)
        hit = (z > 1.0) & (z < ground_z) & (height >= 0) & (height <= FACADE_MAX_HEIGHT_M)
        self._f_rows, self._f_cols = np.nonzero(hit)
        self._f_z = z[hit]
        self._f_h = height[hit]
        self._f_left = dx[hit] < 0
        self._f_th = (np.floor(self._f_h * FACADE_TEXTURE_PER_M).astype(np.int64)) % TEXTURE_PX
        self._f_gain = np.clip(cam.focal_px / (FACADE_TEXTURE_PER_M * self._f_z), 0.0, 1.0)
        self._f_flat = self._f_rows * cam.width_px + self._f_cols
        self._f_side_offset = 7 * self._f_left.astype(np.int64)
        self._f_window_rows = (self._f_h % 3.0) > 1.2
        self._building_h = rng.uniform(4.0, FACADE_MAX_HEIGHT_M, 512)
        self._building_tone = rng.uniform(70, 170, (512, 3)).astype(np.float32)
        self._building_gap = rng.random(512) < 0.15

    def render(self, odometer_m: float, intersections: list[Intersection],
               red: frozenset[str] = frozenset()) -> np.ndarray:
        """The scene frame at `odometer_m`; signals of the marks in `red` show red."""
        cam = self.camera
        frame = np.empty((cam.height_px, cam.width_px, 3), np.uint8)
        frame[: len(self._sky)] = self._sky
        s = odometer_m + self._z_m
        ts = (np.floor(s * TEXTURE_PER_M).astype(np.int64)) % TEXTURE_PX
        noise = self._texture[ts, self._tx] * self._gain
        road = self._road_tint + 9.0 * noise
        grass = 95 + 22.0 * noise
        gray = np.where(self._road_mask, road, grass)
        ax = np.abs(self._x_m)
        paint = (ax < LANE_LINE_HALF_WIDTH_M) & ((s % DASH_PERIOD_M) < DASH_LENGTH_M)
        paint |= np.abs(ax - (ROAD_HALF_WIDTH_M - 0.15)) < LANE_LINE_HALF_WIDTH_M
        gray = np.where(paint, 215.0, gray)
        for x in intersections:
            if x.stop_line_contrast <= 0 or not -2 < x.stop_line_m - odometer_m < 80:
                continue
            line = (s >= x.stop_line_m) & (s < x.stop_line_m + STOP_LINE_DEPTH_M)
            line &= (self._x_m > -LANE_LINE_HALF_WIDTH_M) & (self._x_m < ROAD_HALF_WIDTH_M)
            gray = np.where(line, gray + x.stop_line_contrast * (225.0 - gray), gray)
        ground = np.clip(gray, 0, 255).astype(np.uint8)
        colour = np.stack([ground, ground, ground], axis=2)
        colour[~self._road_mask] = (colour[~self._road_mask] * np.array([0.55, 0.9, 0.6])).astype(np.uint8)
        frame[self._rows[0] - 2: self._rows[0]] = colour[:1]
        frame[self._rows[0]: cam.hood_row_px] = colour
        self._draw_facades(frame, odometer_m, intersections)
        self._draw_poles(frame, odometer_m)
        for x in intersections:
            if x.control == "stop_sign":
                self._draw_stop_sign(frame, x.stop_line_m - STOP_SIGN_BEFORE_LINE_M - odometer_m)
            elif x.control == "traffic_light":
                for array_m in x.arrays_m or (x.centre_m,):
                    self._draw_signal(frame, array_m - odometer_m, x.mark_id in red)
        frame[cam.hood_row_px:] = self._hood
        return frame

    def project(self, z_m: float, lateral_m: float, height_m: float) -> tuple[float, float]:
        """Image (u, v) of a point z_m ahead, lateral_m right of the road centre, height_m up."""
        cam = self.camera
        return (cam.width_px / 2 + cam.focal_px * (lateral_m - EGO_LATERAL_M) / z_m,
                cam.horizon_px - cam.focal_px * (height_m - cam.height_m) / z_m)

    def _draw_stop_sign(self, frame: np.ndarray, z_m: float) -> None:
        if not stop_sign_in_view(self.camera, z_m):
            return
        u, v = self.project(z_m, STOP_SIGN_LATERAL_M, STOP_SIGN_HEIGHT_M)
        r = self.camera.focal_px * STOP_SIGN_RADIUS_M / z_m
        _, ground_v = self.project(z_m, STOP_SIGN_LATERAL_M, 0.0)
        post = max(1, int(r * 0.08))
        cv2.rectangle(frame, (int(u) - post, int(v)), (int(u) + post, int(ground_v)),
                      (110, 110, 115), -1)
        angles = np.radians(22.5 + 45 * np.arange(8))
        rim = np.stack([u + r * np.cos(angles), v + r * np.sin(angles)], 1)
        cv2.fillPoly(frame, [np.round(rim * 16).astype(np.int32)], (235, 235, 235),
                     cv2.LINE_AA, shift=4)
        face = np.stack([u + 0.9 * r * np.cos(angles), v + 0.9 * r * np.sin(angles)], 1)
        cv2.fillPoly(frame, [np.round(face * 16).astype(np.int32)], (35, 30, 190),
                     cv2.LINE_AA, shift=4)
        if r >= 6:
            scale = r / 34.0
            (tw, th), _ = cv2.getTextSize("STOP", cv2.FONT_HERSHEY_DUPLEX, scale, 1)
            cv2.putText(frame, "STOP", (int(u - tw / 2), int(v + th / 2)),
                        cv2.FONT_HERSHEY_DUPLEX, scale, (240, 240, 240),
                        max(1, int(r / 14)), cv2.LINE_AA)

    def _draw_signal(self, frame: np.ndarray, z_m: float, red: bool) -> None:
        if not signal_in_view(self.camera, z_m):
            return
        x0, y1 = self.project(z_m, SIGNAL_LATERAL_M - SIGNAL_WIDTH_M / 2, SIGNAL_BOTTOM_M)
        x1, y0 = self.project(z_m, SIGNAL_LATERAL_M + SIGNAL_WIDTH_M / 2,
                              SIGNAL_BOTTOM_M + SIGNAL_HEIGHT_M)
        mast_u, mast_v = self.project(z_m, SIGNAL_LATERAL_M, SIGNAL_BOTTOM_M + SIGNAL_HEIGHT_M + 0.4)
        _, arm_v = self.project(z_m, 0.0, SIGNAL_BOTTOM_M + SIGNAL_HEIGHT_M + 0.4)
        right_u, _ = self.project(z_m, ROAD_HALF_WIDTH_M + 1.5, 0.0)
        cv2.line(frame, (int(mast_u), int(mast_v)), (int(right_u), int(arm_v)), (70, 70, 70),
                 max(1, int((x1 - x0) * 0.12)))  # mast arm to the right-hand pole
        cv2.rectangle(frame, (int(x0), int(y0)), (int(x1), int(y1)), (25, 35, 35), -1)
        w, h = x1 - x0, y1 - y0
        for k, colour in enumerate(((RED_BGR if red else (30, 30, 60)), (25, 60, 70),
                                    ((30, 60, 30) if red else GREEN_BGR))):
            cy = y0 + h * (k + 0.5) / 3
            cv2.circle(frame, (int((x0 + x1) / 2), int(cy)), max(1, int(w * 0.33)), colour, -1,
                       cv2.LINE_AA)

    def _draw_facades(self, frame: np.ndarray, odometer_m: float,
                      intersections: list[Intersection]) -> None:
        s = odometer_m + self._f_z
        building = (np.floor(s / BUILDING_LENGTH_M).astype(np.int64) + self._f_side_offset) % 512
        show = (self._f_h <= self._building_h[building]) & ~self._building_gap[building]
        for x in intersections:
            if abs(x.centre_m - odometer_m) < FACADE_MAX_AHEAD_M:
                show &= np.abs(s - x.centre_m) > CROSS_STREET_HALF_M
        idx = np.flatnonzero(show)
        s, building = s[idx], building[idx]
        ts = (np.floor(s * FACADE_TEXTURE_PER_M).astype(np.int64)) % TEXTURE_PX
        window = ((s * 0.8) % 1.0 < 0.45) & self._f_window_rows[idx]  # window grid
        shade = (1.0 + 0.12 * self._texture[ts, self._f_th[idx]] * self._f_gain[idx]
                 - 0.35 * window).astype(np.float32)
        colour = np.clip(self._building_tone[building] * shade[:, None], 0, 255).astype(np.uint8)
        frame.reshape(-1, 3)[self._f_flat[idx]] = colour

    def _draw_poles(self, frame: np.ndarray, odometer_m: float) -> None:
        cam = self.camera
        first = math.ceil((odometer_m + 3.0) / POLE_SPACING_M)
        for k in range(first, first + 8):
            z = k * POLE_SPACING_M - odometer_m
            for side in (-1, 1):
                u = cam.width_px / 2 + cam.focal_px * (side * POLE_OFFSET_M - EGO_LATERAL_M) / z
                half_w = max(1, int(cam.focal_px * 0.12 / z))
                top = int(cam.horizon_px - cam.focal_px * (POLE_HEIGHT_M - cam.height_m) / z)
                bottom = min(cam.hood_row_px, int(cam.row_of_distance(z)))
                x0, x1 = int(u) - half_w, int(u) + half_w
                if x1 < 0 or x0 >= cam.width_px:
                    continue
                shade = 60 + (k * 37 % 50)
                frame[max(0, top):bottom, max(0, x0):min(cam.width_px, x1)] = (shade, shade, shade + 10)
