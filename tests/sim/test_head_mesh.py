"""The simulated driver: rasteriser, mesh head, looks, cabin mounts and lights."""

from __future__ import annotations

import numpy as np
import pytest

from drivelake.sim.cabin import MOUNTS, CabinRenderer, draw_driver, quantised_deg
from drivelake.sim.head import FACE_OVAL, FACES, Look, head_mesh, projected, render_head, tucked
from drivelake.sim.raster import rasterize


def test_the_nearer_of_two_overlapping_triangles_wins_and_weights_interpolate():
    xy = np.array([[0, 0], [20, 0], [0, 20], [0, 0], [20, 0], [0, 20]], float)
    depth = np.array([5, 5, 5, 1, 1, 1], float)
    for order in ([[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]):
        index, bary = rasterize(xy, depth, np.array(order), 20, 20)
        near = order.index([3, 4, 5])
        assert (index[index >= 0] == near).all() and (index[2, 2] == near)
    # pixel (4, 2) has its centre at (4.5, 2.5): weights 1 - 0.35, 0.225, 0.125
    np.testing.assert_allclose(bary[2, 4], [1 - 4.5 / 20 - 2.5 / 20, 4.5 / 20, 2.5 / 20])
    assert index[19, 19] == -1  # outside the triangle


@pytest.mark.parametrize("face", FACES)
def test_the_skull_never_stands_in_front_of_the_face(face):
    mesh = head_mesh(Look(face))
    face_v = mesh.vertices[:468]
    skull = np.random.default_rng(0).uniform([-1, -1, -2], [1, 1, 0], (500, 3))
    pushed = tucked(skull, face_v, mesh.triangles[(mesh.triangles < 468).all(axis=1)])
    assert (pushed[:, 2] >= skull[:, 2]).all()
    inside = (np.abs(skull[:, 0]) < 0.3) & (np.abs(skull[:, 1]) < 0.3)  # behind the nose
    assert (pushed[inside, 2] > face_v[:, 2].min()).all()


def _face_pixels(look: Look) -> np.ndarray:
    image, alpha = render_head(200, 0.0, look=look)
    return image[alpha > 0.99]


def test_looks_change_the_drawn_face():
    plain = _face_pixels(Look("hopper"))
    assert _face_pixels(Look("hopper", dark_skin=True)).mean() < 0.7 * plain.mean()
    glasses, _ = render_head(200, 0.0, look=Look("astronaut", glasses=True))
    bare, bare_alpha = render_head(200, 0.0, look=Look("astronaut"))
    assert np.abs(glasses - bare).max() > 60  # dark frames on the face
    cap, _ = render_head(200, 0.0, look=Look("astronaut", cap=True))
    assert np.abs(cap[:60] - bare[:60]).mean() > 10  # the cap and its brim on top
    bigger = render_head(200, 0.0, look=Look("astronaut", size=1.1))[1]
    assert bigger.sum() > 1.15 * bare_alpha.sum()  # 1.1 x the size: 1.21 x the area


def test_a_face_outline_is_a_ring_of_the_mesh():
    assert len(set(FACE_OVAL)) == len(FACE_OVAL) == 36 and max(FACE_OVAL) < 468


def test_drivers_take_every_face_in_both_skin_tones():
    drivers = [draw_driver(np.random.default_rng(p), p) for p in range(6)]
    assert {(d.look.face, d.look.dark_skin) for d in drivers} == {
        (f, t) for f in FACES for t in (False, True)}
    assert all(abs(d.seat_shift) <= 0.04 for d in drivers)


def test_an_infrared_cabin_is_grey_and_a_dusk_cabin_darker_and_noisier_than_day():
    renderers = {mode: CabinRenderer(320, 180, np.random.default_rng(0), 0.0, 1.0, Look(), 0.0,
                                     mode) for mode in ("day", "dusk", "ir")}
    frames = {mode: r.render(0.0).astype(float) for mode, r in renderers.items()}
    assert np.abs(frames["ir"][..., 0] - frames["ir"][..., 2]).max() == 0
    assert frames["dusk"].mean() < 0.9 * frames["day"].mean()
    noise = {m: float(np.std(r.render(0.0) - frames[m])) for m, r in renderers.items()}
    assert noise["dusk"] > 1.5 * noise["day"]  # auto-exposure's gain: more sensor noise
    dark = CabinRenderer(320, 180, np.random.default_rng(0), 0.0, 1.0, Look(dark_skin=True), 0.0,
                         "ir").render(0.0).astype(float)
    assert np.abs(dark - frames["ir"]).max() == 0  # skin tones alike in near infrared
    with pytest.raises(ValueError, match="cabin light 'night'"):
        CabinRenderer(320, 180, np.random.default_rng(0), mode="night")


def test_a_camera_above_the_driver_sees_the_face_lower_and_a_dash_camera_higher():
    def nose_row(mount: str) -> float:
        r = CabinRenderer(320, 180, np.random.default_rng(0), 0.0, 1.0, Look("hopper"),
                          MOUNTS[mount].tilt_deg)
        nose = head_mesh(Look("hopper")).vertices[1:2]
        return float(projected(nose, r._view, 200)[0][0, 1])

    assert MOUNTS["a_pillar"].tilt_deg > 0 > MOUNTS["dash"].tilt_deg
    assert nose_row("a_pillar") > nose_row("windscreen") > nose_row("dash") + 10


def test_the_truth_is_on_the_render_grid():
    got = quantised_deg(np.array([0.26, -0.24, 44.9, -135.1]))
    np.testing.assert_array_equal(got, [0.5, -0.0, 45.0, -135.0])
