"""The default object detector on real footage (../shared/realdata), cleaned as `objects` is,
and on a simulated night approach to a stop sign.

- Udacity `test_video.mp4` (1280x720, 25 fps, 38 frames): a highway; a black and a white car
  ahead on our carriageway in every frame, far cars a few pixels tall, and (from frame ~20)
  cars on the other carriageway mostly hidden by the central barrier. Counted by eye on frames
  0, 4, ..., 36: the vehicles right of x = 600 (the barrier meets the horizon near x = 620)
  whose box would be at least 30 px tall: 2 in each.
- ApolloScape road05 Camera_5 stills at 1920x1534: the ego's own dark hood fills the bottom,
  its top edge at row ~1340 right of x = 500 and ~1420 from x = 300 (by eye); left of that a
  car alongside can reach the bottom edge.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from drivelake.evaluation.objects import iou
from drivelake.media.video import iter_frames
from drivelake.processors.detection_filters import VEHICLE_CLASSES, Cleaned, EgoMask
from drivelake.processors.hood import HoodRows
from drivelake.processors.objects import Objects, detector_for
from tests.conftest import REALDATA, need_real

UDACITY_CARS = REALDATA / "udacity-vehicle-detection/test_video.mp4"
APOLLO = REALDATA / "apolloscape-road05-subset/ColorImage_road05"
EYE_COUNTS = {frame: 2 for frame in range(0, 38, 4)}  # vehicles ahead, right of x = 600, >= 30 px
APOLLO_HOOD_PX = ((500, 1340, 1920, 1534), (300, 1420, 500, 1534))  # at 1920x1534, by eye


@pytest.fixture(scope="module")
def default_detector():
    return Cleaned(detector_for(Objects.defaults))


def _vehicles(detections):
    return [d for d in detections if d.cls in VEHICLE_CLASSES]


def test_udacity_clip_has_one_box_per_car_and_the_counts_made_by_eye(default_detector):
    counts = {}
    for frame in iter_frames([need_real(UDACITY_CARS)]):
        boxes = [(d.x0_px, d.y0_px, d.x1_px, d.y1_px)
                 for d in _vehicles(default_detector.detect(frame.bgr()))]
        doubles = [(a, b) for i, a in enumerate(boxes) for b in boxes[:i] if iou(a, b) > 0.5]
        assert not doubles, f"frame {frame.index}: two boxes on one vehicle {doubles}"
        if frame.index in EYE_COUNTS:
            counts[frame.index] = sum(1 for x0, y0, x1, y1 in boxes
                                      if (x0 + x1) / 2 > 600 and y1 - y0 >= 30)
    assert counts == EYE_COUNTS


@pytest.fixture(scope="module")
def apollo_frames():
    files = sorted(need_real(APOLLO).glob("*_Camera_5.jpg"))
    return [cv2.resize(cv2.imread(str(f)), (1920, 1534)) for f in files]


def test_no_box_on_the_apolloscape_hood(default_detector, apollo_frames):
    hood = EgoMask(boxes_px=APOLLO_HOOD_PX)
    on_hood = [(k, d) for k, image in enumerate(apollo_frames)
               for d in default_detector.detect(image) if hood.share(d) >= 0.5]
    assert on_hood == []


def test_the_apolloscape_hood_estimate_lies_on_the_hood(apollo_frames):
    rows = HoodRows(fps=1.0)
    for k, image in enumerate(apollo_frames):
        rows.add(k, cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    row = rows.hood_row_px()
    assert row is not None and APOLLO_HOOD_PX[0][1] <= row <= 1534 * 0.97  # on it, not past it


def test_a_stop_sign_at_night_is_missed_by_the_full_frame_pass_and_found_by_the_tiles():
    """The simulator's night approach (headlights, dark sky, sensor noise, the sign's face
    returning the beams) to a stop sign 12-20 m ahead at 1920x1080: YOLOX-Nano on the whole
    frame finds none; the default adds 3 tiles across the upper frame (the right one at 2.7x
    the scale: the paper's right-half second pass) and finds it on the right half every time.
    (At 8 m the whole-frame pass finds the retroreflecting face too.)"""
    from drivelake.processors.yolox import YoloxOnnx
    from drivelake.sim.lighting import Lighting
    from drivelake.sim.scene import SceneCamera, SceneRenderer
    from drivelake.sim.world import Intersection

    camera = SceneCamera(1920, 1080)
    sign = Intersection("S", 80.0, 88.0, True, 1.0, "stop_sign")
    night = Lighting("night", 0.15, 0.85, 0.0, 4.0, 0.3, (1.0, 1.0, 1.05))
    renderer = SceneRenderer(camera, np.random.default_rng(0), [sign], lighting=night)
    default = detector_for(Objects.defaults)
    for ahead_m in (12.0, 16.0, 20.0):
        frame = renderer.render(80.0 - 0.3 - ahead_m)
        assert not [d for d in YoloxOnnx().detect(frame) if d.cls == "stop sign"], ahead_m
        signs = [d for d in default.detect(frame) if d.cls == "stop sign"]
        assert len(signs) == 1 and signs[0].x0_px > 960, ahead_m


@pytest.mark.parametrize("glare", [0.5, 0.6, 0.7])
def test_a_signal_head_washed_out_by_glare_is_found_once_the_veil_is_lifted(glare):
    """The simulator's sun glare over an approach to a signal head 15-20 m ahead at 960x540:
    with `dehaze = 0` the objects processor finds it on none of the frames (one at glare 0.5); with
    the default it finds every one (scores 0.49-0.75 when written)."""
    from drivelake.ingest.profile import CameraSpec
    from drivelake.processors.base import DriveContext
    from drivelake.sim.optics import Windscreen
    from drivelake.sim.scene import SceneCamera, SceneRenderer
    from drivelake.sim.world import Intersection

    camera = SceneCamera(960, 540)
    light = Intersection("L", 80.0, 88.0, True, 1.0, "traffic_light")
    renderer = SceneRenderer(camera, np.random.default_rng(0), [light])
    windscreen = Windscreen(glare, (0.5, 0.3))
    frames = [windscreen.apply(renderer.render(80.0 - 0.3 - ahead_m), 0.0)
              for ahead_m in (15.0, 20.0)]

    def lights_found(dehaze: int) -> int:
        ctx = DriveContext("p", "d", "scene", 1.0, 960, 540, np.arange(2.0), np.zeros(2),
                           np.full(2, 5.0), CameraSpec((960, 540), "scene*"))
        proc = Objects(ctx, {"dehaze": dehaze, "estimate_hood": 0})
        for k, bgr in enumerate(frames):
            proc.frame(k, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), bgr)
        return len({r["frame"] for r in proc.rows if r["class"] == "traffic light"})

    assert lights_found(0) <= (1 if glare == 0.5 else 0)
    assert lights_found(1) == 2
