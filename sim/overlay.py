"""Burn a dashcam-style overlay (date-time and speed) into simulated frames.

The format varies by camera style so that ingest is exercised on more than one layout: date
order, 12/24 h clock and speed unit. The speed shown updates once per overlay second with a
lag behind the true speed, as real dashcams fed from OBD2 do.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np

FONT: Final = cv2.FONT_HERSHEY_SIMPLEX
TEXT_HEIGHT_SHARE: Final = 0.032  # of frame height
MPS_PER_UNIT: Final = {"km/h": 1 / 3.6, "mph": 0.44704}


@dataclass(frozen=True)
class OverlayStyle:
    date_order: str = "YMD"  # YMD | DMY | MDY
    twelve_hour: bool = False
    speed_unit: str = "km/h"

    def date_text(self, when: dt.datetime) -> str:
        formats = {"YMD": "%Y-%m-%d", "DMY": "%d/%m/%Y", "MDY": "%m/%d/%Y"}
        return when.strftime(formats[self.date_order])

    def time_text(self, when: dt.datetime) -> str:
        return when.strftime("%I:%M:%S %p" if self.twelve_hour else "%H:%M:%S")

    def clock_text(self, when: dt.datetime) -> str:
        return f"{self.date_text(when)} {self.time_text(when)}"

    def speed_text(self, speed_mps: float | None) -> str:
        label = {"km/h": "KM/H", "mph": "MPH"}[self.speed_unit]
        if speed_mps is None:
            return f"--- {label}"
        return f"{round(speed_mps / MPS_PER_UNIT[self.speed_unit]):d} {label}"

    def shown_speed(self, speed_mps: float) -> float:
        """The value the overlay shows for a true speed (whole units), in m/s."""
        return round(speed_mps / MPS_PER_UNIT[self.speed_unit]) * MPS_PER_UNIT[self.speed_unit]


@dataclass(frozen=True)
class OverlayLayout:
    """Where the overlay goes in a frame of a given size (boxes padded for the widest text)."""

    width_px: int
    height_px: int
    scale: float
    thickness: int
    clock_org: tuple[int, int]
    speed_org: tuple[int, int]
    clock_box_px: tuple[int, int, int, int]  # the time of day
    date_box_px: tuple[int, int, int, int]
    speed_box_px: tuple[int, int, int, int]


def layout(width_px: int, height_px: int, style: OverlayStyle) -> OverlayLayout:
    scale = cv2.getFontScaleFromHeight(FONT, max(8, int(height_px * TEXT_HEIGHT_SHARE)), 1)
    thickness = max(1, round(scale * 1.6))
    widest = dt.datetime(2028, 12, 28, 12, 58, 58)
    (cw, ch), base = cv2.getTextSize(style.clock_text(widest), FONT, scale, thickness)
    (dw, _), _ = cv2.getTextSize(style.date_text(widest) + " ", FONT, scale, thickness)
    (sw, _), _ = cv2.getTextSize(style.speed_text(88.0), FONT, scale, thickness)
    margin = int(height_px * 0.02)
    y = height_px - margin - base
    clock_org = (margin, y)
    speed_org = (width_px - margin - sw, y)
    pad = max(3, ch // 3)

    def box(x: int, w: int) -> tuple[int, int, int, int]:
        return (max(0, x - pad), max(0, y - ch - pad), min(width_px, x + w + pad),
                min(height_px, y + base + pad))

    date_w = dw - pad  # the box ends in the gap before the time
    return OverlayLayout(width_px, height_px, scale, thickness, clock_org, speed_org,
                         box(clock_org[0] + dw, cw - dw), box(clock_org[0], date_w),
                         box(speed_org[0] - sw // 2, sw + sw // 2))


def draw(frame: np.ndarray, lay: OverlayLayout, clock_text: str, speed_text: str) -> None:
    """White text with a dark outline, in place."""
    for text, org in ((clock_text, lay.clock_org), (speed_text, lay.speed_org)):
        cv2.putText(frame, text, org, FONT, lay.scale, (20, 20, 20), lay.thickness + 2, cv2.LINE_AA)
        cv2.putText(frame, text, org, FONT, lay.scale, (235, 235, 235), lay.thickness, cv2.LINE_AA)
