"""What the overlay of one image or video says, frame by frame (`drivelake overlay read`)."""

from __future__ import annotations

from pathlib import Path

import cv2

from drivelake.ingest.overlay import ocr
from drivelake.ingest.overlay.detect import Proposal, propose, sample_frames
from drivelake.ingest.overlay.parse import parse_clock, parse_date, parse_speed, to_mps
from drivelake.ingest.overlay.reader import read_overlay
from drivelake.ingest.overlay.track import value_per_frame
from drivelake.ingest.profile import CameraSpec
from drivelake.media.video import is_image


def proposed_camera(path: str | Path) -> tuple[CameraSpec, Proposal]:
    proposal = propose(sample_frames(path))
    if proposal.spec is None:
        raise ValueError(f"{path}: no overlay found ({'; '.join(proposal.notes)})")
    return CameraSpec(proposal.size_px, "*", proposal.spec), proposal


def _speed_mps(value: object) -> float | None:
    if value is None or value[0] == "dashes":  # type: ignore[index]
        return None
    number, unit = value  # type: ignore[misc]
    return round(to_mps(number, unit), 4)


def _read_image(path: Path, camera: CameraSpec) -> list[dict[str, object]]:
    image = cv2.imread(str(path))
    if image is None:
        raise ValueError(f"{path}: cannot read as an image")
    spec = camera.overlay
    assert spec is not None
    height, width = image.shape[:2]

    def text(box):
        x0, y0, x1, y1 = camera.scale_box(box, width, height)
        return ocr.recognise(image[y0:y1, x0:x1])[0]

    date = parse_date(text(spec.date_box_px), spec.date_order).value if spec.date_box_px else None
    clock = parse_clock(text(spec.clock_box_px), spec.date_order, fallback_date=date).value
    speed = None
    if spec.speed_box_px:
        reading, unit = parse_speed(text(spec.speed_box_px), spec.speed_unit)
        speed = None if reading.value is None else round(to_mps(reading.value, unit), 4)
    return [{"frame": 0, "time": clock.isoformat() if clock else None, "speed_mps": speed}]


def read_file(path: str | Path, camera: CameraSpec) -> list[dict[str, object]]:
    """One record per frame: `frame`, `time` (ISO 8601, local as shown), `speed_mps`."""
    path = Path(path)
    if is_image(path):
        return _read_image(path, camera)
    read = read_overlay([path], camera)
    times = read.overlay_times()
    speeds = value_per_frame(read.speed_runs, read.n_frames) if read.speed_runs else None
    return [{"frame": i, "time": t.isoformat() if t else None,
             "speed_mps": _speed_mps(speeds[i].value if speeds and speeds[i] else None)}
            for i, t in enumerate(times)]
