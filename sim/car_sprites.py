"""Photographed cars for the simulated scene: two sedans seen from behind, cut from a real road
clip (`scripts/cut_car_sprites.py`, `assets/cars/SOURCE.md`), so that a COCO-trained detector
sees the simulator's traffic as cars, as it would on the road.

A car is drawn as its sprite stretched over the box its 3-D parts project to, mirrored when the
camera sees its right flank, its paint as light as the car's colour (the light sedan; a dark
colour takes the dark sedan as it is). Seen end-on or from the side, it is the same rear view,
widened at most 1.3 times past the photograph's aspect (`sim.traffic._car_box`; the truth
records the box drawn): what a detector is shown is a car's look and size, not its aspect.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Final

import cv2
import numpy as np

ASSETS: Final = Path(__file__).with_name("assets") / "cars"
DARK_BELOW: Final = 70  # a car colour darker than this (mean of B, G, R) takes the dark sedan
LIGHT_BODY: Final = 215.0  # the light sedan's paint, about: a tint maps it to the car's colour
PAINT_FROM, PAINT_FULL = 110.0, 170.0  # luma over which a light-sedan pixel becomes paint
GREY_CHROMA: Final = 30.0  # paint up to this spread of B, G, R; none at twice it (the lamps)


@cache
def sprite(name: str) -> np.ndarray:
    """The BGRA sprite `assets/cars/NAME.png`, as float32 with alpha in 0-1."""
    image = cv2.imread(str(ASSETS / f"{name}.png"), cv2.IMREAD_UNCHANGED)
    if image is None or image.ndim != 3 or image.shape[2] != 4:
        raise FileNotFoundError(f"{ASSETS / name}.png: missing or not a BGRA image")
    out = image.astype(np.float32)
    out[..., 3] /= 255.0
    return out


@cache
def _paint_weight() -> np.ndarray:
    """How much each light-sedan pixel is paint (bright and grey), not glass, tyre, shadow or
    lamp: (H, W, 1) in 0-1."""
    bgr = sprite("light_sedan")[..., :3]
    brightness = np.clip((bgr.mean(axis=2) - PAINT_FROM) / (PAINT_FULL - PAINT_FROM), 0, 1)
    chroma = bgr.max(axis=2) - bgr.min(axis=2)  # white paint: 6-27 (10th-90th percentile)
    greyness = 1.0 - np.clip((chroma - GREY_CHROMA) / GREY_CHROMA, 0, 1)
    return (brightness * greyness)[..., None]


@cache
def coloured(colour_bgr: tuple[int, int, int]) -> np.ndarray:
    """The sprite of a car painted as light as `colour_bgr` (only the paint takes it). Hue is
    left out: a white car multiplied to red is a flat red shape the detector scores 0.1-0.3
    where the grey one scores 0.8, an artefact of the tint rather than of red cars."""
    lightness = sum(colour_bgr) / 3
    if lightness < DARK_BELOW:
        return sprite("dark_sedan")
    light = sprite("light_sedan").copy()
    painted = light[..., :3] * (lightness / LIGHT_BODY)
    weight = _paint_weight()
    light[..., :3] = np.clip(light[..., :3] * (1.0 - weight) + painted * weight, 0, 255)
    return light


SHOWN_ALPHA: Final = 0.25  # a sprite pixel at least this opaque shows the car


def placed(box: tuple[float, float, float, float], car: np.ndarray, mirrored: bool,
           frame_hw: tuple[int, int]) -> tuple[tuple[int, int, int, int], np.ndarray] | None:
    """Where `car` (BGRA float) stretched to `box` (x0, y0, x1, y1 in pixels, may reach past
    the frame) lands in a frame of `frame_hw` rows and columns: the region (x0, y0, x1, y1)
    it covers and its pixels there; None where it is off the frame or under 2 px."""
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    h, w = frame_hw
    cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if cx1 <= cx0 or cy1 <= cy0:
        return None
    shrink = x1 - x0 < car.shape[1]
    scaled = cv2.resize(car[:, ::-1] if mirrored else car, (x1 - x0, y1 - y0),
                        interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    return (cx0, cy0, cx1, cy1), scaled[cy0 - y0:cy1 - y0, cx0 - x0:cx1 - x0]


def opaque_share(car: np.ndarray) -> float:
    """The share of the photograph's rectangle that shows the car (its corners are clear)."""
    return float((car[..., 3] >= SHOWN_ALPHA).mean())


def paste(frame: np.ndarray, box: tuple[float, float, float, float], car: np.ndarray,
          mirrored: bool, shown_columns: np.ndarray | None = None) -> None:
    """Blend `car` (BGRA float) over `frame` stretched to `box` (see `placed`), only in the
    frame columns where `shown_columns` (bool per column; None: all) is true."""
    at = placed(box, car, mirrored, frame.shape[:2])
    if at is None:
        return
    (cx0, cy0, cx1, cy1), part = at
    alpha = part[..., 3:4]
    if shown_columns is not None:
        alpha = alpha * shown_columns[cx0:cx1, None]
    region = frame[cy0:cy1, cx0:cx1]
    region[:] = (part[..., :3] * alpha + region * (1.0 - alpha)).astype(np.uint8)
