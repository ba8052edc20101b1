"""Head pose: angle conventions, box tracking, forward offset, real frames, bad models."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from drivelake.ingest.profile import CameraSpec
from drivelake.processors.base import DriveContext
from drivelake.processors.engine import cabin_windows
from drivelake.processors.faces import FaceBox
from drivelake.processors.headpose import (
    EXPOSURE_PERCENTILE,
    Headpose,
    HeadposeEstimator,
    HeadTracker,
    estimates_in,
    exposed_lab,
    forward_offset_deg,
    iou,
    pick_face,
    square_box,
)
from drivelake.processors.model_cache import ModelError
from drivelake.processors.pose_models import RotationOnnx, Whenet, euler_from_matrix
from tests.conftest import DRIVER_FRAMES, need_models, need_real


def _rot(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """Ry(yaw) Rx(-pitch) Rz(roll): the composition euler_from_matrix documents."""
    y, p, r = (math.radians(a) for a in (yaw_deg, -pitch_deg, roll_deg))
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return ry @ rx @ rz


@pytest.mark.parametrize("yaw, pitch, roll", [(0, 0, 0), (35, -10, 5), (-120, 20, -15),
                                              (170, 5, 0), (-95, -30, 10)])
def test_rotation_matrix_angles_round_trip_over_the_full_yaw_circle(yaw, pitch, roll):
    got = euler_from_matrix(_rot(yaw, pitch, roll))
    np.testing.assert_allclose(got, (yaw, pitch, roll), atol=1e-9)


def test_forward_offset_is_the_mode_of_yaw_at_speed_not_the_mean():
    rng = np.random.default_rng(0)
    yaw = 12.0 + rng.normal(0, 2, 900)
    yaw[100:160] = 60.0  # scans to the left
    yaw[400:430] = -45.0
    speed = np.full(900, 12.0)
    speed[700:] = 0.0  # at a halt the driver looks elsewhere
    yaw[700:] = -30.0
    assert forward_offset_deg(yaw, speed, 8.0, 30) == pytest.approx(12.0, abs=0.5)


def test_forward_offset_uses_all_frames_when_too_few_are_at_speed():
    yaw = np.full(100, -7.0)
    assert forward_offset_deg(yaw, np.zeros(100), 8.0, 30) == pytest.approx(-7.0)
    assert forward_offset_deg(np.full(5, np.nan), np.zeros(5), 8.0, 30) == 0.0


def test_the_track_continues_with_the_overlapping_face_not_the_most_confident():
    last = FaceBox(100, 100, 200, 220, 0.9)
    near = FaceBox(110, 105, 205, 225, 0.6)
    far = FaceBox(300, 100, 400, 220, 0.95)
    assert pick_face([far, near], last) is near
    assert pick_face([far, near], None) is far
    assert pick_face([], last) is None


class _Scripted:
    def __init__(self, answers):
        self.answers = list(answers)

    def detect(self, _img):
        return self.answers.pop(0)


def test_a_lost_face_carries_the_last_box_and_before_any_face_the_whole_crop():
    face = FaceBox(50, 40, 150, 160, 0.8)
    tracker = HeadTracker(_Scripted([[], [face], [], []]), 400, 300)
    crop = np.zeros((300, 400, 3), np.uint8)
    assert tracker.box(crop) == (FaceBox(0, 0, 400, 300, 0.0), "crop")
    assert tracker.box(crop) == (face, "face")
    assert tracker.box(crop) == (face, "tracked")
    assert tracker.box(crop) == (face, "tracked")


def test_the_pose_crop_is_a_loose_square_clipped_to_the_head_crop():
    assert square_box(FaceBox(100, 100, 200, 220, 1.0), 1.5, 400, 300) == (60, 70, 240, 250)
    assert square_box(FaceBox(0, 0, 100, 100, 1.0), 1.5, 400, 300) == (0, 0, 125, 125)


def test_cabin_windows_cover_the_scene_windows_time_span():
    scene_ts = np.arange(300) / 30.0
    cabin_ts = 0.01 + np.arange(150) / 15.0
    assert cabin_windows([(30, 59), (210, 239)], scene_ts, cabin_ts) == [(15, 29), (105, 119)]
    unfitted = cabin_ts.copy()
    unfitted[3] = np.nan
    assert cabin_windows([(30, 59)], scene_ts, unfitted) == [(0, 149)]


def _ctx(box, size=(1280, 720)):
    return DriveContext("p", "d", "cabin", 30.0, 640, 360, np.empty(0), np.empty(0), np.empty(0),
                        CameraSpec(size, "cabin*", head_crop_box_px=box))


def test_a_head_crop_outside_the_frame_is_refused_by_name():
    with pytest.raises(ValueError, match=r"\[cabin.head_crop\] box_px .* outside the 640x360"):
        Headpose(_ctx([900, 100, 1400, 400]))


def test_a_missing_or_invalid_pose_model_is_refused_by_path(tmp_path):
    with pytest.raises(ModelError, match="nowhere.onnx: WHENet head-pose model not found"):
        Whenet(tmp_path / "nowhere.onnx")
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(ModelError, match="junk.onnx: not a usable"):
        RotationOnnx(junk)
    with pytest.raises(ModelError, match="needs pose_model_path"):
        RotationOnnx("")


def test_a_rotation_matrix_model_plugs_in_by_config(tmp_path):
    """A tiny ONNX graph that always answers one rotation, as a 6DRepNet360 export would."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    r = _rot(-100.0, 10.0, 0.0).astype(np.float32)[None]
    graph = helper.make_graph(
        [helper.make_node("ReduceMean", ["x"], ["m"], keepdims=0),
         helper.make_node("Mul", ["m", "zero"], ["z"]),
         helper.make_node("Add", ["R", "z"], ["rot"])],
        "fixed", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, 224, 224])],
        [helper.make_tensor_value_info("rot", TensorProto.FLOAT, [1, 3, 3])],
        [numpy_helper.from_array(r, "R"), numpy_helper.from_array(np.float32(0), "zero")])
    path = tmp_path / "rot.onnx"
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, path)
    pose = RotationOnnx(path).estimate(np.zeros((80, 60, 3), np.uint8))
    assert (pose.yaw_deg, pose.pitch_deg) == pytest.approx((-100.0, 10.0), abs=1e-4)


