"""What stands and lies around a drive's route, in world coordinates, built once per drive.

- streets: the route's own pieces, plus every arm of every intersection as a straight
  60 m stub from its node (so a junction's whole surface is road);
- building fronts (2D wall segments) 9 m either side of the route and of the arms the route does
  not take, kept off every street corridor and out of each junction's corners;
- poles along the route; the stop sign and signal heads of each intersection.
Sizes follow US practice (MUTCD-like): 3.6 m lanes, 75 cm stop signs on 2.1 m posts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from drivelake.sim.network import EGO_LATERAL_M, ROAD_HALF_WIDTH_M
from drivelake.sim.path import Path, Piece
from drivelake.sim.world import Intersection

ARM_LENGTH_M: Final = 60.0
FACADE_OFFSET_M: Final = 9.0  # building fronts this far either side of a street's centre line
FACADE_MAX_HEIGHT_M: Final = 14.0
BUILDING_LENGTH_M: Final = 14.0
ARC_WALL_STEP_M: Final = 3.0
CORNER_CLEAR_M: Final = 13.5  # no building front closer than this to a node
ARM_WALL_START_M: Final = 10.0
POLE_SPACING_M: Final = 18.0
POLE_OFFSET_M: Final = 5.5
STOP_SIGN_LATERAL_M: Final = 4.6  # right of the approach street's centre line
STOP_SIGN_BEFORE_LINE_M: Final = 0.3
BUILDING_GAP_SHARE: Final = 0.15


@dataclass(frozen=True)
class Walls:
    """Building fronts: segment starts `a_xy` and vectors `e_xy`, with per-front looks."""

    a_xy: np.ndarray  # (n, 2)
    e_xy: np.ndarray  # (n, 2)
    u0_m: np.ndarray  # texture coordinate along the front at its start
    height_m: np.ndarray
    tone_bgr: np.ndarray  # (n, 3) float32

    @property
    def mid_xy(self) -> np.ndarray:
        return self.a_xy + self.e_xy / 2


def arm_piece(x: Intersection, heading_rad: float) -> Piece:
    """A straight whose ego line is the arm's centre line, starting at the node's far edge."""
    nx, ny = x.node_xy
    start = -ROAD_HALF_WIDTH_M
    return Piece(start, ARM_LENGTH_M - start, nx + start * math.cos(heading_rad),
                 ny + start * math.sin(heading_rad), heading_rad)


def _used(x: Intersection, heading_rad: float, exit_heading_rad: float) -> bool:
    """Whether the route itself runs along this arm (the approach, or the one it leaves by)."""
    back = x.approach.heading0_rad + math.pi
    for used in (back, exit_heading_rad):
        if abs((heading_rad - used + math.pi) % (2 * math.pi) - math.pi) < 1e-6:
            return True
    return False


def route_lateral_m(path: Path, xy: np.ndarray) -> np.ndarray:
    """|distance| of points from the route's street centre line (inf where no piece covers)."""
    best = np.full(len(xy), np.inf)
    for piece in path.pieces:
        s, n = piece.local(xy[:, 0], xy[:, 1])
        inside = (s >= piece.s0_m) & (s <= piece.s1_m)
        best = np.where(inside, np.minimum(best, np.abs(EGO_LATERAL_M - n)), best)
    return best


