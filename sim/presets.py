"""Difficulty presets of the simulator: how faint the paint, how noisy the GPS, how laggy the
speed overlay, how the route and the weather treat the cameras. `default` is the paper's mix
of signage and manoeuvres; `hard` adds faded and worn lines, glare, wipers, piecemeal turns,
back-to-back intersections, more uncontrolled straight-throughs, dusk and night drives, and
a wider spread of cameras (mount height, field of view, pitch, hood line), overlay lags and
compression."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final


@dataclass(frozen=True)
class Preset:
    name: str
    line_contrasts: tuple[float, ...] = (0.0, 0.35, 0.7, 1.0)  # 0 = no line painted
    line_weights: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4)
    halt_share: float = 0.5  # of intersections where the ego halts at the line
    gps_noise_m: float = 2.5
    gps_outlier_share: float = 0.03  # fixes thrown 15-30 m
    speed_lag_s: tuple[float, float] = (0.3, 1.0)  # shown speed trails the true speed
    cabin_light: tuple[float, float] = (0.6, 1.0)  # range of the cabin's brightness factor
    camera_offset_deg: tuple[float, float] = (8.0, 22.0)  # cabin camera off the straight-ahead
    maneuver_weights: tuple[float, float, float] = (0.24, 0.28, 0.48)  # left, right, straight
    curve_share: float = 0.3  # of legs between intersections that bend gently
    # of intersections with room for zebra bars before the cross street
    crosswalk_share: float = 0.35
    arrow_share: float = 0.3  # of approaches with a lane arrow before the stop line
    text_share: float = 0.2  # of the others with "STOP" painted before the line
    spacing_m: tuple[float, float] = (120.0, 220.0)  # node to node along the route
    piecemeal_share: float = 0.1  # of turns taken in two halves with a creep between
    worn_share: float = 0.15  # of painted stop lines with pieces worn away
    glare_share: float = 0.0  # of drives with a low sun in the scene camera
    wiper_share: float = 0.0  # of drives with wipers sweeping the windscreen
    lead_share: float = 0.3  # of red lights where a car already waits at the line
    # each participant's vehicle (sim.vehicle): the scene camera's mount and lens, the encoder
    camera_height_m: tuple[float, float] = (1.2, 1.5)
    hfov_deg: tuple[float, float] = (100.0, 130.0)
    horizon_share: tuple[float, float] = (0.38, 0.46)  # pitch: horizon row / frame height
    hood_past_bumper_m: tuple[float, float] = (0.5, 2.5)  # nearest ground seen over the hood
    crf: tuple[int, int] = (21, 27)  # H.264 quality: higher is more compressed
    # each drive's light (sim.lighting)
    dusk_share: float = 0.15
    night_share: float = 0.15
    vignette: tuple[float, float] = (0.0, 0.25)
    # the study's map (sim.osm_world): share of intersections whose control the map gets wrong
    map_wrong_share: float = 0.15


PRESETS: Final[dict[str, Preset]] = {
    "easy": Preset("easy", line_contrasts=(1.0,), line_weights=(1.0,), gps_noise_m=1.0,
                   gps_outlier_share=0.0, speed_lag_s=(0.3, 0.3), cabin_light=(0.9, 1.0),
                   camera_offset_deg=(0.0, 0.0), curve_share=0.0,
                   crosswalk_share=0.0, arrow_share=0.0, text_share=0.0, worn_share=0.0,
                   piecemeal_share=0.0, camera_height_m=(1.3, 1.3), hfov_deg=(120.0, 120.0),
                   horizon_share=(0.42, 0.42), hood_past_bumper_m=(0.9, 0.9), crf=(23, 23),
                   dusk_share=0.0, night_share=0.0, vignette=(0.0, 0.0),
                   map_wrong_share=0.0),
    "default": Preset("default"),
    "hard": Preset("hard", line_contrasts=(0.0, 0.35, 0.5, 0.7),
                   line_weights=(0.25, 0.35, 0.25, 0.15),
                   halt_share=0.6, gps_noise_m=4.0, gps_outlier_share=0.08,
                   speed_lag_s=(0.2, 1.5), camera_height_m=(1.1, 1.7), hfov_deg=(90.0, 140.0),
                   horizon_share=(0.34, 0.50), hood_past_bumper_m=(0.3, 4.0), crf=(25, 33),
                   dusk_share=0.2, night_share=0.3, vignette=(0.1, 0.45),
                   cabin_light=(0.3, 0.6), camera_offset_deg=(15.0, 30.0), curve_share=0.6,
                   maneuver_weights=(0.2, 0.2, 0.6), spacing_m=(95.0, 160.0), piecemeal_share=0.4,
                   worn_share=0.5, glare_share=0.5, wiper_share=0.5,
                   map_wrong_share=0.3),
}