# peer (FSA-Net, moving average) yaw in deg, from ../shared/realdata/.../SOURCE.md. The peer's
# "Looking Left" (x > 0) is toward image left: in 000600 the driver's nose points to image left,
# away from his door (image right, a left-hand-drive car), i.e. to the driver's RIGHT. Our yaw is
# + to the driver's left, so agreeing with the peer means the opposite sign.
PEER_YAW_DEG = {"000001": -26.3464, "000100": -52.4790, "000200": -8.7403, "000300": -32.1211,
                "000400": 9.8251, "000500": -31.0840, "000600": 38.6737, "000650": 28.8153}


def test_real_driver_frames_turn_to_the_side_the_peer_labels_say(tmp_path):
    need_models()
    need_real(DRIVER_FRAMES)
    from drivelake.processors.per_file import headpose_file

    profile = tmp_path / "profile.toml"
    profile.write_text("[cabin]\nsize_px = [1280, 720]\n[cabin.head_crop]\n"
                       "box_px = [600, 40, 1120, 400]\n")
    ours = {n: next(headpose_file(DRIVER_FRAMES / f"{n}.png", profile))["yaw_deg"]
            for n in PEER_YAW_DEG}
    for name, peer in PEER_YAW_DEG.items():
        if abs(peer) >= 28:  # clearly turned: the same side, in opposite sign conventions
            assert math.copysign(1, ours[name]) == -math.copysign(1, peer), (name, ours[name])
        elif abs(peer) < 15:  # "Head Position is ok" in the peer's labels
            assert abs(ours[name]) < 15, (name, ours[name])


