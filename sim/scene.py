"""Render the road-facing camera: a pinhole camera at a known height over a textured world.

Each ground pixel is cast to its world point from the camera's pose on the route, then read in
the geometry of the street it lies on (station along it, lateral offset), so paint (lane lines,
stop lines, crosswalks, arrows) and asphalt texture move exactly as the vehicle does, turns
included, and a stop line lands on the image row the geometry predicts (`row_of_distance`).
Building fronts are found by casting one ray per image column against the layout's wall
segments; poles, stop signs and signal heads are projected from their world points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np

from drivelake.sim.layout import Layout, signal_stations, stop_sign_xy
from drivelake.sim.network import EGO_LATERAL_M, ROAD_HALF_WIDTH_M
from drivelake.sim.path import Path, Piece
from drivelake.sim.traffic import Traffic, draw_car_lamps, draw_traffic, road_user_boxes
from drivelake.sim.world import STRAIGHT_ROUTE, Intersection

LANE_LINE_HALF_WIDTH_M: Final = 0.06
EDGE_LINE_INSET_M: Final = 0.15
DASH_PERIOD_M: Final = 9.0
DASH_LENGTH_M: Final = 3.0
STOP_LINE_DEPTH_M: Final = 0.3
ZEBRA_DEPTH_M: Final = 3.0  # crosswalk bars along the travel direction
ZEBRA_BAR_M: Final = (0.5, 1.1)  # bar width, period across the road
ARROW_BEFORE_LINE_M: Final = 4.0  # the lane arrow's tip
ARROW_SHAFT_M: Final = (3.5, 0.3)  # length, width
ARROW_HEAD_M: Final = (1.5, 0.9)
POLE_HEIGHT_M: Final = 4.0
TEXTURE_PX: Final = 512
TEXTURE_PER_M: Final = 6.0
FACADE_TEXTURE_PER_M: Final = 3.0
VIEW_RANGE_M: Final = 160.0
STOP_SIGN_RADIUS_M: Final = 0.38
STOP_SIGN_HEIGHT_M: Final = 2.1
SIGNAL_WIDTH_M: Final = 0.45
SIGNAL_HEIGHT_M: Final = 1.25
SIGNAL_BOTTOM_M: Final = 4.9
RED_BGR: Final = (40, 40, 230)
GREEN_BGR: Final = (120, 230, 60)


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

    def project(self, pose: tuple[np.ndarray, np.ndarray, np.ndarray], xy: tuple[float, float],
                height_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, depth) of a world point seen from each camera pose (x, y, heading)."""
        px, py, h = (np.asarray(a, dtype=float) for a in pose)
        dx, dy = xy[0] - px, xy[1] - py
        z = dx * np.cos(h) + dy * np.sin(h)
        right = dx * np.sin(h) - dy * np.cos(h)
        safe = np.where(z > 1e-6, z, np.nan)
        return (self.width_px / 2 + self.focal_px * right / safe,
                self.horizon_px - self.focal_px * (height_m - self.height_m) / safe, z)

    def upright_box(self, pose, xy: tuple[float, float], half_width_m: float, bottom_m: float,
                    top_m: float) -> tuple[np.ndarray, ...]:
        """Per pose: (x0, y0, x1, y1, depth) in pixels of an upright camera-facing box at `xy`
        (NaN behind the camera), unclipped."""
        u, v_top, z = self.project(pose, xy, top_m)
        _, v_bottom, _ = self.project(pose, xy, bottom_m)
        half_px = self.focal_px * half_width_m / np.where(z > 1e-6, z, np.nan)
        return u - half_px, v_top, u + half_px, v_bottom, z

    def box_in_view(self, pose, xy: tuple[float, float], half_width_m: float, bottom_m: float,
                    top_m: float, max_depth_m: float) -> np.ndarray:
        """Per pose: whether any of an upright box (camera-facing) at `xy` shows in the frame."""
        return self.shows(self.upright_box(pose, xy, half_width_m, bottom_m, top_m), max_depth_m)

    def shows(self, box: tuple[np.ndarray, ...], max_depth_m: float) -> np.ndarray:
        """Per pose: whether an `upright_box` result is in front, near enough and in frame."""
        x0, y0, x1, y1, z = box
        with np.errstate(invalid="ignore"):
            return ((z > 1.0) & (z < max_depth_m) & (x1 >= 0) & (x0 <= self.width_px)
                    & (y1 >= 0) & (y0 <= self.height_px))


