"""The simulator's cars are photographs: they fill their truth box, take their colour on the paint
only, and a COCO-trained detector calls them cars."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.sim import car_sprites
from drivelake.sim.traffic import CAR_COLOURS_BGR


def test_each_sprite_is_a_car_cut_out_with_its_alpha():
    for name in ("dark_sedan", "light_sedan"):
        image = car_sprites.sprite(name)
        assert image.shape[2] == 4 and 1.3 < image.shape[1] / image.shape[0] < 2.2
        assert image[..., 3].mean() > 0.7  # the crop is mostly car
        assert image[0, 0, 3] < 0.5 and image[-1, 0, 3] < 0.5  # its corners are not


def test_a_colour_takes_the_paint_not_the_glass_or_the_lamps():
    white = car_sprites.coloured((200, 200, 205))
    grey = car_sprites.coloured((100, 100, 110))
    paint = car_sprites._paint_weight()[..., 0] > 0.9
    glass = car_sprites.sprite("light_sedan")[..., :3].mean(axis=2) < 60
    assert paint.mean() > 0.2 and glass.mean() > 0.05
    assert grey[paint][:, :3].mean() < 0.6 * white[paint][:, :3].mean()  # the paint darkened
    assert np.abs(grey[glass][:, :3] - white[glass][:, :3]).mean() < 5  # the glass did not
    assert car_sprites.coloured((30, 30, 30)) is car_sprites.sprite("dark_sedan")


def test_a_pasted_car_stays_inside_its_box_even_past_the_frame_edge():
    frame = np.full((100, 200, 3), 128, np.uint8)
    car_sprites.paste(frame, (150.2, 40.0, 260.0, 90.0), car_sprites.coloured((40, 40, 160)),
                      mirrored=True)
    changed = np.argwhere(np.any(frame != 128, axis=2))
    assert len(changed) > 1000
    assert changed[:, 1].min() >= 150 and changed[:, 0].min() >= 40 and changed[:, 0].max() < 90


@pytest.mark.parametrize("colour", CAR_COLOURS_BGR)
def test_the_default_detector_calls_a_simulated_car_a_car(colour):
    """A car 8 m ahead in the ego's lane of a rendered street (about 60 px tall at 640x360);
    the box-shaped cars drawn before scored nothing."""
    from drivelake.processors.detectors import build_detector
    from drivelake.sim.scene import SceneCamera, SceneRenderer
    from drivelake.sim.traffic import draw_car

    camera = SceneCamera(640, 360, 1.3, 100.0)
    renderer = SceneRenderer(camera, np.random.default_rng(3), [])
    frame = renderer.render(0.0)
    pose = renderer.pose(0.0)
    heading = pose[2]
    cx, cy = pose[0] + 8.0 * np.cos(heading), pose[1] + 8.0 * np.sin(heading)
    draw_car(frame, camera, pose, cx, cy, heading, colour)
    found = [d for d in build_detector().detect(frame) if d.cls in ("car", "truck")]
    assert max(d.score for d in found) > 0.5, colour
