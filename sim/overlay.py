"""Burn a dashcam-style overlay (date, time, speed and, on some cameras, position) into frames.

Cameras differ, and the reader must not be built for one, so a style fixes: the font
(Hershey, a proportional or monospace TrueType face, seven-segment digits), where the text
sits (a line at the bottom or top, corner panels, the date stacked over the time), a dark band
or text drawn over the scene with an outline, in white or yellow, labels in any language, the
date order and separator, a 12 or 24 h clock, the speed's unit, leading zeros, a unit glued to
the digits, and coordinates. The speed shown updates once per overlay second with a lag behind
the true speed, as dashcams fed from OBD2 or GPS do; a GPS-fed camera shows dashes until its
first fix.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Final

import cv2
import numpy as np

TEXT_HEIGHT_SHARE: Final = 0.032  # of frame height: digit height
MPS_PER_UNIT: Final = {"km/h": 1 / 3.6, "mph": 0.44704}
UNIT_TEXT: Final = {"km/h": "KM/H", "mph": "MPH"}
DATE_FORMATS: Final = {"YMD": ("%Y", "%m", "%d"), "DMY": ("%d", "%m", "%Y"),
                       "MDY": ("%m", "%d", "%Y")}
DEFAULT_SEPARATOR: Final = {"YMD": "-", "DMY": "/", "MDY": "/"}
COLOURS_BGR: Final = {"white": (235, 235, 235), "yellow": (40, 215, 250)}
OUTLINE_BGR: Final = (20, 20, 20)
BAND_ALPHA: Final = 0.65
# widest values a field can show: its box is padded to them, as a user draws it around a frame
_WIDEST_TIME: Final = dt.datetime(2028, 12, 28, 12, 58, 58)
_WIDEST_SPEED_MPS: Final = 88.0
_WIDEST_POSITION: Final = (-48.88888, -148.88888)


@dataclass(frozen=True)
class OverlayStyle:
    """How one camera make draws its overlay. Field order keeps the first three positional."""

    date_order: str = "YMD"  # YMD | DMY | MDY
    twelve_hour: bool = False
    speed_unit: str = "km/h"
    name: str = "hershey_bottom"
    font: str = "hershey"  # hershey | sans | mono | segments
    place: str = "bottom"  # bottom | top | corners (date-time top left, speed bottom right)
    stacked: bool = False  # the date on its own line above the time
    band: bool = False  # a dark band (or panel) behind the text
    colour: str = "white"  # white | yellow
    outline: bool = True
    date_separator: str = ""  # '' = the order's usual ('-' for YMD, '/' otherwise)
    date_label: str = ""
    time_label: str = ""
    speed_format: str = "{n} {U}"  # {n} the number, {U}/{u} the unit in upper/lower case
    speed_digits: int = 1  # zero-padded to this many digits (3: '049')
    position: str = ""  # '' | hemisphere (N42.36010 W71.05890) | signed (GPS 42.36010,-71.05890)
    first_fix_s: float = 0.0  # a GPS-fed speed shows dashes until this many seconds in

    def date_text(self, when: dt.datetime) -> str:
        separator = self.date_separator or DEFAULT_SEPARATOR[self.date_order]
        return self.date_label + separator.join(when.strftime(f)
                                                for f in DATE_FORMATS[self.date_order])

    def time_text(self, when: dt.datetime) -> str:
        return self.time_label + when.strftime("%I:%M:%S %p" if self.twelve_hour else "%H:%M:%S")

    def clock_text(self, when: dt.datetime) -> str:
        return f"{self.date_text(when)} {self.time_text(when)}"

    def speed_text(self, speed_mps: float | None) -> str:
        unit = UNIT_TEXT[self.speed_unit]
        if speed_mps is None:
            number = "-" * max(3, self.speed_digits)
        else:
            number = f"{round(speed_mps / MPS_PER_UNIT[self.speed_unit]):0{self.speed_digits}d}"
        return self.speed_format.format(n=number, U=unit, u=unit.lower())

    def position_text(self, lat_deg: float, lon_deg: float) -> str:
        if self.position == "hemisphere":
            return (f"{'N' if lat_deg >= 0 else 'S'}{abs(lat_deg):.5f} "
                    f"{'E' if lon_deg >= 0 else 'W'}{abs(lon_deg):.5f}")
        return f"GPS {lat_deg:.5f},{lon_deg:.5f}"

    def shown_speed(self, speed_mps: float) -> float:
        """The value the overlay shows for a true speed (whole units), in m/s."""
        return round(speed_mps / MPS_PER_UNIT[self.speed_unit]) * MPS_PER_UNIT[self.speed_unit]

    def shown_position(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        return round(lat_deg, 5), round(lon_deg, 5)


# -- painters: one per font kind, measuring and drawing a text whose digits are `height_px` tall


class _Hershey:
    def __init__(self, height_px: int):
        self.face = cv2.FONT_HERSHEY_SIMPLEX
        self.scale = cv2.getFontScaleFromHeight(self.face, height_px, 1)
        self.thickness = max(1, round(self.scale * 1.6))

    def width(self, text: str) -> int:
        return cv2.getTextSize(text, self.face, self.scale, self.thickness)[0][0]

    def draw(self, frame: np.ndarray, text: str, x: int, baseline_y: int, fill, outline) -> None:
        if outline:
            cv2.putText(frame, text, (x, baseline_y), self.face, self.scale, OUTLINE_BGR,
                        self.thickness + 2, cv2.LINE_AA)
        cv2.putText(frame, text, (x, baseline_y), self.face, self.scale, fill, self.thickness,
                    cv2.LINE_AA)


@lru_cache(maxsize=32)
def _truetype(file_name: str, height_px: int):
    """A matplotlib-shipped DejaVu face (offline, any machine) sized so digits are height_px."""
    import matplotlib
    from PIL import ImageFont

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / file_name
    probe = ImageFont.truetype(str(path), 100)
    _, top, _, bottom = probe.getbbox("0", anchor="ls")
    return ImageFont.truetype(str(path), max(6, round(100 * height_px / (bottom - top))))


class _TrueType:
    FILES: Final = {"sans": "DejaVuSans.ttf", "mono": "DejaVuSansMono.ttf",
                    "bold": "DejaVuSans-Bold.ttf"}

    def __init__(self, height_px: int, kind: str):
        self.font = _truetype(self.FILES[kind], height_px)
        self.stroke = max(1, height_px // 10)

    def width(self, text: str) -> int:
        return int(np.ceil(self.font.getlength(text)))

    def draw(self, frame: np.ndarray, text: str, x: int, baseline_y: int, fill, outline) -> None:
        from PIL import Image, ImageDraw

        stroke = self.stroke if outline else 0
        x0, y0, x1, y1 = (int(v) for v in self.font.getbbox(text, anchor="ls",
                                                            stroke_width=stroke))
        h, w = frame.shape[:2]
        left, top = max(0, x + x0 - 1), max(0, baseline_y + y0 - 1)
        right, bottom = min(w, x + x1 + 1), min(h, baseline_y + y1 + 1)
        if right <= left or bottom <= top:
            return
        region = Image.fromarray(np.ascontiguousarray(frame[top:bottom, left:right, ::-1]))
        ImageDraw.Draw(region).text((x - left, baseline_y - top), text, font=self.font,
                                    anchor="ls", fill=fill[::-1], stroke_width=stroke,
                                    stroke_fill=OUTLINE_BGR[::-1])
        frame[top:bottom, left:right] = np.asarray(region)[:, :, ::-1]


SEGMENT_SLANT: Final = 0.08  # LED digits lean right by this much per pixel of height
# segments a..g of a seven-segment digit: a top, b upper right, c lower right, d bottom,
# e lower left, f upper left, g middle
_SEGMENTS: Final = {"0": "abcdef", "1": "bc", "2": "abdeg", "3": "abcdg", "4": "bcfg",
                    "5": "acdfg", "6": "acdefg", "7": "abc", "8": "abcdefg", "9": "abcdfg",
                    "-": "g"}


class _SevenSegment:
    """Digits, '-', ':', '.' and '/' as lit segments; letters (units, AM/PM) in a small sans."""

    def __init__(self, height_px: int):
        self.h = height_px
        self.cell = max(4, round(height_px * 0.62))
        self.t = max(2, round(height_px * 0.16))
        self.letters = _TrueType(max(6, round(height_px * 0.75)), "sans")

    def _glyph_width(self, ch: str) -> int:
        if ch in _SEGMENTS or ch == "/":
            return self.cell + 2 * self.t
        if ch in ":.":
            return self.t * 3
        if ch == " ":
            return self.cell // 2
        return self.letters.width(ch)

    def width(self, text: str) -> int:
        return sum(self._glyph_width(ch) for ch in text)

    def _segment_polys(self, ch: str, x: int, base: int) -> list[np.ndarray]:
        """Bevelled segments with small gaps, slanted like an LED display's."""
        w, h, t = self.cell, self.h, self.t
        g, half = t * 0.2, t / 2
        top, mid, bottom = half - h, -h / 2, -half  # rows above the baseline
        ends = {"a": ((0, top), (w, top)), "g": ((0, mid), (w, mid)), "d": ((0, bottom),
                (w, bottom)), "f": ((0, top), (0, mid)), "b": ((w, top), (w, mid)),
                "e": ((0, mid), (0, bottom)), "c": ((w, mid), (w, bottom))}

        def hexagon(p, q) -> np.ndarray:
            (x0, y0), (x1, y1) = p, q
            if y0 == y1:  # horizontal
                pts = [(x0 + g, y0), (x0 + g + half, y0 - half), (x1 - g - half, y0 - half),
                       (x1 - g, y0), (x1 - g - half, y0 + half), (x0 + g + half, y0 + half)]
            else:
                pts = [(x0, y0 + g), (x0 + half, y0 + g + half), (x0 + half, y1 - g - half),
                       (x0, y1 - g), (x0 - half, y1 - g - half), (x0 - half, y0 + g + half)]
            return self._slant(pts, x + half, base)

        polys = [hexagon(*ends[seg]) for seg in _SEGMENTS.get(ch, "")]
        dot = [(t, -t), (2 * t, -t), (2 * t, 0), (t, 0)]
        if ch == ":":
            for cy in (h * 3 // 4, h // 4):
                polys.append(self._slant([(dx, dy - cy + t // 2) for dx, dy in dot], x, base))
        elif ch == ".":
            polys.append(self._slant(dot, x, base))
        elif ch == "/":
            polys.append(self._slant([(w - t, -h), (w, -h), (t, 0), (0, 0)], x, base))
        return polys

    @staticmethod
    def _slant(pts, x0: float, base: int) -> np.ndarray:
        """Polygon of points given relative to (x0, baseline), y < 0 above it, in 1/16 px
        (drawn anti-aliased with `shift=4`)."""
        return np.round(np.array([(x0 + px - SEGMENT_SLANT * py, base + py)
                                  for px, py in pts]) * 16).astype(np.int32)

    def draw(self, frame: np.ndarray, text: str, x: int, baseline_y: int, fill, outline) -> None:
        for ch in text:
            if ch in _SEGMENTS or ch in ":./":
                polys = self._segment_polys(ch, x, baseline_y)
                if outline:
                    cv2.polylines(frame, polys, True, OUTLINE_BGR, 2, cv2.LINE_AA, shift=4)
                cv2.fillPoly(frame, polys, fill, cv2.LINE_AA, shift=4)
            elif ch != " ":
                self.letters.draw(frame, ch, x, baseline_y, fill, outline)
            x += self._glyph_width(ch)


def _painter(font: str, height_px: int):
    if font == "hershey":
        return _Hershey(height_px)
    if font == "segments":
        return _SevenSegment(height_px)
    return _TrueType(height_px, font)


# -- layout: where each field goes in a frame of a given size


@dataclass(frozen=True)
class Slot:
    """Where one field's text is drawn: left edge (or right edge when right-aligned)."""

    x_px: int
    baseline_px: int
    right_aligned: bool


@dataclass(frozen=True)
class OverlayLayout:
    """Where the overlay goes in a frame of a given size (boxes padded for the widest text)."""

    width_px: int
    height_px: int
    style: OverlayStyle
    text_px: int
    slots: dict[str, Slot]
    boxes: dict[str, tuple[int, int, int, int]]  # field -> (x0, y0, x1, y1) px
    bands: tuple[tuple[int, int, int, int], ...]

    @property
    def clock_box_px(self) -> tuple[int, int, int, int]:  # the time of day
        return self.boxes["clock"]

    @property
    def date_box_px(self) -> tuple[int, int, int, int]:
        return self.boxes["date"]

    @property
    def speed_box_px(self) -> tuple[int, int, int, int]:
        return self.boxes["speed"]

    @property
    def position_box_px(self) -> tuple[int, int, int, int] | None:
        return self.boxes.get("position")


def _widest_texts(style: OverlayStyle) -> dict[str, str]:
    texts = {"date": style.date_text(_WIDEST_TIME), "clock": style.time_text(_WIDEST_TIME),
             "speed": style.speed_text(_WIDEST_SPEED_MPS)}
    if style.position:
        texts["position"] = style.position_text(*_WIDEST_POSITION)
    return texts


def layout(width_px: int, height_px: int, style: OverlayStyle) -> OverlayLayout:
    text_px = max(8, int(height_px * TEXT_HEIGHT_SHARE))
    paint = _painter(style.font, text_px)
    widths = {name: paint.width(text) for name, text in _widest_texts(style).items()}
    gap = paint.width("  ")
    margin = max(4, int(height_px * 0.02))
    pitch = int(text_px * 1.9)  # line spacing
    pad = max(3, text_px // 3)
    top_line, bottom_line = margin + text_px, height_px - margin - text_px // 4
    if style.place == "bottom":
        clock_line = bottom_line
        date_line = bottom_line - pitch if style.stacked else bottom_line
        speed_line = bottom_line
    else:  # top, or corners: the date and time at the top left
        date_line = top_line
        clock_line = top_line + pitch if style.stacked else top_line
        speed_line = clock_line if style.place == "top" else bottom_line
    slots = {"date": Slot(margin, date_line, False),
             "clock": Slot(margin if style.stacked else margin + widths["date"] + gap // 2,
                           clock_line, False),
             "speed": Slot(width_px - margin, speed_line, True)}
    if style.position and style.place == "corners":
        slots["position"] = Slot(margin, bottom_line, False)
    elif style.position:
        left = max(slots["clock"].x_px + widths["clock"], margin + widths["date"]) + gap
        slots["position"] = Slot(left, clock_line, False)
    boxes = {}
    for name, slot in slots.items():
        x0 = slot.x_px - widths[name] if slot.right_aligned else slot.x_px
        if name == "speed":
            x0 -= widths[name] // 2  # room for a wider number than the widest drawn
        boxes[name] = (max(0, x0 - pad), max(0, slot.baseline_px - text_px - pad),
                       min(width_px, x0 + widths[name] + (widths[name] // 2 if name == "speed"
                                                          else 0) + pad),
                       min(height_px, slot.baseline_px + pad + text_px // 4))
    if not style.stacked:  # the date box ends in the gap before the time
        d = boxes["date"]
        boxes["date"] = (d[0], d[1], min(d[2], boxes["clock"][0] + pad), d[3])
    bands: tuple[tuple[int, int, int, int], ...] = ()
    if style.band:
        if style.place == "corners":
            bands = tuple(_union(*(boxes[n] for n in group if n in boxes))
                          for group in (("date", "clock"), ("speed",), ("position",))
                          if any(n in boxes for n in group))
        else:
            y0 = min(b[1] for b in boxes.values()) - pad
            y1 = max(b[3] for b in boxes.values()) + pad
            bands = ((0, max(0, y0), width_px, min(height_px, y1)),)
    return OverlayLayout(width_px, height_px, style, text_px, slots, boxes, bands)


def _union(*boxes: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    return (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes),
            max(b[3] for b in boxes))


def draw(frame: np.ndarray, lay: OverlayLayout, when: dt.datetime, speed_mps: float | None,
         position: tuple[float, float] | None = None) -> None:
    """The overlay for wall time `when` (seconds shown), speed (None: dashes), in place."""
    style = lay.style
    for x0, y0, x1, y1 in lay.bands:
        region = frame[y0:y1, x0:x1]
        region[:] = (region * (1.0 - BAND_ALPHA)).astype(np.uint8)
    texts = {"date": style.date_text(when), "clock": style.time_text(when),
             "speed": style.speed_text(speed_mps)}
    if style.position and position is not None:
        texts["position"] = style.position_text(*position)
    paint = _painter(style.font, lay.text_px)
    fill = COLOURS_BGR[style.colour]
    for name, text in texts.items():
        slot = lay.slots[name]
        x = slot.x_px - paint.width(text) if slot.right_aligned else slot.x_px
        paint.draw(frame, text, x, slot.baseline_px, fill, style.outline)


# The simulator's camera makes: each participant's camera draws one of these (sim.cohort).
CAMERA_STYLES: Final = {s.name: s for s in (
    OverlayStyle("YMD", False, "km/h"),
    OverlayStyle("MDY", True, "mph", name="hershey_us_12h"),
    OverlayStyle("DMY", False, "km/h", name="hershey_dmy"),
    OverlayStyle("YMD", False, "km/h", name="mono_top_band", font="mono", place="top",
                 band=True, date_separator="/", speed_format="{n}{u}", speed_digits=3),
    OverlayStyle("DMY", False, "km/h", name="segments_yellow", font="segments",
                 colour="yellow", date_separator=".", speed_format="{n} {U}"),
    OverlayStyle("MDY", True, "mph", name="sans_yellow_top", font="sans", place="top",
                 colour="yellow", speed_format="{n} {U}"),
    OverlayStyle("DMY", False, "km/h", name="labelled_panels", font="bold", place="corners",
                 band=True, outline=False, date_label="DATA ", time_label="HORA ",
                 speed_format="{U} {n}", speed_digits=3),
    OverlayStyle("YMD", False, "km/h", name="stacked_gps", font="sans", stacked=True,
                 speed_format="SPEED {n} {U}", position="hemisphere", first_fix_s=2.0),
    OverlayStyle("DMY", False, "mph", name="mono_gps_strip", font="mono", band=True,
                 outline=False, date_separator="-", speed_format="{n} {U}", speed_digits=3,
                 position="signed", first_fix_s=2.0),
    OverlayStyle("MDY", True, "mph", name="segments_corners", font="segments",
                 place="corners", band=True, speed_format="{n} {U}", stacked=True),
)}
