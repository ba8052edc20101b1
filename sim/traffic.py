"""Other road users: parked cars on the verge, oncoming cars in the other lane, cars crossing
the intersections, and pedestrians on the crosswalks while the ego waits.

Each is a function of time in world coordinates, planned once per drive from the ego's own
timing so that nobody collides with it: a crossing car clears the junction before the ego
reaches the stop line (or while it halts), a pedestrian crosses only while the ego stands, and
a lead car waits at a red light's line (hiding it) and pulls away just before the ego moves.
Cars are photographed sedans (`sim.car_sprites`) over the box their parts (wheels, body, cabin)
project to; pedestrians are shaded boxes with a round head. Building fronts hide whoever is
behind them, column by column (a car on a cross street shows only in the gap between the
corner buildings); the truth says how much of each box shows.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np

from drivelake.sim import car_sprites
from drivelake.sim.network import EGO_LATERAL_M, ROAD_HALF_WIDTH_M
from drivelake.sim.path import Path
from drivelake.sim.world import HALT_BEFORE_LINE_M, Intersection, Motion, crossing_frame, halt_at

CAR_COLOURS_BGR: Final = ((40, 40, 160), (150, 150, 150), (30, 30, 30), (200, 200, 205),
                          (120, 60, 20), (40, 110, 40), (60, 60, 90))
CAR_LENGTH_M: Final = 4.4
PARKED_SPACING_M: Final = (25.0, 70.0)
PARKED_RIGHT_M: Final = ROAD_HALF_WIDTH_M + 1.3  # on the verge, right of the centre line
ONCOMING_GAP_S: Final = (6.0, 18.0)
CROSSING_SHARE: Final = 0.5
PEDESTRIAN_SHARE: Final = 0.6  # of halts at a crosswalk
CLEAR_OF_NODES_M: Final = 25.0
VIEW_RANGE_M: Final = 120.0


@dataclass(frozen=True)
class Mover:
    """A car or a pedestrian on a straight line while active (t0..t1): at constant speed from
    t0, or (with `accel_mps2`) standing until `go_s` and then pulling away to `speed_mps`."""

    kind: str  # car | pedestrian
    x0_m: float  # position at t0_s
    y0_m: float
    heading_rad: float
    speed_mps: float
    t0_s: float
    t1_s: float
    colour_bgr: tuple[int, int, int]
    accel_mps2: float = 0.0
    go_s: float = 0.0

    def travelled_m(self, t_s: float) -> float:
        if not self.accel_mps2:
            return (t_s - self.t0_s) * self.speed_mps
        tau = max(t_s - self.go_s, 0.0)
        ramp_s = self.speed_mps / self.accel_mps2
        if tau < ramp_s:
            return 0.5 * self.accel_mps2 * tau ** 2
        return 0.5 * self.accel_mps2 * ramp_s ** 2 + self.speed_mps * (tau - ramp_s)

    def at(self, t_s: float) -> tuple[float, float] | None:
        if not self.t0_s <= t_s <= self.t1_s:
            return None
        d = self.travelled_m(t_s)
        return (self.x0_m + d * math.cos(self.heading_rad),
                self.y0_m + d * math.sin(self.heading_rad))


@dataclass(frozen=True)
class Oncoming:
    """A car driving the route backwards in the other lane, from station s0 at t0."""

    s0_m: float
    t0_s: float
    speed_mps: float
    colour_bgr: tuple[int, int, int]

    def at(self, path: Path, t_s: float) -> tuple[float, float, float] | None:
        s = self.s0_m - (t_s - self.t0_s) * self.speed_mps
        if t_s < self.t0_s or s < 0:
            return None
        x, y, h = path.pose(s)
        left = 2 * EGO_LATERAL_M  # the other lane's centre, left of the ego line
        return (float(x[0] - left * math.sin(h[0])), float(y[0] + left * math.cos(h[0])),
                float(h[0] + math.pi))


def _colour(rng: np.random.Generator) -> tuple[int, int, int]:
    return CAR_COLOURS_BGR[int(rng.integers(0, len(CAR_COLOURS_BGR)))]


def _near_node(path: Path, s_m: float, nodes: np.ndarray) -> bool:
    if not len(nodes):
        return False
    x, y, _ = path.pose(s_m)
    return bool(np.hypot(nodes[:, 0] - x[0], nodes[:, 1] - y[0]).min() < CLEAR_OF_NODES_M)


@dataclass
class Traffic:
    parked: list[tuple[float, float, float, tuple[int, int, int]]]  # x, y, heading, colour
    movers: list[Mover]
    oncoming: list[Oncoming]


def plan_traffic(rng: np.random.Generator, motion: Motion) -> Traffic:
    path, duration_s = motion.path, float(motion.t_s[-1]) if motion.n_frames else 0.0
    nodes = np.array([x.node_xy for x in motion.intersections]).reshape(-1, 2)
    parked = []
    s = rng.uniform(*PARKED_SPACING_M)
    while s < float(motion.odometer_m[-1]) + VIEW_RANGE_M:
        straight = path.pose(s)[2][0] == path.pose(s + 6.0)[2][0]
        if straight and not _near_node(path, s, nodes):
            x, y, h = (float(v[0]) for v in path.pose(s))
            right = PARKED_RIGHT_M - EGO_LATERAL_M
            parked.append((x + right * math.sin(h), y - right * math.cos(h), h, _colour(rng)))
        s += rng.uniform(*PARKED_SPACING_M)
    oncoming, t = [], rng.uniform(0, ONCOMING_GAP_S[1])
    while t < duration_s:
        odo = float(np.interp(t, motion.t_s, motion.odometer_m))
        oncoming.append(Oncoming(odo + rng.uniform(60, VIEW_RANGE_M), t, rng.uniform(8, 13),
                                 _colour(rng)))
        t += rng.uniform(*ONCOMING_GAP_S)
    movers = []
    for x in motion.intersections:
        halt = halt_at(motion, x)
        movers += _crossing_car(rng, motion, x, halt)
        movers += _pedestrian(rng, motion, x, halt)
        movers += _lead_car(rng, motion, x, halt)
    return Traffic(parked, movers, oncoming)


LEAD_ACCEL_MPS2: Final = 2.0
LEAD_HEAD_START_S: Final = 0.8  # the lead car moves off this long before the ego does
LEAD_CLEARS_M: Final = 12.0


def _lead_car(rng: np.random.Generator, motion: Motion, x: Intersection,
              halt: tuple[int, int] | None) -> list[Mover]:
    """The car the ego waits behind: standing at the line, pulling away on green, gone once it
    is LEAD_CLEARS_M past the node (where it would turn out of the picture)."""
    if not (x.lead_gap_m and halt):
        return []
    station_m = x.stop_line_m - HALT_BEFORE_LINE_M - CAR_LENGTH_M / 2
    cx, cy = x.approach_point(station_m)
    go_s = float(motion.t_s[halt[1]]) - LEAD_HEAD_START_S
    gone_s = go_s + math.sqrt(2 * (x.centre_m + LEAD_CLEARS_M - station_m) / LEAD_ACCEL_MPS2)
    return [Mover("car", cx, cy, x.approach.heading0_rad, 12.0, 0.0, gone_s, _colour(rng),
                  LEAD_ACCEL_MPS2, go_s)]


def _crossing_car(rng: np.random.Generator, motion: Motion, x: Intersection,
                  halt: tuple[int, int] | None) -> list[Mover]:
    """A car along a cross arm, through the node while the ego waits or before it arrives."""
    side_arms = [h for h in x.arms_rad if abs(math.cos(h - x.approach.heading0_rad)) < 0.5]
    k = crossing_frame(motion, x.stop_line_m)
    if not side_arms or k >= motion.n_frames or rng.random() >= CROSSING_SHARE:
        return []
    if halt:
        t_pass = float(motion.t_s[halt[0]]
                       + rng.uniform(0.3, 0.8) * (halt[1] - halt[0]) / motion.fps)
    else:
        t_pass = float(motion.t_s[k]) - rng.uniform(2.5, 5.0)
    speed = rng.uniform(7.0, 12.0)
    arm = side_arms[int(rng.integers(0, len(side_arms)))]
    heading = arm + math.pi  # drives in toward the node along this arm, then on across
    lane = EGO_LATERAL_M  # in its own right-hand lane
    nx, ny = x.node_xy
    cx = nx + lane * math.sin(heading)
    cy = ny - lane * math.cos(heading)
    span_s = 60.0 / speed
    return [Mover("car", cx - span_s * speed * math.cos(heading),
                  cy - span_s * speed * math.sin(heading), heading, speed,
                  t_pass - span_s, t_pass + span_s, _colour(rng))]


def _pedestrian(rng: np.random.Generator, motion: Motion, x: Intersection,
                halt: tuple[int, int] | None) -> list[Mover]:
    """Someone walking over the crosswalk in front of the halted ego."""
    if not (x.crosswalk and halt) or rng.random() >= PEDESTRIAN_SHARE:
        return []
    duration_s = (halt[1] - halt[0]) / motion.fps
    speed = 2 * ROAD_HALF_WIDTH_M / max(duration_s, 1.0) + 0.6
    station = x.centre_m - ROAD_HALF_WIDTH_M - 1.7  # the crosswalk's middle
    direction = 1.0 if rng.random() < 0.5 else -1.0  # walking to the ego's right or left
    curb_m = ROAD_HALF_WIDTH_M + 1.0  # start on the curb it walks away from
    sx, sy = x.approach_point(station, (-curb_m if direction > 0 else curb_m) - EGO_LATERAL_M)
    heading = x.approach.heading0_rad - direction * math.pi / 2
    t0 = float(motion.t_s[halt[0]])
    return [Mover("pedestrian", sx, sy, heading, speed, t0, t0 + duration_s + 4.0,
                  ((90, 60, 40), (40, 40, 120), (60, 100, 60))[int(rng.integers(0, 3))])]


# -- drawing -----------------------------------------------------------------------------------

def _corners(cx: float, cy: float, heading: float, length: float, width: float,
             offset_m: float = 0.0) -> np.ndarray:
    """(4, 2) footprint corners of a box centred `offset_m` ahead of (cx, cy)."""
    f = np.array([math.cos(heading), math.sin(heading)])
    r = np.array([math.sin(heading), -math.cos(heading)])
    c = np.array([cx, cy]) + offset_m * f
    return np.array([c + f * length / 2 + r * width / 2, c + f * length / 2 - r * width / 2,
                     c - f * length / 2 - r * width / 2, c - f * length / 2 + r * width / 2])


def draw_box(frame: np.ndarray, camera, pose, footprint: np.ndarray, z0_m: float, z1_m: float,
             colour: tuple[int, int, int]) -> None:
    """An upright box seen from `pose`: its top and its faces toward the camera, shaded."""
    pts = []
    for height in (z0_m, z1_m):
        u, v, z = camera.project(pose, (footprint[:, 0], footprint[:, 1]), height)
        if not np.all(z > 0.5):
            return
        pts.append(np.stack([u, v], 1))
    low, high = pts
    cam_xy = np.array(pose[:2])
    centre = footprint.mean(axis=0)
    faces = []
    for i in range(4):
        j = (i + 1) % 4
        mid = (footprint[i] + footprint[j]) / 2
        normal = mid - centre
        if np.dot(normal, cam_xy - mid) <= 0:
            continue
        shade = 0.55 + 0.35 * abs(normal[0]) / (np.linalg.norm(normal) + 1e-9)
        faces.append((np.array([low[i], low[j], high[j], high[i]]), shade))
    for quad, shade in faces:
        cv2.fillConvexPoly(frame, np.round(quad * 4).astype(np.int32),
                           tuple(int(c * shade) for c in colour), cv2.LINE_AA, shift=2)
    if z1_m < camera.height_m:
        cv2.fillConvexPoly(frame, np.round(high * 4).astype(np.int32),
                           tuple(min(255, int(c * 1.05)) for c in colour), cv2.LINE_AA, shift=2)


Part = tuple[np.ndarray, float, float]  # footprint corners, bottom and top in metres


def _car_parts(cx: float, cy: float, heading: float) -> list[Part]:
    """(footprint, bottom, top) of a car's wheels, body and glass, as drawn."""
    return [*((_corners(cx, cy, heading, 0.7, 1.85, along), 0.0, 0.65) for along in (1.35, -1.35)),
            (_corners(cx, cy, heading, CAR_LENGTH_M, 1.8), 0.3, 1.0),
            (_corners(cx, cy, heading, 2.3, 1.6, -0.3), 1.0, 1.45)]


