"""What the windscreen does to the scene camera: a low sun's glare and sweeping wipers.

Glare is a veil: each pixel is pulled toward white by a radial falloff around the sun's image
position, so contrast drops most near it (the stop-line ROI included when the sun is low).
A wiper is a dark, soft-edged blade sweeping an arc about a pivot below the frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Windscreen:
    glare: float = 0.0  # peak veil strength, 0..1
    glare_xy: tuple[float, float] = (0.5, 0.3)  # the sun's image position, shares of W and H
    wiper_period_s: float = 0.0  # 0: wipers off
    wiper_sweep_s: float = 0.6

    def apply(self, frame: np.ndarray, t_s: float) -> np.ndarray:
        h, w = frame.shape[:2]
        if self.glare > 0:
            veil = self._veil(w, h)
            frame = (frame * (1.0 - veil) + 255.0 * veil).astype(np.uint8)
        if self.wiper_period_s > 0:
            phase = (t_s % self.wiper_period_s) / self.wiper_sweep_s
            if phase < 2.0:  # out and back
                sweep = phase if phase < 1.0 else 2.0 - phase
                angle = math.radians(160.0 - 140.0 * sweep)
                pivot = (int(w * 0.3), int(h * 1.15))
                reach = 1.3 * h
                tip = (int(pivot[0] + reach * math.cos(angle)),
                       int(pivot[1] - reach * math.sin(angle)))
                blade = frame.copy()
                cv2.line(blade, pivot, tip, (18, 18, 18), max(3, w // 45), cv2.LINE_AA)
                frame = cv2.addWeighted(blade, 0.85, frame, 0.15, 0.0)
        return frame

    def _veil(self, w: int, h: int) -> np.ndarray:
        key = (w, h)
        cached = getattr(self, "_cache", None)
        if cached is None or cached[0] != key:
            yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
            cx, cy = self.glare_xy[0] * w, self.glare_xy[1] * h
            r = np.hypot(xx - cx, yy - cy) / (0.45 * w)
            veil = (self.glare * np.exp(-r * r * 2.0) + 0.25 * self.glare * np.exp(-r))[:, :, None]
            object.__setattr__(self, "_cache", (key, np.clip(veil, 0, 0.9).astype(np.float32)))
        return self._cache[1]  # type: ignore[attr-defined]


def windscreen_for(rng: np.random.Generator, glare_share: float, wiper_share: float, *,
                   sun_up: bool) -> Windscreen:
    """A drive's windscreen: sun glare and wipers each on for their share of drives.

    Glare is the sun's veil, so a night drive (`sun_up` False) has none; its draws are made all
    the same, so a drive's wipers do not depend on its light."""
    glare = float(rng.uniform(0.35, 0.7)) if rng.random() < glare_share else 0.0
    glare = glare if sun_up else 0.0
    sun = (float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.2, 0.45)))
    wipers = float(rng.uniform(1.2, 2.5)) if rng.random() < wiper_share else 0.0
    return Windscreen(glare, sun, wipers)
