"""Render the driver-facing camera: a cabin and a head whose yaw follows the truth.

A simple geometric head (face oval, eyes, nose on a sphere) is drawn so that its features
slide toward the side the driver looks to and the back of the head shows past 90 deg. It
carries the overlay and a yaw trajectory; a photo-textured face for pose models is issue 3.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


class CabinRenderer:
    def __init__(self, width_px: int, height_px: int, rng: np.random.Generator):
        self.width_px, self.height_px = width_px, height_px
        base = np.linspace(60, 30, height_px)[:, None, None] * np.ones((1, width_px, 3))
        noise = rng.normal(0, 4, (height_px, width_px, 1))
        self._background = np.clip(base + noise, 0, 255).astype(np.uint8)
        cv2.rectangle(self._background, (int(width_px * 0.62), int(height_px * 0.08)),
                      (int(width_px * 0.98), int(height_px * 0.55)), (150, 150, 140), -1)
        self._centre = (int(width_px * 0.42), int(height_px * 0.42))
        self._radius = int(height_px * 0.16)

    def render(self, yaw_deg: float) -> np.ndarray:
        """Yaw positive to the driver's left (the driver faces the camera: image right)."""
        frame = self._background.copy()
        cx, cy = self._centre
        r = self._radius
        cv2.ellipse(frame, (cx, cy), (int(r * 0.85), r), 0, 0, 360, (40, 50, 60), -1)  # hair
        yaw = math.radians(yaw_deg)
        if math.cos(yaw) > 0:
            shift = int(r * 0.8 * math.sin(yaw))
            face_w = max(2, int(r * 0.7 * math.cos(yaw)))
            cv2.ellipse(frame, (cx + shift // 2, cy + r // 8), (face_w, int(r * 0.85)), 0, 0, 360,
                        (120, 150, 190), -1)
            for ex in (-0.3, 0.3):
                x = cx + shift + int(ex * r * math.cos(yaw))
                cv2.circle(frame, (x, cy), max(1, r // 10), (30, 30, 30), -1)
            cv2.circle(frame, (cx + int(shift * 1.2), cy + r // 4), max(1, r // 9), (90, 120, 160), -1)
        cv2.rectangle(frame, (cx - r, cy + r), (cx + r, self.height_px), (70, 60, 50), -1)
        return frame