def test_a_yolo_style_head_detector_plugs_in_by_config(tmp_path):
    from drivelake.processors.faces import build_face_detector
    from tests.processors.test_detectors import _constant_model

    out = np.zeros((1, 5, 10))  # v8 layout, one class: cx, cy, w, h, head score per box
    out[0, :, 0] = [32, 24, 16, 20, 0.8]
    out[0, :, 1] = [33, 25, 16, 20, 0.6]  # the same head again: suppressed
    out[0, :, 2] = [10, 10, 4, 4, 0.1]  # under the score threshold
    _constant_model(tmp_path / "heads.onnx", out)
    detector = build_face_detector("yolo", str(tmp_path / "heads.onnx"), 0.5)
    [head] = detector.detect(np.zeros((64, 64, 3), np.uint8))
    assert (head.x0_px, head.y0_px, head.x1_px, head.y1_px) == pytest.approx((24, 14, 40, 34))
    with pytest.raises(ModelError, match="needs face_model_path"):
        build_face_detector("yolo", None, 0.5)
    with pytest.raises(ModelError, match="nowhere.onnx: head detector model not found"):
        build_face_detector("yolo", str(tmp_path / "nowhere.onnx"), 0.5)


def test_skipped_frames_are_interpolated_inside_seen_stretches_only():
    from drivelake.processors.headpose import interpolated

    def row(frame, yaw, source="face"):
        return {"frame": frame, "yaw_deg": yaw, "yaw_raw_deg": yaw, "pitch_deg": 0.0,
                "roll_deg": 0.0, "x0_px": 0.0, "y0_px": 0.0, "x1_px": 10.0, "y1_px": 10.0,
                "score": 0.9, "face_found": source == "face", "pose_source": source}

    rows = [row(0, 100.0), row(3, 130.0, "tracked"), row(6, 0.0, "crop"), row(9, 10.0),
            row(30, 20.0)]
    out = interpolated(rows, every_n=3, fps=30.0)
    assert [r["frame"] for r in out] == [0, 1, 2, 3, 6, 9, 30]  # not next to 'crop', nor a gap
    assert [round(r["yaw_deg"], 3) for r in out[:4]] == [100.0, 110.0, 120.0, 130.0]
    assert out[1]["pose_source"] == "interpolated" and out[1]["score"] is None
    assert interpolated(rows, every_n=1, fps=30.0) == rows


def test_a_flip_through_the_back_of_the_head_is_not_interpolated_as_a_turn():
    """+130 then -130 deg two frames apart is the model reading the back of the head as the
    other side: the shorter way round would put the frame between at 180 deg, a false scan
    peak past any real one (a -172 deg 'scan' on seed 9090); the raw yaw, whose
    seam is real, still goes the shorter way where a head could have turned."""
    from drivelake.processors.headpose import interpolated

    def row(frame, yaw, raw):
        return {"frame": frame, "yaw_deg": yaw, "yaw_raw_deg": raw, "pitch_deg": 0.0,
                "roll_deg": 0.0, "x0_px": 0.0, "y0_px": 0.0, "x1_px": 10.0, "y1_px": 10.0,
                "score": 0.9, "face_found": True, "pose_source": "face"}

    flip = [row(0, 130.0, 130.0), row(2, -130.0, -130.0)]
    assert [r["frame"] for r in interpolated(flip, every_n=2, fps=30.0)] == [0, 2]
    seam = interpolated([row(0, 20.0, 175.0), row(2, 30.0, -175.0)], every_n=2, fps=30.0)
    assert round(seam[1]["yaw_deg"], 3) == 25.0 and abs(round(seam[1]["yaw_raw_deg"], 3)) == 180.0