class Layout:
    def __init__(self, path: Path, intersections: list[Intersection], rng: np.random.Generator):
        self.path = path
        self.intersections = intersections
        self.nodes_xy = np.array([x.node_xy for x in intersections]).reshape(-1, 2)
        self.arms: list[tuple[Intersection, Piece, bool]] = []
        for x in intersections:
            exit_h = x.approach.heading0_rad + math.radians(x.turn_deg)
            for h in x.arms_rad:
                self.arms.append((x, arm_piece(x, h), _used(x, h, exit_h)))
        self._heights = rng.uniform(4.0, FACADE_MAX_HEIGHT_M, 512)
        self._tones = rng.uniform(70, 170, (512, 3)).astype(np.float32)
        self._gaps = rng.random(512) < BUILDING_GAP_SHARE
        self.walls = self._walls()
        self.poles_xy = self._poles()

    def _corridor_lateral_m(self, xy: np.ndarray) -> np.ndarray:
        """Distance of points from the nearest street centre line (route or arm)."""
        best = route_lateral_m(self.path, xy)
        for _x, arm, _used_arm in self.arms:
            s, n = arm.local(xy[:, 0], xy[:, 1])
            inside = (s >= arm.s0_m) & (s <= arm.s1_m)
            best = np.where(inside, np.minimum(best, np.abs(n)), best)
        return best

    def _keep(self, xy: np.ndarray, clearance_m: float) -> np.ndarray:
        keep = self._corridor_lateral_m(xy) >= clearance_m
        if len(self.nodes_xy):
            d = np.linalg.norm(xy[:, None, :] - self.nodes_xy[None], axis=2).min(axis=1)
            keep &= d >= CORNER_CLEAR_M
        return keep

    def _fronts_along(self, piece: Piece, lo_m: float, hi_m: float, lateral_left_m: float,
                      side: int) -> list[tuple[np.ndarray, np.ndarray, float, int]]:
        step = BUILDING_LENGTH_M if piece.curvature_per_m == 0 else ARC_WALL_STEP_M
        stations = np.arange(math.floor(lo_m / step) * step, hi_m + step, step)
        stations = np.clip(stations, lo_m, hi_m)
        x, y, h = piece.pose(stations)
        px, py = x - lateral_left_m * np.sin(h), y + lateral_left_m * np.cos(h)
        out = []
        for k in range(len(stations) - 1):
            if stations[k + 1] - stations[k] < 0.5:
                continue
            a = np.array([px[k], py[k]])
            e = np.array([px[k + 1] - px[k], py[k + 1] - py[k]])
            building = (int(math.floor(stations[k] / BUILDING_LENGTH_M)) * 2 + side) % 512
            out.append((a, e, float(stations[k]), building))
        return out

    def _walls(self) -> Walls:
        fronts = []
        for piece in self.path.pieces:
            for side, lateral in ((0, EGO_LATERAL_M + FACADE_OFFSET_M),
                                  (1, EGO_LATERAL_M - FACADE_OFFSET_M)):
                fronts += self._fronts_along(piece, piece.s0_m, piece.s1_m, lateral, side)
        for _x, arm, used in self.arms:
            if not used:
                for side, lateral in ((0, FACADE_OFFSET_M), (1, -FACADE_OFFSET_M)):
                    fronts += self._fronts_along(arm, ARM_WALL_START_M, arm.s1_m, lateral, side)
        fronts = [f for f in fronts if not self._gaps[f[3]]]
        if not fronts:
            empty = np.zeros((0, 2))
            return Walls(empty, empty, np.zeros(0), np.zeros(0), np.zeros((0, 3), np.float32))
        a = np.array([f[0] for f in fronts])
        e = np.array([f[1] for f in fronts])
        keep = self._keep(a + e / 2, FACADE_OFFSET_M - 0.1)
        building = np.array([f[3] for f in fronts])[keep]
        return Walls(a[keep], e[keep], np.array([f[2] for f in fronts])[keep],
                     self._heights[building], self._tones[building])

    def _poles(self) -> np.ndarray:
        points = []
        for piece in self.path.pieces:
            first = math.ceil(piece.s0_m / POLE_SPACING_M) * POLE_SPACING_M
            stations = np.arange(first, piece.s1_m, POLE_SPACING_M)
            x, y, h = piece.pose(stations)
            for lateral in (EGO_LATERAL_M + POLE_OFFSET_M, EGO_LATERAL_M - POLE_OFFSET_M):
                points.append(np.stack([x - lateral * np.sin(h), y + lateral * np.cos(h)], 1))
        xy = np.concatenate(points) if points else np.zeros((0, 2))
        return xy[self._keep(xy, POLE_OFFSET_M - 0.1)] if len(xy) else xy


def stop_sign_xy(x: Intersection) -> tuple[float, float]:
    return x.approach_point(x.stop_line_m - STOP_SIGN_BEFORE_LINE_M,
                            STOP_SIGN_LATERAL_M - EGO_LATERAL_M)


def signal_stations(x: Intersection) -> tuple[float, ...]:
    """Approach stations of the signal heads: the planned arrays, else one over the centre."""
    return x.arrays_m or (x.centre_m,)


def signal_xys(x: Intersection) -> list[tuple[float, float]]:
    """Signal heads over the ego's approach lane, one per array station."""
    return [x.approach_point(a) for a in signal_stations(x)]
