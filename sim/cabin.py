"""Render the driver-facing camera: a cabin, a torso and the mesh head (`sim.head`).

Where the camera is mounted (`Mount`) decides how a driver looking straight ahead is seen:
from the windscreen centre he is turned toward his left and seen a little from above, from the
driver's A-pillar turned toward his right and from higher, from the dash almost frontal and
from below. The head is rendered at its yaw/pitch seen through the mount; the truth stays
relative to the driver's straight-ahead. Cabin light: daylight in colour; dusk warm and a
little dim, the camera's auto-exposure having raised its gain, so with twice the sensor noise;
night in infrared grey with the camera's own illuminator lighting the face and a dark cabin
behind it. Skin reflects near infrared much alike whatever its visible tone, so an infrared
face is drawn from the light-skinned texture.

Poses are rendered on a 0.5 deg grid and the renders kept (`POSE_STEP_DEG`): a driver holds
still most of the time, so most frames reuse a render. The drive quantises its truth track to
the same grid, so the truth is the pose drawn.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Final

import cv2
import numpy as np

from drivelake.sim.head import FACES, Look, render_head, rotation

HEAD_CENTRE: Final = (0.42, 0.40)  # shares of the frame: where the profile's head crop is
HEAD_SIZE_H: Final = 0.42  # render square side as a share of the frame height
SENSOR_NOISE: Final = {"day": 3.0, "dusk": 6.0, "ir": 5.0}
DUSK_GAIN: Final = 0.8  # what auto-exposure leaves of the daylight level
NOISE_FRAMES: Final = 7  # sensor noise cycles through this many precomputed fields
POSE_STEP_DEG: Final = 0.5
CACHE_RENDERS: Final = 1500
DUSK_TINT_BGR: Final = np.array([0.75, 0.9, 1.1], np.float32)
IR_LIGHT: Final = (0.0, 0.0, -1.0)  # the illuminator beside the lens: light from the camera


@dataclass(frozen=True)
class Mount:
    """A cabin camera position: its bearing from the driver's straight-ahead (+ = to the
    driver's right, so the driver is seen turned to his left) and height (+ = above the
    eyes, looking down)."""

    name: str
    offset_deg: tuple[float, float]  # range the offset is drawn from
    tilt_deg: float


MOUNTS: Final = {
    "windscreen": Mount("windscreen", (8.0, 22.0), 8.0),
    "a_pillar": Mount("a_pillar", (-38.0, -25.0), 15.0),
    "dash": Mount("dash", (-6.0, 6.0), -12.0),
}


@dataclass(frozen=True)
class Driver:
    """Who drives: a face and what they wear, and where a tall or short driver's head sits
    (shares of the frame height, + = lower)."""

    look: Look = Look()
    seat_shift: float = 0.0


def draw_driver(rng: np.random.Generator, participant: int) -> Driver:
    """A participant's driver: the faces in turn, each in both skin tones over the cohort;
    glasses, a cap, a beard and the head size drawn."""
    face = FACES[participant % len(FACES)]
    look = Look(face, dark_skin=bool((participant // len(FACES)) % 2),
                glasses=bool(rng.random() < 0.3), cap=bool(rng.random() < 0.2),
                beard=face != "driver" and bool(rng.random() < 0.25),
                size=float(rng.uniform(0.92, 1.08)))
    return Driver(look, float(rng.uniform(-0.04, 0.04)))


def head_crop_box(width_px: int, height_px: int) -> tuple[float, float, float, float]:
    """The head crop a study team draws around the seated driver's head: 0.56 x 0.42 of the
    frame height, centred a little below the head (room for a tall or short driver)."""
    cx, cy = width_px * HEAD_CENTRE[0], height_px * 0.42
    return (cx - height_px * 0.28, cy - height_px * 0.21, cx + height_px * 0.28,
            cy + height_px * 0.21)


def cabin_light_of(scene_lighting: str) -> str:
    """The cabin camera's mode for the drive's light: night is infrared."""
    return {"day": "day", "dusk": "dusk"}.get(scene_lighting, "ir")


def quantised_deg(angle_deg: np.ndarray) -> np.ndarray:
    """Angles on the render grid (the truth a drive records)."""
    return np.round(np.asarray(angle_deg, float) / POSE_STEP_DEG) * POSE_STEP_DEG


class CabinRenderer:
    def __init__(self, width_px: int, height_px: int, rng: np.random.Generator,
                 camera_offset_deg: float = 0.0, light: float = 1.0, look: Look = Look(),
                 tilt_deg: float = 0.0, mode: str = "day", seat_shift: float = 0.0):
        """`seat_shift` moves the head down (+, a short driver) or up in shares of the height."""
        if mode not in SENSOR_NOISE:
            raise ValueError(f"cabin light {mode!r}: day | dusk | ir")
        self.width_px, self.height_px = width_px, height_px
        self.camera_offset_deg, self.tilt_deg = camera_offset_deg, tilt_deg
        self.light, self.look, self.mode = light, look, mode
        # the camera's bearing first, then its own tilt about its horizontal axis
        self._view = rotation(0.0, -tilt_deg) @ rotation(camera_offset_deg, 0.0)
        self._noise = [rng.normal(0, SENSOR_NOISE[mode], (height_px, width_px, 1))
                       .astype(np.float32) for _ in range(NOISE_FRAMES)]
        self._count = 0
        self._background = self._cabin(width_px, height_px, rng, mode)
        self._size = int(height_px * HEAD_SIZE_H) // 2 * 2
        cx, cy = int(width_px * HEAD_CENTRE[0]), int(height_px * (HEAD_CENTRE[1] + seat_shift))
        self._x0, self._y0 = cx - self._size // 2, cy - self._size // 2
        self._renders: OrderedDict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = \
            OrderedDict()

    @staticmethod
    def _cabin(w: int, h: int, rng: np.random.Generator, mode: str) -> np.ndarray:
        """Roof lining, the driver's side window, rear window, seat, torso, belt."""
        window = {"day": 170, "dusk": 90, "ir": 15}[mode]
        base = np.linspace(70, 35, h)[:, None, None] * np.ones((1, w, 3))
        frame = np.clip(base + rng.normal(0, 4, (h, w, 1)), 0, 255).astype(np.uint8)
        cv2.rectangle(frame, (int(w * 0.66), int(h * 0.06)), (int(w * 0.99), int(h * 0.58)),
                      (window, window + 5, window - 5), -1)  # side window
        cv2.rectangle(frame, (int(w * 0.05), int(h * 0.10)), (int(w * 0.28), int(h * 0.40)),
                      (window * 0.7, window * 0.7, window * 0.68), -1)  # rear window
        cx = int(w * HEAD_CENTRE[0])
        cv2.rectangle(frame, (cx - int(h * 0.16), int(h * 0.12)),
                      (cx + int(h * 0.16), int(h * 0.75)), (38, 36, 34), -1)  # seat back, headrest
        torso = np.array([[cx - int(h * 0.34), h], [cx - int(h * 0.22), int(h * 0.62)],
                          [cx + int(h * 0.22), int(h * 0.62)], [cx + int(h * 0.34), h]])
        cv2.fillConvexPoly(frame, torso, (55, 45, 40))
        cv2.line(frame, (cx + int(h * 0.2), int(h * 0.62)), (cx - int(h * 0.15), h), (25, 25, 25),
                 max(2, h // 40))  # seat belt
        return frame

    def _head(self, yaw_deg: float, pitch_deg: float) -> tuple[np.ndarray, np.ndarray]:
        key = (float(quantised_deg(yaw_deg)), float(quantised_deg(pitch_deg)))
        if key in self._renders:
            self._renders.move_to_end(key)
            return self._renders[key]
        light = IR_LIGHT if self.mode == "ir" else (0.3, -0.45, -0.85)
        look = replace(self.look, dark_skin=False) if self.mode == "ir" else self.look
        image, alpha = render_head(self._size, *key, look=look, view=self._view,
                                   light_dir=light, ambient=0.3 if self.mode == "ir" else 0.45)
        if self.mode == "ir":  # skin and hair reflect near infrared: a bright grey face
            image = np.repeat(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)[..., None] * 1.15, 3, -1)
        elif self.mode == "dusk":
            image = image * DUSK_TINT_BGR
        entry = (np.clip(image, 0, 255).astype(np.uint8), alpha[..., None].astype(np.float32))
        self._renders[key] = entry
        if len(self._renders) > CACHE_RENDERS:
            self._renders.popitem(last=False)
        return entry

    def render(self, yaw_deg: float, pitch_deg: float = 0.0) -> np.ndarray:
        """The cabin frame for a head at yaw_deg (+ = driver's left) from straight ahead."""
        frame = self._background.astype(np.float32)
        head, alpha = self._head(yaw_deg, pitch_deg)
        y0, x0, s = self._y0, self._x0, self._size
        region = frame[y0:y0 + s, x0:x0 + s]
        region[:] = region * (1 - alpha) + head * alpha
        self._count += 1
        gain = self.light * (DUSK_GAIN if self.mode == "dusk" else 1.0)
        noisy = frame * gain + self._noise[self._count % NOISE_FRAMES]
        if self.mode == "ir":
            noisy = np.repeat(noisy.mean(axis=2, keepdims=True), 3, axis=2)
        return np.clip(noisy, 0, 255).astype(np.uint8)
