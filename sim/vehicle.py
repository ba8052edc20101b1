"""A participant's vehicle as it really is, and its profile as the participant's study team
would write it.

The truth (camera height, field of view, pitch, hood line, the speed overlay's lag, the
encoder's quality) is drawn per vehicle from the preset's ranges. The profile gets only what a
person knows: spec-sheet values with the errors of a tape measure and a data sheet (height
+-10 cm, camera to bumper +-20 cm, field of view +-5 deg), no horizon row, the overlay's lag
left at the tool's default, and a stop-line box drawn on a frame by eye (its bottom within
15 px at 1080 rows of the hood).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Final

import numpy as np

from drivelake.sim.presets import Preset
from drivelake.sim.scene import SceneCamera
from drivelake.sim.world import BUMPER_AHEAD_M

HEIGHT_ERROR_M: Final = 0.10  # a tape measure from the road to the lens
HFOV_ERROR_DEG: Final = 5.0  # spec sheets quote diagonal or rounded fields of view
BUMPER_ERROR_M: Final = 0.2  # a tape measure from the camera to the front bumper
ROI_EDGE_ERROR_PX_1080: Final = 15.0  # a box drawn by eye on a 1080-row frame
MAX_HOOD_SHARE: Final = 0.85  # a hood never fills more of the frame than this
ROI_PX_1080: Final = (500, 100)  # the paper's stop-line ROI, width x height at 1080p (4.2)


@dataclass(frozen=True)
class Vehicle:
    """The true calibration of one participant's cameras."""

    height_m: float
    hfov_deg: float
    horizon_share: float  # pitch: the horizon row as a share of the frame height
    hood_ground_m: float  # the nearest ground seen over the hood, ahead of the camera
    speed_lag_s: float
    crf: int  # H.264 quality of the recordings (higher: more compression)
    cabin_mount: str = "windscreen"  # where the driver camera sits (sim.cabin.MOUNTS)

    def scene_camera(self, size: tuple[int, int]) -> SceneCamera:
        """The camera at this frame size; its hood edge is the row of the nearest ground seen."""
        lens = SceneCamera(*size, height_m=self.height_m, hfov_deg=self.hfov_deg,
                           horizon_share=self.horizon_share)
        hood_row = lens.row_of_distance(self.hood_ground_m)
        return replace(lens, hood_share=min(hood_row / size[1], MAX_HOOD_SHARE))


def draw_vehicle(rng: np.random.Generator, preset: Preset) -> Vehicle:
    return Vehicle(float(rng.uniform(*preset.camera_height_m)),
                   float(rng.uniform(*preset.hfov_deg)), float(rng.uniform(*preset.horizon_share)),
                   BUMPER_AHEAD_M + float(rng.uniform(*preset.hood_past_bumper_m)),
                   float(rng.uniform(*preset.speed_lag_s)),
                   int(rng.integers(*preset.crf, endpoint=True)))


@dataclass(frozen=True)
class UserCalibration:
    """What the profile says about the scene camera."""

    height_m: float
    hfov_deg: float
    bumper_ahead_m: float  # camera to front bumper, along the car
    stopline_box_px: tuple[int, int, int, int]


def user_calibration(rng: np.random.Generator, vehicle: Vehicle,
                     size: tuple[int, int]) -> UserCalibration:
    """The vehicle as a person measures it: rounded, with realistic errors."""
    w, h = size
    camera = vehicle.scene_camera(size)
    roi_w, roi_h = round(ROI_PX_1080[0] * w / 1920), round(ROI_PX_1080[1] * h / 1080)
    bottom = camera.hood_row_px - round(rng.uniform(-1.0, 1.0) * ROI_EDGE_ERROR_PX_1080 * h / 1080)
    bottom = int(min(max(bottom, roi_h), h))
    height = round(vehicle.height_m + rng.uniform(-HEIGHT_ERROR_M, HEIGHT_ERROR_M), 1)
    hfov = float(round(vehicle.hfov_deg + rng.uniform(-HFOV_ERROR_DEG, HFOV_ERROR_DEG)))
    bumper = round(BUMPER_AHEAD_M + rng.uniform(-BUMPER_ERROR_M, BUMPER_ERROR_M), 1)
    return UserCalibration(height, hfov, bumper, (w // 2 - roi_w // 2, bottom - roi_h,
                                                  w // 2 + roi_w // 2, bottom))