def _pedestrian_parts(cx: float, cy: float, heading: float) -> list[Part]:
    """(footprint, bottom, top) of a pedestrian's legs, body and head (its bounding box)."""
    return [(_corners(cx, cy, heading, 0.3, 0.4), 0.0, 0.85),
            (_corners(cx, cy, heading, 0.3, 0.5), 0.85, 1.5),
            (_corners(cx, cy, heading, 0.22, 0.22), 1.51, 1.73)]


def _drawn_box(camera, pose, parts: list[Part]) -> tuple[float, float, float, float] | None:
    """The pixel box (x0, y0, x1, y1, unclipped) of the parts wholly in front of the camera."""
    us, vs = [], []
    for footprint, bottom_m, top_m in parts:
        projected = [camera.project(pose, (footprint[:, 0], footprint[:, 1]), z_m)
                     for z_m in (bottom_m, top_m)]
        if all(np.all(z > 0.5) for _u, _v, z in projected):
            for u, v, _z in projected:
                us += u.tolist()
                vs += v.tolist()
    return (min(us), min(vs), max(us), max(vs)) if us else None


MAX_STRETCH: Final = 1.3  # a photograph is widened at most this much past its own aspect
LAMP_ROW: Final = 0.5  # of a car photograph's height from its top: where its lamps sit
LAMP_INSET: Final = 0.14  # of its width, from either side: the lamps' centres
LAMP_RADIUS: Final = 0.05  # of its width
HEAD_LAMP_BGR: Final = (235, 245, 255)
TAIL_LAMP_BGR: Final = (40, 40, 235)


