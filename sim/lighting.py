"""Time of day on the scene camera: dusk and night, with headlight beams, street lamps, sensor
noise and lens vignetting. Signal lamps emit light, so they are drawn after this, at full
brightness, with a glow; stop-sign faces are retroreflective, so they are drawn again after it
as bright as the headlights they return (`Lighting.retroreflected`).

Applied to the rendered frame as a gain per pixel: the ambient light, plus the headlights' pool
on the road ahead of the hood, plus each street lamp's pool where it stands along the route.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np

from drivelake.sim.scene import SceneCamera

LAMP_SPACING_M: Final = 35.0
LAMP_SIDE_M: Final = 6.0  # right of the ego line
LAMP_POOL_M: Final = 7.0  # radius of the lit ground around a lamp
GAIN_STEP: Final = 4  # the light is computed on every 4th pixel and interpolated
NOISE_BANK: Final = 8  # sensor noise fields drawn once per drive, picked per frame
GAIN_ONE: Final = 128  # a gain of 1 in the uint8 gain image (gains up to ~2)
RETRO_FULL_M: Final = 30.0  # a retroreflective sign this near shines as by day in the beams


@dataclass(frozen=True)
class Lighting:
    name: str = "day"  # day | dusk | night
    ambient: float = 1.0  # gain of the unlit scene
    beam: float = 0.0  # the headlights' extra gain at the centre of their pool
    lamps: float = 0.0  # a street lamp's extra gain at the centre of its pool
    noise: float = 0.0  # sensor noise (grey levels, 1 sigma)
    vignette: float = 0.0  # light lost at the frame's corners, 0..1
    tint_bgr: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @property
    def is_day(self) -> bool:
        return self.name == "day"

    def _static_gain(self, camera: SceneCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ambient + beams, the vignette's factor, pixel grid) at 1/GAIN_STEP of the frame's
        size (light varies slowly), the same for every frame; with a bank of noise fields."""
        cached = getattr(self, "_cache", None)
        if cached is not None and cached[0] == camera:
            return cached[1]
        h, w = camera.height_px, camera.width_px
        yy, xx = np.mgrid[0:h:GAIN_STEP, 0:w:GAIN_STEP].astype(np.float32)
        gain = np.full(yy.shape, self.ambient, np.float32)
        below = np.clip((yy - camera.horizon_px) / max(camera.hood_row_px - camera.horizon_px, 1),
                        0, 1)
        if self.beam:
            spread = np.exp(-0.5 * ((xx - w / 2) / (0.22 * w + 0.5 * w * below)) ** 2)
            gain += self.beam * spread * below ** 0.6
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        fade = (1.0 - self.vignette * np.clip(r2 / 2.0, 0, 1)).astype(np.float32)
        object.__setattr__(self, "_cache", (camera, (gain, fade, (yy, xx))))
        return gain, fade, (yy, xx)

    def retroreflected(self, distance_m: float) -> float:
        """The gain of a retroreflective sign face `distance_m` ahead: the ambient light plus
        the headlights' light sent back toward the camera, falling with the square of the
        distance (the beam's illuminance on the sign), at most the day's. A stop sign's
        sheeting returns the beams, so at night it shows where the unlit walls beside it do
        not."""
        return min(1.0, self.ambient + self.beam * (RETRO_FULL_M / max(distance_m, 1.0)) ** 2)

    def gain(self, camera: SceneCamera, odometer_m: float) -> np.ndarray:
        """Per-pixel gain (H x W) at the camera's position `odometer_m` along the route."""
        static, fade, (yy, xx) = self._static_gain(camera)
        gain = static.copy()
        if self.lamps:
            next_m = LAMP_SPACING_M - (odometer_m % LAMP_SPACING_M)
            for ahead_m in next_m + LAMP_SPACING_M * np.arange(4):
                if ahead_m < 3.0:
                    continue
                row = camera.row_of_distance(ahead_m)
                col = camera.width_px / 2 + camera.focal_px * LAMP_SIDE_M / ahead_m
                r_px = camera.focal_px * LAMP_POOL_M / ahead_m
                pool = ((xx - col) ** 2 + ((yy - row) * 3) ** 2) / r_px ** 2
                gain += self.lamps * np.exp(-pool)
        return cv2.resize(gain * fade, (camera.width_px, camera.height_px),
                          interpolation=cv2.INTER_LINEAR)

    def _gain_bgr_u8(self, camera: SceneCamera, odometer_m: float) -> np.ndarray:
        """The gain per channel in 1/GAIN_ONE steps, for a saturating uint8 multiply; the same
        image every frame unless street lamps move through it."""
        cached = getattr(self, "_u8", None)
        if cached is not None and cached[0] == camera and not self.lamps:
            return cached[1]
        gain = self.gain(camera, odometer_m)
        bgr = cv2.merge([np.clip(gain * t * GAIN_ONE, 0, 255).astype(np.uint8)
                         for t in self.tint_bgr])
        object.__setattr__(self, "_u8", (camera, bgr))
        return bgr

    def apply(self, frame: np.ndarray, camera: SceneCamera, odometer_m: float,
              rng: np.random.Generator) -> np.ndarray:
        if self.is_day and not self.vignette:
            return frame
        lit = cv2.multiply(frame, self._gain_bgr_u8(camera, odometer_m), scale=1.0 / GAIN_ONE)
        if self.noise:
            bank = getattr(self, "_noise", None)
            if bank is None or bank[0][0].shape[:2] != frame.shape[:2]:
                fields = rng.normal(0.0, self.noise, (NOISE_BANK, *frame.shape[:2]))
                bank = [(cv2.merge([np.clip(f, 0, 255).astype(np.uint8)] * 3),
                         cv2.merge([np.clip(-f, 0, 255).astype(np.uint8)] * 3)) for f in fields]
                object.__setattr__(self, "_noise", bank)
            up, down = bank[int(rng.integers(NOISE_BANK))]
            lit = cv2.subtract(cv2.add(lit, up), down)
        return lit


def lighting_for(rng: np.random.Generator, dusk_share: float, night_share: float,
                 vignette: tuple[float, float]) -> Lighting:
    """A drive's light: night, dusk or day by the preset's shares, and its lens's vignetting."""
    pick, v = rng.random(), float(rng.uniform(*vignette))
    if pick < night_share:
        return Lighting("night", float(rng.uniform(0.10, 0.2)), float(rng.uniform(0.7, 1.0)),
                        float(rng.uniform(0.4, 0.8)) if rng.random() < 0.7 else 0.0,
                        float(rng.uniform(3.0, 6.0)), v, (1.0, 1.0, 1.05))
    if pick < night_share + dusk_share:
        return Lighting("dusk", float(rng.uniform(0.35, 0.55)), float(rng.uniform(0.2, 0.4)), 0.0,
                        float(rng.uniform(1.5, 3.0)), v, (1.1, 0.95, 0.9))
    return Lighting("day", 1.0, 0.0, 0.0, 0.0, v)
