"""Stop lines and motion on real footage (../shared/realdata), against what the samples show.

- Udacity `solidWhiteRight.mp4` (960x540, 25 fps): a highway, no intersection. It has no speed
  overlay, so the drive is given a steady 27 m/s (the distance rules then can pass).
- VTTI `Signalized_left_turn_yarbus.mp4` (2 fps renderings of a SHRP2-style forward view): a
  signalised left turn (the file's name is its truth). The forward view sits in the plot area.
- ApolloScape road05 Camera_5 stills (about one per second, none while stopped): run A goes
  straight through a signalised intersection; run B turns. SOURCE.md's observer calls run B a
  left turn, but its frames show a right one: the corner building ahead-right in 065504401 is
  on the left in 065507411, and the tower at the right edge has swung to the middle.
"""

from __future__ import annotations

import datetime as dt

import cv2
import numpy as np
import pytest

from drivelake.ingest.profile import camera_section
from drivelake.media.video import iter_frames
from drivelake.processors.base import DriveContext
from drivelake.processors.motion import Motion
from drivelake.processors.stoplines import StopLines
from tests.conftest import REALDATA, need_real

APOLLO = REALDATA / "apolloscape-road05-subset/ColorImage_road05"

UDACITY = REALDATA / "udacity-lanelines/test_videos/solidWhiteRight.mp4"
VTTI_LEFT = REALDATA / "vtti-signalized-turns/Videos/Signalized_left_turn_yarbus.mp4"
VTTI_VIEW = (slice(46, 240), slice(50, 318))  # the forward view inside the 576x288 rendering


def _context(width_px: int, height_px: int, n: int, fps: float, speed_mps: float,
             profile: dict) -> DriveContext:
    t_s = 1.7e9 + np.arange(n) / fps
    return DriveContext("P01", "real", "scene", fps, width_px, height_px, t_s,
                        speed_mps * (t_s - t_s[0]), np.full(n, speed_mps),
                        camera_section("scene", {"size_px": [width_px, height_px], **profile}))


def _feed(processors, grays) -> None:
    for k, gray in enumerate(grays):
        for proc in processors:
            proc.frame(k, gray)


def test_the_highway_clip_has_no_stop_line_and_no_turn():
    grays = [cv2.cvtColor(f.bgr(), cv2.COLOR_BGR2GRAY) for f in iter_frames([need_real(UDACITY)])]
    ctx = _context(960, 540, len(grays), 25.0, 27.0,
                   {"stopline": {"box_px": [355, 470, 605, 520]}})  # the paper's ROI, bottom centre
    stoplines, motion = StopLines(ctx), Motion(ctx)
    _feed((stoplines, motion), grays)
    window = [(0, len(grays) - 1)]
    assert stoplines.finish(window)["stopline_crossings"].num_rows == 0
    out = motion.finish(window)
    assert out["turns"].num_rows == 0
    assert np.nanmax(np.abs(out["motion"].column("yaw_rate_dps").to_numpy())) < 3.0


def test_the_signalised_left_turn_moves_the_view_right_at_two_frames_a_second():
    cap = cv2.VideoCapture(str(need_real(VTTI_LEFT)))
    grays = []
    while (frame := cap.read())[0]:
        grays.append(cv2.cvtColor(frame[1][VTTI_VIEW], cv2.COLOR_BGR2GRAY))
    h, w = grays[0].shape
    # the band between the sky and the hood (and the frame counter below it)
    motion = Motion(_context(w, h, len(grays), 2.0, 5.0, {"motion": {"rows_px": [20, 145]}}))
    _feed((motion,), grays)
    m1 = np.array([motion.m1.get(k, np.nan) for k in range(len(grays))])
    waiting, turning = m1[1:150], m1[180:230]  # at the light, then through the turn
    assert abs(np.nanmedian(waiting)) < 0.3
    assert np.nanmedian(turning) > 1.5  # left = the scene slides right = positive M1
    assert (turning > 0).mean() > 0.8


def _apollo_run(first: int, last: int):
    """The stills of one run (sorted index range), 1692 px wide, and their capture times."""
    files = sorted(need_real(APOLLO).glob("*_Camera_5.jpg"))[first:last + 1]
    stamps = [dt.datetime.strptime(f.name[:16], "%y%m%d_%H%M%S%f").replace(tzinfo=dt.UTC)
              for f in files]
    grays = [cv2.cvtColor(cv2.resize(cv2.imread(str(f)), (1692, 1355),
                                     interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2GRAY)
             for f in files]
    return files, np.array([s.timestamp() for s in stamps]), grays


@pytest.mark.parametrize("run, turns", [((0, 15), []), ((16, 29), [("right", "065507411")])])
def test_apolloscape_stills_go_straight_then_turn_right(run, turns):
    files, t_s, grays = _apollo_run(*run)
    n = len(grays)
    ctx = DriveContext("P01", "apollo", "scene", 1 / float(np.median(np.diff(t_s))), 1692, 1355,
                       t_s, 5.0 * (t_s - t_s[0]), np.full(n, 5.0),
                       camera_section("scene", {"size_px": [1692, 1355],
                                                "camera": {"hfov_deg": 60.0}}))
    motion = Motion(ctx)  # under 5 frames a second: matched features, not dense flow
    _feed((motion,), grays)
    found = motion.finish([(0, n - 1)])["turns"].to_pylist()
    assert [(t["direction"], files[t["peak_frame"]].name[7:16]) for t in found] == turns


def test_apolloscape_stop_line_shows_in_the_roi_on_the_one_still_that_holds_it():
    # ~1 still a second: run A's stop line (0.09 of white above the asphalt) is in the ROI
    # just above the hood only on 065117344; the plain approach stills before it show none.
    # No 5-frame chain can form at this rate, so this is per-frame evidence, not a crossing.
    files, _, grays = _apollo_run(0, 15)
    h_px, w_px = grays[0].shape
    scale = h_px / 1080
    bottom = round(2380 / 2710 * h_px)  # the hood's edge in these frames
    roi = [round(w_px / 2 - 250 * scale), bottom - round(100 * scale),
           round(w_px / 2 + 250 * scale), bottom]
    ctx = _context(w_px, h_px, len(grays), 1.0, 8.0, {"stopline": {"box_px": roi}})
    stoplines = StopLines(ctx)
    _feed((stoplines,), grays)
    with_peak = {files[p["frame"]].name[7:16] for p in stoplines.peaks}
    assert "065117344" in with_peak
    approach = {f.name[7:16] for f in files[7:12]}  # 065100221 .. 065114652: lanes, arrows
    assert not with_peak & approach
    line = [p for p in stoplines.peaks if files[p["frame"]].name[7:16] == "065117344"]
    assert all(p["row_px"] > p["roi_height_px"] / 2 for p in line)  # in the lower half
