"""Plan a drive's road network: the ego route through 4-way, T and Y intersections.

The route is built leg by leg. Each intersection is decided first (manoeuvre, then a kind that
allows it), then its geometry: the node (where the street centre lines meet) lies
`node_ahead_m` along the approach; a turn is an exact circular arc tangent to the approach lane
and to the exit lane (piecemeal: two half arcs with a short creep between), so the ego ends in
the right lane of the exit street; the stop line lies
across the approach lane before the node and before the turn begins. Between intersections a
leg may bend gently (a road curve that must not read as a turn). The net heading stays within
90 deg of the start, so the route never runs back over itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from drivelake.sim.path import Path, PathBuilder, Piece
from drivelake.sim.presets import Preset

EGO_LATERAL_M: Final = 1.8  # the ego drives this far right of the street centre line
ROAD_HALF_WIDTH_M: Final = 3.6
LINE_SETBACK_M: Final = (2.4, 6.4)  # stop line this far before the cross street's edge
LINE_BEFORE_TURN_M: Final = 0.5  # and at least this far before the turn's arc begins
RIGHT_RADIUS_M: Final = (6.0, 9.0)  # the ego's turning radius
LEFT_RADIUS_M: Final = (9.0, 13.0)
Y_RADIUS_M: Final = (30.0, 45.0)
Y_BRANCH_DEG: Final = (28.0, 40.0)
CURVE_RADIUS_M: Final = (220.0, 400.0)
CURVE_DEG: Final = (8.0, 20.0)
PIECEMEAL_PAUSE_M: Final = (3.0, 6.0)
EXIT_CLEAR_M: Final = 15.0  # straight driven past a node before the next leg starts
MIN_APPROACH_M: Final = 60.0  # straight approach before any node


@dataclass(frozen=True)
class Junction:
    """Where an intersection lies and how the ego passes it (all stations are odometers)."""

    kind: str  # 4way | T | Y
    maneuver: str  # left | right | straight
    approach: Piece  # the straight approach line of the ego, extended through the node
    node_station_m: float  # approach station of the node
    stop_line_m: float
    arms_rad: tuple[float, ...]  # world headings of the streets leaving the node
    turn_start_m: float | None = None
    turn_end_m: float | None = None
    turn_deg: float = 0.0  # heading change, + = left
    turn_radius_m: float | None = None
    pause_m: tuple[float, float] | None = None  # piecemeal turns: the straight between halves


def _choose_maneuver(rng: np.random.Generator, preset: Preset) -> str:
    return str(rng.choice(("left", "right", "straight"), p=preset.maneuver_weights))


def _choose_kind(rng: np.random.Generator, maneuver: str) -> tuple[str, str]:
    """(kind, how the ego meets it): a T is met on its stem (must turn) or along its bar."""
    if maneuver == "straight":
        return ("4way", "") if rng.random() < 0.75 else ("T", "bar")
    pick = rng.random()
    if pick < 0.6:
        return "4way", ""
    if pick < 0.8:
        return "T", "stem"
    if pick < 0.9:
        return "T", "bar"
    return "Y", ""


def _arms(kind: str, how: str, heading_rad: float, maneuver: str, y_branch_rad: float,
          rng: np.random.Generator) -> tuple[float, ...]:
    back, half = heading_rad + math.pi, math.pi / 2
    if kind == "4way":
        return (back, heading_rad, heading_rad + half, heading_rad - half)
    if kind == "Y":
        return (back, heading_rad + y_branch_rad, heading_rad - y_branch_rad)
    if how == "stem":
        return (back, heading_rad + half, heading_rad - half)
    side = {"left": 1, "right": -1}.get(maneuver) or (1 if rng.random() < 0.5 else -1)
    return (back, heading_rad, heading_rad + side * half)


def _turn_start(node_station_m: float, turn_rad: float, radius_m: float, pause_m: float) -> float:
    """Approach station where a turn must begin so that it ends in the exit street's lane.

    The turn is two arcs of `radius_m`, each half the heading change, with `pause_m` of straight
    between them (0: one arc tangent to both lanes). In approach coordinates the ego line is
    lateral 0 and the node EGO_LATERAL_M to its left; the exit lane runs from the node at
    `turn_rad`, EGO_LATERAL_M right of the exit street's centre. Moving the start along the
    approach moves the end sideways to the exit lane by sin(turn) per metre, so one step solves it.
    """
    builder = PathBuilder(heading0_rad=0.0)
    curvature = math.copysign(1.0 / radius_m, turn_rad)
    builder.add(radius_m * abs(turn_rad) / 2, curvature)
    builder.add(pause_m)
    builder.add(radius_m * abs(turn_rad) / 2, curvature)
    end = builder.last_line()
    ux, uy = math.cos(turn_rad), math.sin(turn_rad)
    lane_x = node_station_m + EGO_LATERAL_M * uy
    lane_y = EGO_LATERAL_M - EGO_LATERAL_M * ux
    left_of_lane = ux * (end.y0_m - lane_y) - uy * (end.x0_m - lane_x)
    return left_of_lane / uy


def _junction(rng: np.random.Generator, builder: PathBuilder, preset: Preset,
              net_heading_rad: float) -> Junction:
    """Decide the next intersection and drive the path through it."""
    maneuver = _choose_maneuver(rng, preset)
    kind, how = _choose_kind(rng, maneuver)
    if kind == "T" and how == "stem" and maneuver == "straight":
        maneuver = "left"
    y_branch = math.radians(rng.uniform(*Y_BRANCH_DEG))
    turn = {"left": 1.0, "right": -1.0, "straight": 0.0}[maneuver] * (
        y_branch if kind == "Y" else math.pi / 2)
    if abs(net_heading_rad + turn) > math.pi / 2 + 1e-6:  # would head back: turn the other way
        turn, maneuver = -turn, {"left": "right", "right": "left"}[maneuver]
    approach = builder.last_line()
    node_m = builder.station_m + MIN_APPROACH_M + rng.uniform(0.0, 20.0)
    arms = _arms(kind, how, approach.heading0_rad, maneuver, y_branch, rng)
    line_m = node_m - ROAD_HALF_WIDTH_M - rng.uniform(*LINE_SETBACK_M)
    if turn == 0.0:
        builder.add(node_m + EXIT_CLEAR_M - builder.station_m)
        return Junction(kind, maneuver, approach, node_m, line_m, arms)
    radius_m = rng.uniform(*(Y_RADIUS_M if kind == "Y" else
                             LEFT_RADIUS_M if turn > 0 else RIGHT_RADIUS_M))
    pause_m = (rng.uniform(*PIECEMEAL_PAUSE_M)
               if kind != "Y" and rng.random() < preset.piecemeal_share else 0.0)
    start_m = _turn_start(node_m, turn, radius_m, pause_m)
    line_m = min(line_m, start_m - LINE_BEFORE_TURN_M)
    builder.add(start_m - builder.station_m)
    half_m, curvature = radius_m * abs(turn) / 2, math.copysign(1.0 / radius_m, turn)
    builder.add(half_m, curvature)
    builder.add(pause_m)
    builder.add(half_m, curvature)
    builder.add(EXIT_CLEAR_M)
    pause = (start_m + half_m, start_m + half_m + pause_m) if pause_m else None
    return Junction(kind, maneuver, approach, node_m, line_m, arms, start_m,
                    start_m + 2 * half_m + pause_m, math.degrees(turn), radius_m, pause)


def _leg(rng: np.random.Generator, builder: PathBuilder, preset: Preset,
         net_heading_rad: float) -> float:
    """Drive between intersections: straight, or (preset.curve_share of legs) one gentle bend
    back toward the start heading. Returns the bend's heading change."""
    gap_m = rng.uniform(*preset.spacing_m) - MIN_APPROACH_M - 2 * EXIT_CLEAR_M
    if rng.random() >= preset.curve_share:
        builder.add(max(gap_m, 0.0))
        return 0.0
    side = (-math.copysign(1.0, net_heading_rad) if net_heading_rad
            else (1 if rng.random() < 0.5 else -1))
    bend = side * math.radians(rng.uniform(*CURVE_DEG))
    radius_m = rng.uniform(*CURVE_RADIUS_M)
    builder.add(10.0)
    builder.add(radius_m * abs(bend), math.copysign(1.0 / radius_m, bend))
    return bend


def plan_network(rng: np.random.Generator, length_m: float,
                 preset: Preset) -> tuple[Path, list[Junction]]:
    """The route and its intersections for a drive of about `length_m` metres."""
    builder = PathBuilder()
    junctions: list[Junction] = []
    net = 0.0
    builder.add(rng.uniform(0.0, 40.0))
    while builder.station_m < length_m:
        junction = _junction(rng, builder, preset, net)
        junctions.append(junction)
        net += math.radians(junction.turn_deg)
        net += _leg(rng, builder, preset, net)
    builder.add(200.0)  # run-out beyond the last intersection
    return builder.build(), junctions