def test_an_empty_seat_gives_no_angle_never_a_fabricated_one():
    """No face seen yet (an empty seat): yaw, pitch and roll are NULL (`crop`), the forward
    offset ignores them, and the cabin processor writes rows without angles."""
    need_models()
    proc = Headpose(DriveContext("p", "d", "cabin", 30.0, 640, 360, np.arange(6) / 30.0,
                                 np.zeros(6), np.full(6, 10.0),
                                 CameraSpec((640, 360), "cabin*", head_crop_box_px=[0, 0, 640,
                                                                                    360])))
    seat = np.full((360, 640, 3), 70, np.uint8)
    cv2.rectangle(seat, (220, 80), (430, 330), (40, 40, 45), -1)  # the seat back, no one in it
    for k in range(6):
        proc.frame(k, cv2.cvtColor(seat, cv2.COLOR_BGR2GRAY), seat)
    rows = proc.finish([(0, 5)])["headpose"].to_pylist()
    # a 30 fps cabin is estimated on every 2nd frame; nothing is interpolated next to `crop`
    assert [r["frame"] for r in rows] == [0, 2, 4] and {r["pose_source"] for r in rows} == {"crop"}
    assert all(r["yaw_deg"] is None and r["pitch_deg"] is None and not r["face_found"]
               for r in rows)


def _lab(bgr: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB)


def test_a_dim_head_crop_is_brought_to_full_exposure_and_a_bright_one_left_alone():
    rng = np.random.default_rng(3)
    dim = rng.integers(10, 40, (60, 80, 3), dtype=np.uint8)
    lifted = exposed_lab(dim, 8.0)
    assert np.percentile(lifted[..., 0], EXPOSURE_PERCENTILE) == pytest.approx(255, abs=6)
    # one gain for the whole crop: back in BGR the pixels keep their proportions
    back = cv2.cvtColor(lifted, cv2.COLOR_LAB2BGR)
    assert np.corrcoef(dim.ravel(), back.ravel())[0, 1] > 0.999
    np.testing.assert_array_equal(exposed_lab(dim, 1.0), _lab(dim))  # 1: the paper's path
    black = np.full((60, 80, 3), 4, np.uint8)
    np.testing.assert_array_equal(exposed_lab(black, 8.0),
                                  _lab(np.full_like(black, 32)))  # capped at 8x
    bright = np.repeat(np.repeat(np.linspace(0, 255, 80).astype(np.uint8)[None, :, None], 60, 0),
                       3, 2)  # a grey ramp to white
    assert np.percentile(_lab(bright)[..., 0], EXPOSURE_PERCENTILE) > 250
    np.testing.assert_array_equal(exposed_lab(bright, 8.0), _lab(bright))  # never scaled down


def test_a_dim_dusk_cabin_reads_each_turn_on_its_side_once_exposed():
    """The darker-skinned simulated driver in a dim dusk cabin (half the dusk light), turning
    60 deg to each side in 5 deg steps: read against the first frame, every turn of 30 deg or
    more lies on its own side and within 20 deg. Without the exposure step (the paper's path)
    the same frames read 7 of those turns on the other side, up to 216 deg off."""
    need_models()
    from drivelake.sim.cabin import CabinRenderer, head_crop_box
    from drivelake.sim.head import Look

    renderer = CabinRenderer(640, 360, np.random.default_rng(0), 25.0, 0.5, Look("driver"), 0.0,
                             "dusk")
    estimator = HeadposeEstimator(dict(Headpose.defaults),
                                  tuple(int(v) for v in head_crop_box(640, 360)))
    sweep_deg = np.r_[np.arange(0, -60, -5), np.arange(-60, 60, 5), np.arange(60, -1, -5)]
    raw_deg = np.array([estimator.estimate(renderer.render(float(y)))["yaw_raw_deg"]
                        for y in sweep_deg], dtype=float)
    turned = np.abs(sweep_deg) >= 30
    read_deg = (raw_deg - raw_deg[0])[turned]
    assert np.all(np.sign(read_deg) == np.sign(sweep_deg[turned]))
    assert np.max(np.abs(read_deg - sweep_deg[turned])) <= 20.0


