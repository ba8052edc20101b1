"""The ego's route as a chain of straight pieces and exact circular arcs in a local metric frame.

Coordinates: x east-ish, y north-ish (metres, the drive's local frame); heading counter-
clockwise from +x in radians, so a left turn raises it. Stations are the ego's odometer.
Each piece maps odometer -> pose, and any ground point -> (station, lateral left of the ego
line), so the renderer paints lane lines and the truth measures turns in the same geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _wrap(angle_rad: np.ndarray) -> np.ndarray:
    return (angle_rad + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Piece:
    """A straight (curvature 0) or an arc of constant curvature (1/m, + = left)."""

    s0_m: float
    length_m: float
    x0_m: float
    y0_m: float
    heading0_rad: float
    curvature_per_m: float = 0.0

    @property
    def s1_m(self) -> float:
        return self.s0_m + self.length_m

    @property
    def heading1_rad(self) -> float:
        return self.heading0_rad + self.curvature_per_m * self.length_m

    def _centre(self) -> tuple[float, float]:
        r = 1.0 / self.curvature_per_m
        return (self.x0_m - r * math.sin(self.heading0_rad),
                self.y0_m + r * math.cos(self.heading0_rad))

    def pose(self, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) of the ego line at odometer `s_m` (extrapolated past the ends)."""
        d = np.asarray(s_m, dtype=float) - self.s0_m
        h0, k = self.heading0_rad, self.curvature_per_m
        if k == 0.0:
            return (self.x0_m + d * math.cos(h0), self.y0_m + d * math.sin(h0),
                    np.full(np.shape(d), h0))
        h = h0 + k * d
        return (self.x0_m + (np.sin(h) - math.sin(h0)) / k,
                self.y0_m - (np.cos(h) - math.cos(h0)) / k, h)

    def local(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(station, lateral left of the ego line) of ground points, in this piece's geometry."""
        h0, k = self.heading0_rad, self.curvature_per_m
        if k == 0.0:
            dx, dy = x_m - self.x0_m, y_m - self.y0_m
            return (self.s0_m + dx * math.cos(h0) + dy * math.sin(h0),
                    -dx * math.sin(h0) + dy * math.cos(h0))
        cx, cy = self._centre()
        radius_m, side = 1.0 / abs(k), math.copysign(1.0, k)
        theta0 = math.atan2(self.y0_m - cy, self.x0_m - cx)
        theta = np.arctan2(y_m - cy, x_m - cx)
        r = np.hypot(x_m - cx, y_m - cy)
        return self.s0_m + radius_m * _wrap(side * (theta - theta0)), side * (radius_m - r)

    def extended(self, s0_m: float, length_m: float) -> Piece:
        """The same line or circle, starting at station `s0_m` (before or after this start)."""
        x, y, h = self.pose(np.array(s0_m))
        return Piece(s0_m, length_m, float(x), float(y), float(h), self.curvature_per_m)


@dataclass(frozen=True)
class Path:
    pieces: tuple[Piece, ...]

    @property
    def length_m(self) -> float:
        return self.pieces[-1].s1_m

    def pose(self, s_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) at each odometer value (clamped to the path's ends)."""
        s = np.atleast_1d(np.asarray(s_m, dtype=float))
        starts = np.array([p.s0_m for p in self.pieces])
        which = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(self.pieces) - 1)
        x, y, h = np.empty_like(s), np.empty_like(s), np.empty_like(s)
        for i in np.unique(which):
            sel = which == i
            x[sel], y[sel], h[sel] = self.pieces[i].pose(s[sel])
        return x, y, h

    def near(self, lo_m: float, hi_m: float) -> list[Piece]:
        return [p for p in self.pieces if p.s1_m >= lo_m and p.s0_m <= hi_m]


class PathBuilder:
    """Append straights and arcs end to end, each starting where the last one ended."""

    def __init__(self, heading0_rad: float = math.pi / 2):
        self._pieces: list[Piece] = []
        self._end = (0.0, 0.0, 0.0, heading0_rad)  # station, x, y, heading

    @property
    def station_m(self) -> float:
        return self._end[0]

    @property
    def heading_rad(self) -> float:
        return self._end[3]

    def last_line(self) -> Piece:
        """A unit straight along the current heading from the current end."""
        s, x, y, h = self._end
        return Piece(s, 1.0, x, y, h)

    def add(self, length_m: float, curvature_per_m: float = 0.0) -> Piece:
        s, x, y, h = self._end
        piece = Piece(s, length_m, x, y, h, curvature_per_m)
        px, py, ph = piece.pose(np.array(piece.s1_m))
        self._end = (piece.s1_m, float(px), float(py), float(ph))
        if length_m > 0:
            self._pieces.append(piece)
        return piece

    def build(self) -> Path:
        return Path(tuple(self._pieces))