def _car_box(parts_box: tuple[float, float, float, float], colour: tuple[int, int, int]
             ) -> tuple[float, float, float, float]:
    """Where a car's photograph goes: its parts' box, narrowed about its middle where that box
    is more than MAX_STRETCH times wider than the photograph's aspect (a car seen from the
    side is a rear view stretched 3-4 times, which the detector reads as two cars or none)."""
    x0, y0, x1, y1 = parts_box
    photo = car_sprites.coloured(colour)
    widest = (y1 - y0) * photo.shape[1] / photo.shape[0] * MAX_STRETCH
    if x1 - x0 <= widest:
        return parts_box
    middle = (x0 + x1) / 2
    return middle - widest / 2, y0, middle + widest / 2, y1


def draw_car(frame: np.ndarray, camera, pose, cx: float, cy: float, heading: float,
             colour: tuple[int, int, int], shown_columns: np.ndarray | None = None) -> None:
    """The car's photograph over its parts' box (see `_car_box`), mirrored when the camera is
    on its right, left out of the columns not in `shown_columns` (bool per frame column)."""
    box = _drawn_box(camera, pose, _car_parts(cx, cy, heading))
    if box is None:
        return
    car_sprites.paste(frame, _car_box(box, colour), car_sprites.coloured(colour),
                      mirrored=_seen_from_right(pose, cx, cy, heading),
                      shown_columns=shown_columns)


