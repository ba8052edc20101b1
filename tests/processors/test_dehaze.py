"""The veil lifted off a scene frame: glare undone where the scene holds dark pixels, night
frames left alone."""

from __future__ import annotations

import cv2
import numpy as np

from drivelake.processors.dehaze import dehazed, veil


def _clear_scene(w: int = 960, h: int = 540) -> np.ndarray:
    """A textured street: facades with dark windows, a grey road, a signal head with a lit green
    lamp against a pale sky."""
    rng = np.random.default_rng(0)
    frame = np.empty((h, w, 3), np.uint8)
    frame[: h // 2] = (235, 215, 200)  # sky
    frame[h // 2:] = (90, 95, 100)  # road
    blocks = rng.integers(20, 200, (h // 20, w // 20, 3)).astype(np.uint8)
    facade = cv2.resize(blocks, (w, h), interpolation=cv2.INTER_NEAREST)
    frame[h // 4: h // 2, : w // 3] = facade[h // 4: h // 2, : w // 3]
    frame[h // 4: h // 2, 2 * w // 3:] = facade[h // 4: h // 2, 2 * w // 3:]
    cv2.rectangle(frame, (470, 120), (490, 170), (25, 25, 25), -1)  # housing
    cv2.circle(frame, (480, 160), 6, (60, 230, 40), -1)  # green lamp
    return frame


def _veiled(clear: np.ndarray, peak: float, base: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Sun glare as the simulator draws it, pulled toward white around the sun's image, over
    an even `base` veil (light scattered across the whole windscreen)."""
    h, w = clear.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r = np.hypot(xx - 0.5 * w, yy - 0.3 * h) / (0.45 * w)
    v = np.clip(base + peak * np.exp(-2 * r * r) + 0.25 * peak * np.exp(-r), 0, 0.9)[..., None]
    return (clear * (1 - v) + 255 * v).astype(np.uint8), v[..., 0]


def test_a_veil_over_a_scene_with_dark_detail_everywhere_is_measured_and_lifted():
    """Where the prior holds (every patch has a dark pixel), the veil found is most of the veil
    drawn, never more (smoothed, and 5% left in), and the scene comes back to within a fraction
    of the error the veil made."""
    rng = np.random.default_rng(2)
    blocks = rng.integers(0, 255, (54, 96, 3)).astype(np.uint8)
    clear = cv2.resize(blocks, (960, 540), interpolation=cv2.INTER_NEAREST)
    foggy, truth_v = _veiled(clear, 0.4, base=0.25)
    found_v = veil(foggy)
    core = truth_v > 0.4  # around the sun, where the veil hides most
    found, drawn = np.median(found_v[core]), np.median(truth_v[core])
    assert 0.7 * drawn < found <= drawn, (found, drawn)
    lifted = dehazed(foggy)
    before = np.abs(foggy.astype(int) - clear).mean()
    after = np.abs(lifted.astype(int) - clear).mean()
    assert after < 0.5 * before, (before, after)


def test_the_housing_and_lamp_regain_contrast_and_colour():
    clear = _clear_scene()
    foggy, _ = _veiled(clear, 0.6)
    lifted = dehazed(foggy)

    def housing_contrast(img):
        gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
        return gray[100:110, 470:490].mean() - gray[125:140, 472:488].mean()  # sky - housing

    def lamp_saturation(img):
        return cv2.cvtColor(img, cv2.COLOR_BGR2HSV)[158:162, 478:482, 1].mean()

    assert housing_contrast(lifted) > 2 * housing_contrast(foggy)
    assert lamp_saturation(lifted) > 1.5 * lamp_saturation(foggy)


def test_a_night_frame_passes_unchanged():
    rng = np.random.default_rng(1)
    night = np.clip(rng.normal(18, 6, (540, 960, 3)), 0, 255).astype(np.uint8)
    cv2.circle(night, (480, 160), 6, (40, 40, 255), -1)  # a red lamp
    assert veil(night) is None and dehazed(night) is night


def test_a_clear_day_under_a_bright_sky_is_not_lifted():
    """The sky's dark channel is bright, but the ground's detail below it is not: no veil
    lies over the whole frame, so nothing is lifted; the same frame under glare is."""
    rng = np.random.default_rng(3)
    frame = cv2.resize(rng.integers(0, 200, (27, 96, 3)).astype(np.uint8), (960, 540),
                       interpolation=cv2.INTER_NEAREST)
    frame[:220] = (235, 215, 200)  # sky over 40% of the frame
    assert veil(frame) is None and dehazed(frame) is frame
    foggy, _ = _veiled(frame, 0.5)
    assert veil(foggy) is not None