STOP_SIGN_SHAPE: Final = (STOP_SIGN_RADIUS_M, STOP_SIGN_HEIGHT_M - STOP_SIGN_RADIUS_M,
                          STOP_SIGN_HEIGHT_M + STOP_SIGN_RADIUS_M, 120.0)
SIGNAL_SHAPE: Final = (SIGNAL_WIDTH_M / 2, SIGNAL_BOTTOM_M, SIGNAL_BOTTOM_M + SIGNAL_HEIGHT_M,
                       150.0)
"""(half width, bottom, top, farthest drawn) in metres of the sign face and the signal head."""


def stop_sign_in_view(camera: SceneCamera, pose, x: Intersection) -> np.ndarray:
    return camera.box_in_view(pose, stop_sign_xy(x), *STOP_SIGN_SHAPE)


def signal_in_view(camera: SceneCamera, pose, xy: tuple[float, float]) -> np.ndarray:
    return camera.box_in_view(pose, xy, *SIGNAL_SHAPE)


def _lane_paint(station_m: np.ndarray, lateral_m: np.ndarray) -> np.ndarray:
    """Centre dashes and edge lines, by station along and lateral offset from a centre line."""
    ax = np.abs(lateral_m)
    paint = (ax < LANE_LINE_HALF_WIDTH_M) & ((station_m % DASH_PERIOD_M) < DASH_LENGTH_M)
    return paint | (np.abs(ax - (ROAD_HALF_WIDTH_M - EDGE_LINE_INSET_M)) < LANE_LINE_HALF_WIDTH_M)


WEAR_CELL_M: Final = 0.25  # worn stop lines lose paint in patches this wide
ROAD_TEXT_M: Final = (2.4, 1.6)  # painted "STOP" before the line: length along travel, width
ROAD_TEXT_BEFORE_LINE_M: Final = 1.5


def _road_text_mask() -> np.ndarray:
    """'STOP' as painted on a road: one row per 2 cm along travel (nearest row first), letters
    stretched ~2.5x along the travel direction so they read in perspective."""
    rows, cols = int(ROAD_TEXT_M[0] / 0.02), int(ROAD_TEXT_M[1] / 0.02)
    glyphs = np.zeros((60, 200), np.uint8)
    cv2.putText(glyphs, "STOP", (2, 54), cv2.FONT_HERSHEY_DUPLEX, 2.0, 255, 7)
    mask = cv2.resize(glyphs, (cols, rows), interpolation=cv2.INTER_NEAREST) > 0
    return mask[::-1]  # the bottom of the letters is nearest the driver


ROAD_TEXT: Final = _road_text_mask()


def wear_cells(x: Intersection) -> np.ndarray:
    """Which WEAR_CELL_M-wide pieces across the lane have lost their paint (fixed per mark)."""
    cells = int(math.ceil((ROAD_HALF_WIDTH_M + 0.2) / WEAR_CELL_M))
    seed = int.from_bytes(x.mark_id.encode()[-8:].rjust(8, b"\0"), "little")
    return np.random.default_rng(seed).random(cells) < x.line_wear


