"""Render the driver-facing camera: a cabin, a torso and the photo-textured 3D head.

The camera sits on the dashboard to the driver's front-right, so a driver looking straight
ahead is seen turned `camera_offset_deg` toward his left: the head is rendered at
yaw + offset, and the truth yaw stays relative to the driver's straight-ahead. Cabin light
(`light`) scales the whole image, dim cabins included, with sensor noise on top.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np

from drivelake.sim.head import render_head

HEAD_CENTRE: Final = (0.42, 0.40)  # shares of the frame: where the profile's head crop is
HEAD_SIZE_H: Final = 0.42  # render square side as a share of the frame height
SENSOR_NOISE: Final = 3.0
NOISE_FRAMES: Final = 7  # sensor noise cycles through this many precomputed fields


class CabinRenderer:
    def __init__(self, width_px: int, height_px: int, rng: np.random.Generator,
                 camera_offset_deg: float = 0.0, light: float = 1.0):
        self.width_px, self.height_px = width_px, height_px
        self.camera_offset_deg = camera_offset_deg
        self.light = light
        self._noise = [rng.normal(0, SENSOR_NOISE, (height_px, width_px, 1)).astype(np.float32)
                       for _ in range(NOISE_FRAMES)]
        self._count = 0
        self._background = self._cabin(width_px, height_px, rng)
        self._size = int(height_px * HEAD_SIZE_H) // 2 * 2
        cx, cy = int(width_px * HEAD_CENTRE[0]), int(height_px * HEAD_CENTRE[1])
        self._x0, self._y0 = cx - self._size // 2, cy - self._size // 2

    @staticmethod
    def _cabin(w: int, h: int, rng: np.random.Generator) -> np.ndarray:
        """Roof lining, the driver's side window (bright), rear window, seat, torso, belt."""
        base = np.linspace(70, 35, h)[:, None, None] * np.ones((1, w, 3))
        frame = np.clip(base + rng.normal(0, 4, (h, w, 1)), 0, 255).astype(np.uint8)
        cv2.rectangle(frame, (int(w * 0.66), int(h * 0.06)), (int(w * 0.99), int(h * 0.58)),
                      (170, 175, 165), -1)  # side window: daylight
        cv2.rectangle(frame, (int(w * 0.05), int(h * 0.10)), (int(w * 0.28), int(h * 0.40)),
                      (120, 120, 115), -1)  # rear window
        cx = int(w * HEAD_CENTRE[0])
        cv2.rectangle(frame, (cx - int(h * 0.16), int(h * 0.12)),
                      (cx + int(h * 0.16), int(h * 0.75)), (38, 36, 34), -1)  # seat back, headrest
        torso = np.array([[cx - int(h * 0.34), h], [cx - int(h * 0.22), int(h * 0.62)],
                          [cx + int(h * 0.22), int(h * 0.62)], [cx + int(h * 0.34), h]])
        cv2.fillConvexPoly(frame, torso, (55, 45, 40))
        neck_y = int(h * (HEAD_CENTRE[1] + HEAD_SIZE_H * 0.3))
        cv2.rectangle(frame, (cx - int(h * 0.045), neck_y), (cx + int(h * 0.045), int(h * 0.66)),
                      (50, 62, 85), -1)  # neck
        cv2.line(frame, (cx + int(h * 0.2), int(h * 0.62)), (cx - int(h * 0.15), h), (25, 25, 25),
                 max(2, h // 40))  # seat belt
        return frame

    def render(self, yaw_deg: float, pitch_deg: float = 0.0) -> np.ndarray:
        """The cabin frame for a head at yaw_deg (+ = driver's left) from straight ahead."""
        frame = self._background.copy()
        head, mask = render_head(self._size, yaw_deg + self.camera_offset_deg, pitch_deg)
        y0, x0, s = self._y0, self._x0, self._size
        region = frame[y0:y0 + s, x0:x0 + s]
        region[mask] = head[mask]
        self._count += 1
        noisy = frame.astype(np.float32) * self.light + self._noise[self._count % NOISE_FRAMES]
        return np.clip(noisy, 0, 255).astype(np.uint8)
