"""A photo-textured 3D head for the cabin camera, ray-cast at any yaw and pitch.

The head is a union of ellipsoids (skull, nose, two ears) seen by an orthographic camera (the
driver sits ~0.7 m away: perspective is mild). The face photo (`assets/face_texture.png`, made
by `scripts/make_face_texture.py` from an Apache-2.0 driver frame) is projected frontally onto
the front of the skull and nose; the back of the head is hair. Lambertian shading from the
surface normals gives the 3D cues (nose profile, cheek falloff) that a pose model reads.
Yaw is positive to the driver's left (the face turns toward image right); pitch positive up.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Final, NamedTuple

import cv2
import numpy as np

TEXTURE: Final = Path(__file__).with_name("assets") / "face_texture.png"
# the skull's frontal ellipse inside the texture, as shares of its width and height
TEXTURE_U_SPAN: Final = (0.10, 0.90)
TEXTURE_V_SPAN: Final = (0.02, 0.86)
HAIR_BGR: Final = np.array([28.0, 36.0, 46.0])
LIGHT: Final = np.array([0.0, -0.35, 0.94]) / np.linalg.norm([0.0, -0.35, 0.94])
# the photo's left/right edges wrap this far around the head: its eyes land at ~30 deg azimuth
PHOTO_AZIMUTH_DEG: Final = 60.0
AMBIENT: Final = 0.45


class Ellipsoid(NamedTuple):
    centre: tuple[float, float, float]  # head coordinates, in skull half-widths
    axes: tuple[float, float, float]
    textured: bool  # face photo on its front; else skin tone


# head coordinates: x to image right when frontal, y down, z out of the face toward the camera
# a head is ~1.3x as long front to back as it is wide; the nose stands out ~0.4 half-widths
SKULL: Final = Ellipsoid((0.0, 0.0, 0.0), (1.0, 1.3, 1.3), True)
PARTS: Final = (SKULL,
                Ellipsoid((0.0, 0.12, 1.13), (0.12, 0.30, 0.45), True),  # nose
                Ellipsoid((-0.95, 0.08, -0.12), (0.10, 0.24, 0.16), False),  # ears
                Ellipsoid((0.95, 0.08, -0.12), (0.10, 0.24, 0.16), False))


@cache
def _texture() -> np.ndarray:
    image = cv2.imread(str(TEXTURE))
    if image is None:
        raise FileNotFoundError(f"{TEXTURE}: face texture missing")
    return image.astype(np.float32)


def rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Head -> camera rotation: pitch about x (chin up), then yaw about the vertical."""
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    return ry @ rx


def _hit(part: Ellipsoid, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Ray parameter of the camera-side hit per pixel (-inf where the ray misses)."""
    a = np.asarray(part.axes)
    o = (origin - np.asarray(part.centre)) / a
    d = direction / a
    qa = float(d @ d)
    qb = 2.0 * (o @ d)
    qc = (o * o).sum(axis=-1) - 1.0
    disc = qb * qb - 4 * qa * qc
    t = (-qb + np.sqrt(np.clip(disc, 0, None))) / (2 * qa)
    return np.where(disc >= 0, t, -np.inf)


def render_head(size_px: int, yaw_deg: float, pitch_deg: float = 0.0,
                skin_bgr: tuple[float, float, float] = (70, 90, 120),
                ) -> tuple[np.ndarray, np.ndarray]:
    """BGR image and coverage mask (size_px square) of the head; the skull spans ~60% of it."""
    r = rotation(yaw_deg, pitch_deg)
    half = size_px / 2
    scale = size_px * 0.3  # pixels per skull half-width
    ys, xs = np.mgrid[0:size_px, 0:size_px]
    world = np.stack([(xs - half) / scale, (ys - half) / scale, np.zeros_like(xs, float)], -1)
    origin = world @ r  # world -> head coordinates: r^T applied to each row vector
    direction = r.T @ np.array([0.0, 0.0, 1.0])  # rays run along world +z toward the camera
    hits = np.stack([_hit(p, origin, direction) for p in PARTS])
    part = hits.argmax(axis=0)
    t = hits.max(axis=0)
    mask = np.isfinite(t)
    t = np.where(mask, t, 0.0)
    point = origin + t[..., None] * direction
    centres = np.asarray([p.centre for p in PARTS])[part]
    axes = np.asarray([p.axes for p in PARTS])[part]
    normal_head = (point - centres) / axes ** 2
    normal = normal_head @ r.T
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True) + 1e-9
    shade = AMBIENT + (1 - AMBIENT) * np.clip(normal @ LIGHT, 0, 1)

    tex = _texture()
    th, tw = tex.shape[:2]
    # the photo wraps around the vertical axis linearly in azimuth, so a turned head shows
    # the photo's cheeks and hair on its side rather than one stretched edge column
    azimuth = np.degrees(np.arctan2(point[..., 0] / SKULL.axes[0], point[..., 2] / SKULL.axes[2]))
    u = np.clip(azimuth / PHOTO_AZIMUTH_DEG, -1, 1) / 2 + 0.5
    v = (point[..., 1] / SKULL.axes[1] + 1) / 2
    tx = (TEXTURE_U_SPAN[0] + u * (TEXTURE_U_SPAN[1] - TEXTURE_U_SPAN[0])) * (tw - 1)
    ty = (TEXTURE_V_SPAN[0] + v * (TEXTURE_V_SPAN[1] - TEXTURE_V_SPAN[0])) * (th - 1)
    photo = cv2.remap(tex, tx.astype(np.float32), ty.astype(np.float32), cv2.INTER_LINEAR,
                      borderMode=cv2.BORDER_REPLICATE)
    textured = np.asarray([p.textured for p in PARTS])[part]
    # front of the head shows the photo, fading into hair toward the back
    front = np.clip((PHOTO_AZIMUTH_DEG - np.abs(azimuth)) / 25.0, 0, 1)[..., None]
    base = np.where(textured[..., None], front * photo + (1 - front) * HAIR_BGR,
                    np.asarray(skin_bgr, float))
    image = np.clip(base * shade[..., None], 0, 255)
    image[~mask] = 0
    return image.astype(np.uint8), mask