def test_the_median_track_outvotes_single_frame_flips_and_keeps_a_scan_and_its_gaps():
    from drivelake.processors.headpose import median_track_deg

    scan = np.r_[np.linspace(0, 90, 31), np.linspace(87, 0, 30)]  # 3 deg a frame: 90 deg/s
    flipped = scan.copy()
    flipped[[10, 40]] += 180.0  # the model read the back of the head as its front, twice
    got = median_track_deg(flipped, 5)
    np.testing.assert_allclose(got, scan, atol=3.0 + 1e-9)  # the peak loses <= one step
    assert got.max() >= 87.0
    seam = median_track_deg(np.array([170.0, 178.0, -176.0, 179.0, -170.0, -165.0]), 5)
    assert (np.abs(seam) > 165).all()  # medians across the +-180 seam, not through 0
    assert (np.abs((np.diff(seam) + 180) % 360 - 180) < 10).all()
    gaps = np.array([10.0, np.nan, 20.0, 22.0, 24.0])
    got = median_track_deg(gaps, 5)
    assert np.isnan(got[1]) and got[0] == 10.0 and got[3] == 22.0  # runs apart, NaN stays
    np.testing.assert_array_equal(median_track_deg(flipped, 1), flipped)


def test_a_lost_face_hands_the_pose_model_the_head_square_anchored_while_frontal():
    from drivelake.processors.headpose import HeadposeEstimator

    estimator = HeadposeEstimator.__new__(HeadposeEstimator)
    estimator.box_scale, estimator._frontal, estimator._last_yaw_raw_deg = 1.5, [], 0.0
    frontal = FaceBox(40.0, 40.0, 80.0, 90.0, 0.9)
    assert estimator._square(frontal, "face", 200, 200) == square_box(frontal, 1.5, 200, 200)
    profile = FaceBox(90.0, 45.0, 110.0, 90.0, 0.9)  # slid toward the turn and narrowed
    estimator._last_yaw_raw_deg = 80.0  # turned: the face box is the face's own, not an anchor
    assert estimator._square(profile, "face", 200, 200) == square_box(profile, 1.5, 200, 200)
    assert estimator._square(profile, "tracked", 200, 200) == square_box(frontal, 1.5, 200, 200)
    fresh = HeadposeEstimator.__new__(HeadposeEstimator)
    fresh.box_scale, fresh._frontal, fresh._last_yaw_raw_deg = 1.5, [], 80.0
    assert fresh._square(profile, "tracked", 200, 200) == square_box(profile, 1.5, 200, 200)


def test_a_yaw_past_what_a_head_turns_is_not_measured():
    """The model reading the back of the head as a face turned 170 deg, or 145 deg (past the
    paper's +-135: a simulated driver's right scan to -102 deg read as +141..+150 made a false
    left scan of 150 deg): NULL, not an angle."""
    need_models()
    n = 55
    proc = Headpose(DriveContext("p", "d", "cabin", 30.0, 640, 360, np.arange(n) / 30.0,
                                 np.zeros(n), np.full(n, 10.0),
                                 CameraSpec((640, 360), "cabin*", head_crop_box_px=[0, 0, 640,
                                                                                    360])))
    raw = [0.0] * 40 + [170.0] * 5 + [145.0] * 5 + [120.0] * 5
    proc.rows = [{"frame": k, "yaw_raw_deg": y, "pitch_deg": 0.0, "roll_deg": 0.0, "score": 0.9,
                  "x0_px": 0.0, "y0_px": 0.0, "x1_px": 10.0, "y1_px": 10.0, "face_found": False,
                  "pose_source": "tracked"} for k, y in enumerate(raw)]
    rows = proc.finish([(0, n - 1)])["headpose"].to_pylist()
    assert [r["yaw_deg"] is None for r in rows] == [False] * 40 + [True] * 10 + [False] * 5
    assert rows[41]["yaw_raw_deg"] == 170.0 and rows[53]["yaw_deg"] == pytest.approx(120.0)


def _cabin_ctx(fps: float) -> DriveContext:
    return DriveContext("p", "d", "cabin", fps, 640, 360, np.arange(6) / fps, np.zeros(6),
                        np.full(6, 10.0), CameraSpec((640, 360), "cabin*",
                                                     head_crop_box_px=[0, 0, 640, 360]))


@pytest.mark.parametrize("fps, overrides, step", [
    (30.0, {}, 2), (25.0, {}, 2), (15.0, {}, 1), (10.0, {}, 1), (60.0, {}, 4),
    (30.0, {"every_n_frames": 3}, 3), (30.0, {"rate_hz": 0}, 1),
    (30.0, {"rate_hz": 30}, 1)])