def _seen_from_right(pose, cx: float, cy: float, heading: float) -> bool:
    """Whether the camera is on the car's right (its photograph is then drawn mirrored)."""
    return ((pose[0] - cx) * math.sin(heading) - (pose[1] - cy) * math.cos(heading)) > 0


def draw_pedestrian(frame: np.ndarray, camera, pose, cx: float, cy: float, heading: float,
                    colour: tuple[int, int, int]) -> None:
    legs, body, _head = _pedestrian_parts(cx, cy, heading)
    draw_box(frame, camera, pose, *legs, (50, 45, 40))
    draw_box(frame, camera, pose, *body, colour)
    u, v, z = camera.project(pose, (cx, cy), 1.62)
    if z > 0.5:
        cv2.circle(frame, (int(u), int(v)), max(1, int(camera.focal_px * 0.11 / z)),
                   (120, 150, 190), -1, cv2.LINE_AA)


def _ahead(pose, traffic: Traffic, path: Path, t_s: float) -> list[tuple]:
    """(distance, user id, kind, x, y, heading, colour) of everyone ahead within range at
    `t_s`, far to near. Ids are stable over the drive: parked-N, mover-N, oncoming-N."""
    px, py = pose[0], pose[1]
    items = [(f"parked-{i}", "car", x, y, h, c) for i, (x, y, h, c) in enumerate(traffic.parked)]
    for i, m in enumerate(traffic.movers):
        at = m.at(t_s)
        if at:
            items.append((f"mover-{i}", m.kind, at[0], at[1], m.heading_rad, m.colour_bgr))
    for i, o in enumerate(traffic.oncoming):
        at = o.at(path, t_s)
        if at:
            items.append((f"oncoming-{i}", "car", at[0], at[1], at[2], o.colour_bgr))
    ahead = [(math.hypot(x - px, y - py), uid, kind, x, y, h, c) for uid, kind, x, y, h, c in items
             if (x - px) * math.cos(pose[2]) + (y - py) * math.sin(pose[2]) > 1.0
             and math.hypot(x - px, y - py) < VIEW_RANGE_M]
    return sorted(ahead, key=lambda a: -a[0])