def _approach_marks(x: Intersection, s: np.ndarray, right_m: np.ndarray,
                    worn: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(stop line, other markings) masks in approach coordinates; right_m from the centre line."""
    line = ((s >= x.stop_line_m) & (s < x.stop_line_m + STOP_LINE_DEPTH_M)
            & (right_m > -LANE_LINE_HALF_WIDTH_M) & (right_m < ROAD_HALF_WIDTH_M))
    if worn is not None and worn.any():
        cell = np.clip(((right_m + LANE_LINE_HALF_WIDTH_M) / WEAR_CELL_M).astype(np.int64), 0,
                       len(worn) - 1)
        line &= ~worn[cell]
    marks = np.zeros_like(line)
    if x.crosswalk:
        near = x.centre_m - ROAD_HALF_WIDTH_M - 0.2
        marks |= ((s >= near - ZEBRA_DEPTH_M) & (s < near) & (np.abs(right_m) < ROAD_HALF_WIDTH_M)
                  & ((right_m % ZEBRA_BAR_M[1]) < ZEBRA_BAR_M[0]))
    if x.road_text:
        near = x.stop_line_m - ROAD_TEXT_BEFORE_LINE_M - ROAD_TEXT_M[0]
        row = ((s - near) / 0.02).astype(np.int64)
        col = ((right_m - (EGO_LATERAL_M - ROAD_TEXT_M[1] / 2)) / 0.02).astype(np.int64)
        inside = (row >= 0) & (row < ROAD_TEXT.shape[0]) & (col >= 0) & (col < ROAD_TEXT.shape[1])
        text = np.zeros_like(line)
        text[inside] = ROAD_TEXT[row[inside], col[inside]]
        marks |= text
    if x.lane_arrow:
        tip = x.stop_line_m - ARROW_BEFORE_LINE_M
        off = np.abs(right_m - EGO_LATERAL_M)
        head = (s >= tip - ARROW_HEAD_M[0]) & (s < tip) & (
            off < ARROW_HEAD_M[1] / 2 * (tip - s) / ARROW_HEAD_M[0])
        shaft = ((s >= tip - ARROW_HEAD_M[0] - ARROW_SHAFT_M[0]) & (s < tip - ARROW_HEAD_M[0])
                 & (off < ARROW_SHAFT_M[1] / 2))
        marks |= head | shaft
    return line, marks


class SceneRenderer:
    def __init__(self, camera: SceneCamera, rng: np.random.Generator,
                 intersections: list[Intersection], path: Path | None = None,
                 traffic: Traffic | None = None, lighting=None):
        self.camera = camera
        self.lighting = lighting  # sim.lighting.Lighting: dusk or night, vignetting
        self._noise_rng = np.random.default_rng(7)  # sensor noise: its own stream
        self.traffic = traffic
        self.path = path or STRAIGHT_ROUTE
        self.intersections = intersections
        self.layout = Layout(self.path, intersections, rng)
        h, w = camera.height_px, camera.width_px
        first_row = int(math.floor(camera.horizon_px)) + 2
        self._rows = np.arange(first_row, camera.hood_row_px)
        z = camera.distance_of_row(self._rows.astype(float))[:, None]
        # float32 keeps a centimetre over kilometres of route and halves the per-pixel cost
        self._z_m = np.ascontiguousarray(np.broadcast_to(z, (len(self._rows), w)), np.float32)
        self._right_m = ((np.arange(w)[None, :] - w / 2) * z / camera.focal_px).astype(np.float32)
        self._texture = rng.normal(0, 1, (TEXTURE_PX, TEXTURE_PX)).astype(np.float32)
        sky = np.linspace(235, 170, int(camera.horizon_px) + 2)[:, None, None]
        self._sky = (sky * np.array([1.0, 0.93, 0.85])[None, None, :]).astype(np.uint8)
        self._sky = np.broadcast_to(self._sky, (len(sky), w, 3)).copy()
        hood_h = h - camera.hood_row_px
        shade = np.linspace(70, 35, hood_h)[:, None, None]
        self._hood = np.broadcast_to(shade, (hood_h, w, 1)).repeat(3, axis=2).astype(np.uint8)
        self._road_tint = rng.uniform(75, 105)
        # texture fades where a cell is smaller than a pixel (no aliasing shimmer far away)
        self._gain = np.clip(camera.focal_px / (TEXTURE_PER_M * self._z_m), 0.0,
                             1.0).astype(np.float32)
        self._column_dir = (np.arange(w) + 0.5 - w / 2) / camera.focal_px
        self._v_grid = np.arange(camera.hood_row_px, dtype=np.float32)[:, None]
        self._worn = {x.mark_id: wear_cells(x) for x in intersections}

    def pose(self, odometer_m: float) -> tuple[float, float, float]:
        x, y, h = self.path.pose(odometer_m)
        return float(x[0]), float(y[0]), float(h[0])

    def render(self, odometer_m: float, red: frozenset[str] = frozenset(),
               t_s: float = 0.0) -> np.ndarray:
        """The scene frame at `odometer_m` on the route and time `t_s` (for other road users);
        signals of the marks in `red` show red."""
        cam = self.camera
        pose = self.pose(odometer_m)
        frame = np.empty((cam.height_px, cam.width_px, 3), np.uint8)
        frame[: len(self._sky)] = self._sky
        near = [x for x in self.intersections
                if math.dist(x.node_xy, pose[:2]) < VIEW_RANGE_M]
        colour = self._ground(odometer_m, pose, near)
        frame[self._rows[0] - 2: self._rows[0]] = colour[:1]
        frame[self._rows[0]: cam.hood_row_px] = colour
        wall_depth = self._draw_facades(frame, pose)
        self._draw_poles(frame, pose, wall_depth)
        if self.traffic is not None:
            draw_traffic(frame, cam, pose, self.traffic, self.path, t_s, wall_depth)
        for x in near:
            if x.control == "stop_sign":
                self._draw_stop_sign(frame, pose, x)
        frame[cam.hood_row_px:] = self._hood
        if self.lighting is not None:
            frame = self.lighting.apply(frame, cam, odometer_m, self._noise_rng)
            if not self.lighting.is_day and self.traffic is not None:  # cars drive lit
                draw_car_lamps(frame, cam, pose, self.traffic, self.path, t_s, wall_depth)
            if not self.lighting.is_day:  # the sign faces return the headlights' light
                for x in near:
                    if x.control == "stop_sign":
                        self._draw_stop_sign(frame, pose, x, self.lighting)
        for x in near:  # signal lamps emit their own light: drawn after the scene's lighting
            if x.control == "traffic_light":
                for station_m in signal_stations(x):
                    self._draw_signal(frame, pose, x, station_m, x.mark_id in red)
        return frame

    def road_users(self, odometer_m: float, t_s: float
                   ) -> list[tuple[str, str, tuple, float]]:
        """(user id, kind, box in pixels, visible share) of the other road users drawn in this
        frame (`sim.traffic.road_user_boxes`)."""
        if self.traffic is None:
            return []
        pose = self.pose(odometer_m)
        return road_user_boxes(self.camera, pose, self.traffic, self.path, t_s,
                               self._wall_hits(pose)[0])

    def _ground(self, odometer_m: float, pose: tuple[float, float, float],
                near: list[Intersection]) -> np.ndarray:
        px, py, h = pose
        gx = px + self._z_m * math.cos(h) + self._right_m * math.sin(h)
        gy = py + self._z_m * math.sin(h) - self._right_m * math.cos(h)
        tx = np.floor(gx * TEXTURE_PER_M).astype(np.int64) % TEXTURE_PX
        ty = np.floor(gy * TEXTURE_PER_M).astype(np.int64) % TEXTURE_PX
        noise = self._texture[ty, tx] * self._gain
        road = np.zeros(gx.shape, bool)
        paint = np.zeros(gx.shape, bool)
        near_ids = {x.mark_id for x in near}
        approach = {x.mark_id: x.approach.local(gx, gy) for x in near}
        clear = np.zeros(gx.shape, bool)  # junction boxes: no lane lines through them
        for x in near:
            s, n = approach[x.mark_id]
            clear |= ((np.abs(s - x.centre_m) < ROAD_HALF_WIDTH_M)
                      & (np.abs(EGO_LATERAL_M - n) < ROAD_HALF_WIDTH_M))
        for piece in self.path.near(odometer_m - 10.0, odometer_m + VIEW_RANGE_M):
            self._street(piece, gx, gy, EGO_LATERAL_M, road, paint)
        for x, arm, _used in self.layout.arms:
            if x.mark_id in near_ids and self._in_front(arm, pose):
                self._street(arm, gx, gy, 0.0, road, paint)
        paint &= ~clear
        gray = np.where(road, self._road_tint + 9.0 * noise, 95 + 22.0 * noise)
        gray = np.where(paint, 215.0, gray)
        for x in near:
            s, n = approach[x.mark_id]
            line, marks = _approach_marks(x, s, EGO_LATERAL_M - n, self._worn[x.mark_id])
            gray = np.where(marks & road, 205.0, gray)
            if x.stop_line_contrast > 0:
                gray = np.where(line, gray + x.stop_line_contrast * (225.0 - gray), gray)
        ground = np.clip(gray, 0, 255).astype(np.uint8)
        colour = np.stack([ground, ground, ground], axis=2)
        colour[~road] = (colour[~road] * np.array([0.55, 0.9, 0.6])).astype(np.uint8)
        return colour

    @staticmethod
    def _street(piece: Piece, gx: np.ndarray, gy: np.ndarray, centre_left_m: float,
                road: np.ndarray, paint: np.ndarray) -> None:
        """Mark the road surface and lane paint of one street piece whose centre line runs
        `centre_left_m` left of the piece's line."""
        s, n = piece.local(gx, gy)
        lateral = centre_left_m - n
        idx = np.flatnonzero((s >= piece.s0_m) & (s <= piece.s1_m)
                             & (np.abs(lateral) < ROAD_HALF_WIDTH_M))
        road.reshape(-1)[idx] = True
        flat_paint = paint.reshape(-1)
        flat_paint[idx] |= _lane_paint(s.reshape(-1)[idx], lateral.reshape(-1)[idx])

    def _in_front(self, piece: Piece, pose: tuple[float, float, float]) -> bool:
        """Whether any of a straight piece can be ahead of the camera and within range."""
        px, py, h = pose
        x, y, _ = piece.pose(np.array([piece.s0_m, piece.s1_m]))
        ahead = (x - px) * math.cos(h) + (y - py) * math.sin(h)
        return bool(ahead.max() > 0
                    and np.hypot(x - px, y - py).min() < VIEW_RANGE_M + piece.length_m)

    def _wall_hits(self, pose: tuple[float, float, float]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per column: the depth of the nearest building front it sees (inf: none), which front
        (index into the layout's walls; meaningless where the depth is inf) and where along it
        (0-1)."""
        cam, walls = self.camera, self.layout.walls
        px, py, h = pose
        depth = np.full(cam.width_px, np.inf)
        none = np.zeros(cam.width_px, np.int64), np.zeros(cam.width_px)
        if not len(walls.a_xy):
            return depth, *none
        rel = walls.mid_xy - (px, py)
        ahead = rel @ np.array([math.cos(h), math.sin(h)])
        reach = np.hypot(*walls.e_xy.T) / 2
        sel = np.flatnonzero((np.hypot(rel[:, 0], rel[:, 1]) < VIEW_RANGE_M * 1.5)
                             & (ahead > -reach))
        if not sel.size:
            return depth, *none
        fwd, right = np.array([math.cos(h), math.sin(h)]), np.array([math.sin(h), -math.cos(h)])
        d = fwd[None, :] + self._column_dir[:, None] * right[None, :]  # (W, 2) rays, depth units
        q = walls.a_xy[sel] - (px, py)  # (n, 2)
        e = walls.e_xy[sel]
        denom = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (q[None, :, 0] * e[None, :, 1] - q[None, :, 1] * e[None, :, 0]) / denom
            mu = (q[None, :, 0] * d[:, None, 1] - q[None, :, 1] * d[:, None, 0]) / denom
        lam = np.where((lam > 1.0) & (mu >= 0) & (mu <= 1) & (np.abs(denom) > 1e-9), lam, np.inf)
        hit = np.argmin(lam, axis=1)
        cols = np.arange(cam.width_px)
        return lam[cols, hit], sel[hit], mu[cols, hit]

    def _draw_facades(self, frame: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
        """Paint building fronts; returns the depth of the nearest front per column (inf: none)."""
        cam, walls = self.camera, self.layout.walls
        depth, wall, mu = self._wall_hits(pose)
        has = np.isfinite(depth)
        if not has.any():
            return depth
        z = np.where(has, depth, np.inf).astype(np.float32)
        along = walls.u0_m[wall] + mu * np.hypot(*walls.e_xy[wall].T)
        tall_m = np.where(has, walls.height_m[wall], -1.0).astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            bottom = cam.horizon_px + cam.focal_px * cam.height_m / z
            top = cam.horizon_px - cam.focal_px * (tall_m - cam.height_m) / z
        r0 = int(max(0, np.floor(top[has].min())))
        r1 = int(min(cam.hood_row_px, np.ceil(bottom[has].max()) + 1))
        v = self._v_grid[r0:r1]
        z_finite = np.where(has, z, 1.0).astype(np.float32)
        height = cam.height_m - (v - cam.horizon_px) * z_finite[None, :] / cam.focal_px
        show = has[None, :] & (height >= 0) & (height <= tall_m[None, :]) & (v < bottom[None, :])
        tex_col = (np.floor(along * FACADE_TEXTURE_PER_M).astype(np.int64) % TEXTURE_PX)[None, :]
        cell = (height * FACADE_TEXTURE_PER_M).astype(np.int32)  # 1/3 m cells up the front
        # windows: every 1.25 m along, in the upper 5 of every 9 cells (3 m storeys)
        window = (((along * 0.8) % 1.0) < 0.45)[None, :] & ((cell % 9) >= 4)
        gain = np.clip(cam.focal_px / (FACADE_TEXTURE_PER_M * z_finite), 0.0, 1.0)[None, :]
        shade = 1.0 + 0.12 * self._texture[tex_col, cell & (TEXTURE_PX - 1)] * gain - 0.35 * window
        # tones 70-170 times shades 0.29-1.36 stay inside 0-255: no clipping needed
        colour = (walls.tone_bgr[wall][None, :, :] * shade[:, :, None]).astype(np.uint8)
        np.copyto(frame[r0:r1], colour, where=show[:, :, None])
        return depth

    def _draw_poles(self, frame: np.ndarray, pose: tuple[float, float, float],
                    wall_depth: np.ndarray) -> None:
        cam = self.camera
        for k, xy in enumerate(self.layout.poles_xy):
            if math.dist(xy, pose[:2]) > VIEW_RANGE_M:
                continue
            u, top, z = (float(a) for a in cam.project(pose, tuple(xy), POLE_HEIGHT_M))
            if not z > 3.0 or not -20 < u < cam.width_px + 20:
                continue
            if z > wall_depth[int(np.clip(u, 0, cam.width_px - 1))]:
                continue
            half_w = max(1, int(cam.focal_px * 0.12 / z))
            bottom = min(cam.hood_row_px, int(cam.row_of_distance(z)))
            x0, x1 = int(u) - half_w, int(u) + half_w
            shade = 60 + (k * 37 % 50)
            frame[max(0, int(top)):bottom,
                  max(0, x0):min(cam.width_px, x1)] = (shade, shade, shade + 10)

    def _draw_stop_sign(self, frame: np.ndarray, pose, x: Intersection,
                        retroreflecting=None) -> None:
        """The sign on its post; with `retroreflecting` (a `Lighting`), only its face again, as
        bright as the headlights it returns make it (drawn after the scene's lighting)."""
        cam = self.camera
        xy = stop_sign_xy(x)
        if not stop_sign_in_view(cam, pose, x):
            return
        u, v, z = (float(a) for a in cam.project(pose, xy, STOP_SIGN_HEIGHT_M))
        r = cam.focal_px * STOP_SIGN_RADIUS_M / z
        gain = 1.0 if retroreflecting is None else retroreflecting.retroreflected(z)

        def lit(bgr: tuple[int, int, int]) -> tuple[int, ...]:
            return tuple(int(c * gain) for c in bgr)

        if retroreflecting is None:
            _, ground_v, _ = (float(a) for a in cam.project(pose, xy, 0.0))
            post = max(1, int(r * 0.08))
            cv2.rectangle(frame, (int(u) - post, int(v)), (int(u) + post, int(ground_v)),
                          (110, 110, 115), -1)
        angles = np.radians(22.5 + 45 * np.arange(8))
        rim = np.stack([u + r * np.cos(angles), v + r * np.sin(angles)], 1)
        cv2.fillPoly(frame, [np.round(rim * 16).astype(np.int32)], lit((235, 235, 235)),
                     cv2.LINE_AA, shift=4)
        face = np.stack([u + 0.9 * r * np.cos(angles), v + 0.9 * r * np.sin(angles)], 1)
        cv2.fillPoly(frame, [np.round(face * 16).astype(np.int32)], lit((35, 30, 190)),
                     cv2.LINE_AA, shift=4)
        if r >= 6:
            scale = r / 34.0
            (tw, th), _ = cv2.getTextSize("STOP", cv2.FONT_HERSHEY_DUPLEX, scale, 1)
            cv2.putText(frame, "STOP", (int(u - tw / 2), int(v + th / 2)),
                        cv2.FONT_HERSHEY_DUPLEX, scale, lit((240, 240, 240)),
                        max(1, int(r / 14)), cv2.LINE_AA)

    def _draw_signal(self, frame: np.ndarray, pose, x: Intersection, station_m: float,
                     red: bool) -> None:
        cam = self.camera
        xy = x.approach_point(station_m)
        if not signal_in_view(cam, pose, xy):
            return
        u, y1, z = (float(a) for a in cam.project(pose, xy, SIGNAL_BOTTOM_M))
        _, y0, _ = (float(a) for a in cam.project(pose, xy, SIGNAL_BOTTOM_M + SIGNAL_HEIGHT_M))
        half = cam.focal_px * SIGNAL_WIDTH_M / 2 / z
        x0, x1 = u - half, u + half
        mast_h = SIGNAL_BOTTOM_M + SIGNAL_HEIGHT_M + 0.4
        _, mast_v, _ = (float(a) for a in cam.project(pose, xy, mast_h))
        pole_xy = x.approach_point(station_m, ROAD_HALF_WIDTH_M + 1.5 - EGO_LATERAL_M)
        pu, pv, pz = (float(a) for a in cam.project(pose, pole_xy, mast_h))
        if pz > 1.0:
            cv2.line(frame, (int(u), int(mast_v)), (int(np.clip(pu, -1e4, 1e4)), int(pv)),
                     (70, 70, 70), max(1, int((x1 - x0) * 0.12)))  # mast arm to the right pole
        cv2.rectangle(frame, (int(x0), int(y0)), (int(x1), int(y1)), (25, 35, 35), -1)
        w, h = x1 - x0, y1 - y0
        for k, colour in enumerate(((RED_BGR if red else (30, 30, 60)), (25, 60, 70),
                                    ((30, 60, 30) if red else GREEN_BGR))):
            cy = y0 + h * (k + 0.5) / 3
            cv2.circle(frame, (int((x0 + x1) / 2), int(cy)), max(1, int(w * 0.33)), colour, -1,
                       cv2.LINE_AA)