def test_head_pose_is_estimated_about_15_times_a_second_whatever_the_frame_rate(fps, overrides,
                                                                                 step):
    need_models()
    proc = Headpose(_cabin_ctx(fps), overrides)
    assert proc.step_frames == step
    assert [k for k in range(8) if proc.wants_colour(k)] == list(range(0, 8, step))


@pytest.mark.parametrize("window, step, estimates", [(5, 1, 5), (5, 2, 3), (5, 3, 3),
                                                     (5, 5, 1), (9, 2, 5), (1, 2, 1)])
def test_the_median_window_spans_the_same_video_frames_when_frames_are_skipped(window, step,
                                                                                estimates):
    assert estimates_in(window, step) == estimates


def test_a_shrunk_head_crop_finds_the_same_faces_on_real_driver_frames():
    """The face detector's input capped at 256 px (the default) against the whole 520x360 crop
    of real 1280x720 cabin frames: the same face on every frame (IoU >= 0.7 with the box found
    at full size; the turned faces' boxes differ most)."""
    need_models()
    need_real(DRIVER_FRAMES)
    from drivelake.processors.faces import CenterFace

    full, shrunk = CenterFace(None, 0.5, 0), CenterFace(None, 0.5, 256)
    for name in PEER_YAW_DEG:
        crop = np.ascontiguousarray(cv2.imread(str(DRIVER_FRAMES / f"{name}.png"))[40:400,
                                                                                     600:1120])
        a, b = full.detect(crop), shrunk.detect(crop)
        assert a and b, name
        assert iou(a[0], b[0]) >= 0.7, (name, a[0], b[0])


@pytest.mark.parametrize("overrides", [{"rate_hz": "fast"}, {"rate_hz": -1},
                                       {"every_n_frames": 0}, {"every_n_frames": "2nd"}])
def test_a_frame_step_that_is_no_number_is_refused_by_name(overrides):
    need_models()
    with pytest.raises(ValueError, match=r"\[processors.headpose\] every_n_frames must be"):
        Headpose(_cabin_ctx(30.0), overrides)


def test_a_short_misread_stretch_bounded_by_impossible_turns_is_dropped():
    """Seed 9090's right scan as estimated at 15 Hz (driver yaw before the +-135 limit): the
    model read the back of the head as +118 for two estimates between -146 and -103. No head
    turns 264 deg in a fifteenth of a second, either way round: those two are dropped, the
    real turn to -146 and back is kept, and a later genuine swing of 40 deg over 0.2 s stays."""
    from drivelake.processors.headpose import flips_removed

    yaw = np.array([-31.5, -55.1, -87.4, -108.9, -135.1, -146.0, -145.9, 118.3, 118.3, -102.8,
                    -58.6, -20.4, np.nan, -27.4, -21.6, 18.4])
    t_s = np.arange(len(yaw)) / 15.0
    out = flips_removed(t_s, yaw)
    assert np.isnan(out[7]) and np.isnan(out[8])
    keep = np.r_[0:7, 9:12, 13:16]
    assert np.array_equal(out[keep], yaw[keep])
    assert np.array_equal(flips_removed(t_s[:7], yaw[:7]), yaw[:7])  # a fast real turn stays


def test_a_longer_misread_stretch_is_dropped_only_where_the_estimates_around_it_agree():
    """Seed 9696, a dusk cabin with the face lost during a right scan (driver yaw every 2nd
    frame at 30 fps): -19, then +101 falling to +34 and rising to +89 for 0.4 s, then -17.
    Neither jump is a turn and -19 -> -17 is: the stretch goes. Where the estimates around a
    stretch could not be joined by a turn either, no side can be told wrong and all stay."""
    from drivelake.processors.headpose import flips_removed

    yaw = np.array([-23.0, -24.0, -25.0, -27.0, -31.0, -31.0, 64.0, 64.0, 53.0, 27.0, 23.0,
                    23.0, 89.0, -26.0, -29.0, -29.0])
    t_s = np.arange(len(yaw)) / 15.0
    out = flips_removed(t_s, yaw)
    assert np.all(np.isnan(out[6:13]))
    keep = np.r_[0:6, 13:16]
    assert np.array_equal(out[keep], yaw[keep])
    apart = np.array([-100.0, -101.0, 60.0, 150.0, 151.0])  # -101 -> 150 in 0.13 s: no turn
    assert np.array_equal(flips_removed(t_s[:5], apart), apart)