@dataclass(frozen=True)
class Seen:
    """A road user in view: its drawn box (pixels, unclipped) and, per frame column, whether
    no building front stands between it and the camera there."""

    uid: str
    kind: str
    x_m: float
    y_m: float
    heading_rad: float
    colour_bgr: tuple[int, int, int]
    box: tuple[float, float, float, float]
    shown: np.ndarray


def _seen(camera, pose, traffic: Traffic, path: Path, t_s: float,
          wall_depth: np.ndarray | None) -> list[Seen]:
    """Everyone ahead whose box shows in some column not behind a building front (far to
    near). `wall_depth`: the forward distance of the nearest front per column (None: none)."""
    out = []
    forward = np.array([math.cos(pose[2]), math.sin(pose[2])])
    for _d, uid, kind, x, y, h, c in _ahead(pose, traffic, path, t_s):
        box = _drawn_box(camera, pose, (_car_parts if kind == "car" else _pedestrian_parts)(
            x, y, h))
        if box is None:
            continue
        if kind == "car":
            box = _car_box(box, c)
        depth_m = float(np.dot((x - pose[0], y - pose[1]), forward))
        shown = (np.ones(camera.width_px, bool) if wall_depth is None
                 else wall_depth > depth_m)
        c0, c1 = _columns(box, camera.width_px)
        centre = int(np.clip((box[0] + box[2]) / 2, 0, camera.width_px - 1))
        if c1 > c0 and (shown[c0:c1].any() if kind == "car" else shown[centre]):
            out.append(Seen(uid, kind, x, y, h, c, box, shown))
    return out


def _columns(box: tuple[float, float, float, float], width_px: int) -> tuple[int, int]:
    return max(0, int(math.floor(box[0]))), min(width_px, int(math.ceil(box[2])))


def draw_traffic(frame: np.ndarray, camera, pose, traffic: Traffic, path: Path, t_s: float,
                 wall_depth: np.ndarray | None = None) -> None:
    """Everyone within range and not behind a building, far to near."""
    for u in _seen(camera, pose, traffic, path, t_s, wall_depth):
        if u.kind == "car":
            draw_car(frame, camera, pose, u.x_m, u.y_m, u.heading_rad, u.colour_bgr, u.shown)
        else:
            draw_pedestrian(frame, camera, pose, u.x_m, u.y_m, u.heading_rad, u.colour_bgr)


def _drawn_pixels(camera, pose, u: Seen) -> tuple[np.ndarray, float]:
    """The pixels above the hood a road user is drawn on (bool, rows to the hood row), and
    how many pixels the whole of it would cover in an unbounded image: a car's photograph is
    drawn where it is opaque and no building stands in front (`Seen.shown`), a pedestrian's
    box whole."""
    h, w = camera.hood_row_px, camera.width_px
    mask = np.zeros((h, w), bool)
    x0, y0, x1, y1 = u.box
    if u.kind != "car":
        c0, c1 = _columns(u.box, w)
        mask[max(0, int(math.floor(y0))):min(h, int(math.ceil(y1))), c0:c1] = True
        return mask, (x1 - x0) * (y1 - y0)
    photo = car_sprites.coloured(u.colour_bgr)
    at = car_sprites.placed(u.box, photo, _seen_from_right(pose, u.x_m, u.y_m, u.heading_rad),
                            (h, w))
    if at is not None:
        (cx0, cy0, cx1, cy1), part = at
        mask[cy0:cy1, cx0:cx1] = ((part[..., 3] >= car_sprites.SHOWN_ALPHA)
                                  & u.shown[None, cx0:cx1])
    return mask, car_sprites.opaque_share(photo) * (x1 - x0) * (y1 - y0)