def test_a_misread_in_two_parts_goes_part_by_part():
    """Seed 9696 as the processor saw it: after +101..+147 came +53 once, then -26: with the
    long part gone, the lone +53 sits between -31 and -26 and goes too."""
    from drivelake.processors.headpose import flips_removed

    yaw = np.array([-27.0, -31.0, -31.0, 64.0, 75.0, 53.0, 27.0, 23.0, 89.0, 142.0, 147.0,
                    53.0, -26.0, -29.0, -29.0])
    out = flips_removed(np.arange(len(yaw)) / 15.0, yaw)
    assert np.all(np.isnan(out[3:12])) and np.all(np.isfinite(out[[0, 1, 2, 12, 13, 14]]))


def test_a_dusk_scan_read_on_the_other_side_between_faces_nearer_the_front_is_dropped():
    """Seed 11011, a dusk drive at 15 Hz (yaw less the forward offset): the face was read at
    -13.8 deg, lost, and the head square followed a right scan to -32 before reading +10 ..
    +102 for a second (the truth: -59 .. -93), then -19 and -27, until the face came back at
    -20.8. Both face readings lie beyond SIDE_FACE_DEG on the right: the left readings beyond
    SIDE_DEG go; those within it (+10.5, +19.8) stay, as do the right ones."""
    from drivelake.processors.headpose import same_side_as_faces

    yaw = np.array([-13.8, -15.1, -19.4, -23.4, -21.7, -25.4, -32.1, 10.5, 102.2, 61.2, 19.8,
                    43.8, 65.3, 91.7, 62.6, 50.0, 55.5, 58.9, 33.7, 46.4, 39.5, 63.2, 97.0,
                    -19.0, -27.2, -27.1, -20.8])
    face = np.zeros(len(yaw), bool)
    face[[0, -1]] = True
    kept = same_side_as_faces(np.arange(120, 174, 2) / 30.0, yaw, face)
    assert kept.tolist() == [not (y > 20.0) for y in yaw]


def test_a_head_square_read_across_the_front_between_two_face_readings_on_one_side_is_dropped():
    """Seed 10404, a right scan to -86 deg at 15 Hz with the face lost after -67: the head square
    was read +61, +6 and +86, then -56 and -52, before the face came back at -42. A head that
    crossed the front would have shown its face there: the two readings beyond +20 go, +6
    (inside +-20) and the right-side ones stay. Where the face readings lie on two sides, or
    more than SIDE_RUN_MAX_S apart, or one of them within SIDE_FACE_DEG of the front, nothing
    goes."""
    from drivelake.processors.headpose import SIDE_RUN_MAX_S, same_side_as_faces

    yaw = np.array([-58.0, -62.7, -67.5, 60.8, 6.5, 86.0, -56.2, -51.9, -41.6, -39.2])
    face = np.array([1, 1, 1, 0, 0, 0, 0, 0, 1, 0], bool)
    t_s = np.arange(len(yaw)) / 15.0
    kept = [True] * 3 + [False, True, False] + [True] * 4
    assert same_side_as_faces(t_s, yaw, face).tolist() == kept
    other_side = yaw.copy()
    other_side[8] = 41.6
    assert same_side_as_faces(t_s, other_side, face).all()
    near_front = yaw.copy()
    near_front[8] = -6.0
    assert same_side_as_faces(t_s, near_front, face).all()
    slow = np.r_[t_s[:8], t_s[8:] + SIDE_RUN_MAX_S]
    assert same_side_as_faces(slow, yaw, face).all()