def _visible_users(camera, pose, traffic: Traffic, path: Path, t_s: float,
                   wall_depth: np.ndarray | None
                   ) -> Iterator[tuple[Seen, np.ndarray, np.ndarray, float]]:
    """Near to far, each road user drawn at `t_s`: the pixels above the hood it is drawn on,
    those of them no nearer road user covers, and its whole size in pixels (`_drawn_pixels`)."""
    covered = np.zeros((camera.hood_row_px, camera.width_px), bool)
    for u in reversed(_seen(camera, pose, traffic, path, t_s, wall_depth)):
        drawn, whole_px = _drawn_pixels(camera, pose, u)
        yield u, drawn, drawn & ~covered, whole_px
        covered |= drawn


def road_user_boxes(camera, pose, traffic: Traffic, path: Path, t_s: float,
                    wall_depth: np.ndarray | None = None
                    ) -> list[tuple[str, str, tuple[float, float, float, float], float]]:
    """(user id, kind, box, visible share) of each road user drawn at `t_s`. The box bounds the
    pixels it is drawn on above the hood (`_drawn_pixels`: a car's opaque photograph, in the
    columns no building hides). The visible share is the part of the whole road user that
    shows: drawn in the frame and not behind a nearer road user. A car passing beside the
    camera, of which the frame holds a corner, shows a small share; so does one behind
    another or mostly under the hood."""
    out = []
    for u, drawn, visible, whole_px in _visible_users(camera, pose, traffic, path, t_s,
                                                      wall_depth):
        rows, cols = np.nonzero(drawn)
        if not rows.size or whole_px <= 0:
            continue
        share = min(1.0, float(visible.sum()) / whole_px)
        out.append((u.uid, u.kind, (float(cols.min()), float(rows.min()), float(cols.max() + 1),
                                    float(rows.max() + 1)), share))
    return out


def draw_car_lamps(frame: np.ndarray, camera, pose, traffic: Traffic, path: Path, t_s: float,
                   wall_depth: np.ndarray | None = None) -> None:
    """The lit lamps of the cars on the move, as drivers have them at dusk and night (parked
    cars stay dark): two white headlamps where the camera sees a car's front, two red tail
    lamps where it sees its back, at the photograph's lamp row, drawn over the car's visible
    pixels only. Called after the scene's lighting: a lamp gives its own light."""
    for u, _drawn, visible, _whole in _visible_users(camera, pose, traffic, path, t_s,
                                                     wall_depth):
        if u.kind != "car" or u.uid.startswith("parked-") or not visible.any():
            continue
        x0, y0, x1, y1 = u.box
        width = x1 - x0
        facing = ((pose[0] - u.x_m) * math.cos(u.heading_rad)
                  + (pose[1] - u.y_m) * math.sin(u.heading_rad)) > 0
        lamps = np.zeros(visible.shape, np.uint8)
        row = int(round(y0 + LAMP_ROW * (y1 - y0)))
        for centre in (x0 + LAMP_INSET * width, x1 - LAMP_INSET * width):
            cv2.circle(lamps, (int(round(centre)), row), max(1, round(LAMP_RADIUS * width)),
                       255, -1, cv2.LINE_AA)
        lamps[~visible] = 0
        rows, cols = np.nonzero(lamps)
        if not rows.size:
            continue
        at = np.s_[rows.min():rows.max() + 1, cols.min():cols.max() + 1]  # blend there only
        alpha = lamps[at].astype(np.float32)[..., None] / 255.0
        lit = np.array(HEAD_LAMP_BGR if facing else TAIL_LAMP_BGR, np.float32)
        frame[at] = (frame[at] * (1.0 - alpha) + lit * alpha).astype(np.uint8)
