"""What the overlay of one image or video says, frame by frame (`drivelake overlay read`)."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import cv2
import numpy as np

from drivelake.ingest.overlay.colour import yellow_only_bgr
from drivelake.ingest.overlay.detect import Proposal, propose, sample_frames
from drivelake.ingest.overlay.parse import to_mps
from drivelake.ingest.overlay.reader import NO_DATE, field_readers, read_overlay
from drivelake.ingest.overlay.track import MIN_READ_SCORE, value_per_frame
from drivelake.ingest.profile import CameraSpec, OverlaySpec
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


def _conf(score: float | None) -> float | None:
    return None if score is None or np.isnan(score) else round(float(score), 3)


def _record(frame: int, values: dict[str, object], scores: dict[str, float],
            spec: OverlaySpec) -> dict[str, object]:
    """One frame's record from its fields' values (the clock already dated) and the
    recogniser's confidence in each; a reading less sure than MIN_READ_SCORE is given as
    None beside its confidence (flagged, not guessed)."""
    conf = {name: _conf(scores.get(name)) for name in ("clock", "date", "speed", "position")}
    if conf["date"] is not None and conf["clock"] is not None:
        conf["clock"] = min(conf["clock"], conf["date"])  # a time is as sure as its date
    values = {name: None if conf[name] is not None and conf[name] < MIN_READ_SCORE else value
              for name, value in values.items()}
    clock = values.get("clock")
    record: dict[str, object] = {"frame": frame,
                                 "time": clock.isoformat() if clock else None,
                                 "speed_mps": _speed_mps(values.get("speed")),
                                 "time_conf": conf["clock"], "speed_conf": conf["speed"]}
    if spec.position_box_px:
        position = values.get("position")
        record["lat_deg"], record["lon_deg"] = position if position else (None, None)
        record["position_conf"] = conf["position"]
    return record


def _read_image(path: Path, camera: CameraSpec) -> list[dict[str, object]]:
    image = cv2.imread(str(path))
    if image is None:
        raise ValueError(f"{path}: cannot read as an image")
    spec = camera.overlay
    assert spec is not None
    height, width = image.shape[:2]
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    values, scores = {}, {}
    for name, (box, reader) in field_readers(spec).items():
        x0, y0, x1, y1 = camera.scale_box(box, width, height)
        crops = [image[y0:y1, x0:x1], gray[y0:y1, x0:x1]]  # grey too, as video frames are read
        if spec.text_colour == "yellow":
            crops.insert(0, yellow_only_bgr(crops[0]))
        for crop in crops:  # the next where one reads nothing (one frame: cheap)
            values[name], _, score = reader(crop)
            if values[name] is not None:
                break
        scores[name] = score if values[name] is not None else np.nan
    if values["clock"] is not None and spec.date_box_px:
        date = values.get("date")
        values["clock"] = dt.datetime.combine(date, values["clock"].time()) if date else None
    elif values["clock"] is not None and values["clock"].date() == NO_DATE:
        values["clock"] = values["clock"].time()  # a time of day and no date, as shown
    return [_record(0, values, scores, spec)]


def read_file(path: str | Path, camera: CameraSpec) -> list[dict[str, object]]:
    """One record per frame: `frame`, `time` (ISO 8601, local as shown: a date and time, or
    only the time of day where the overlay shows no date), `speed_mps`, `time_conf` and
    `speed_conf` (the recogniser's confidence, 0-1; None where nothing was read), and
    `lat_deg`, `lon_deg`, `position_conf` where the overlay shows a position."""
    path = Path(path)
    if is_image(path):
        return _read_image(path, camera)
    spec = camera.overlay
    assert spec is not None
    read = read_overlay([path], camera)
    per_field = {name: value_per_frame(runs, read.n_frames)
                 for name, runs in (("speed", read.speed_runs), ("position", read.position_runs))
                 if runs}
    scores = {name: read.confidence(name) for name in ("clock", "date", "speed", "position")}
    times: list[dt.datetime | dt.time | None] = list(read.overlay_times())
    if read.time_only():  # no date shown: the time of day as shown
        times = [run.value.time() if run and run.value else None
                 for run in value_per_frame(read.clock_runs, read.n_frames)]
    return [_record(i, {"clock": t, **{name: (runs[i].value if runs[i] else None)
                                       for name, runs in per_field.items()}},
                    {name: score[i] for name, score in scores.items()}, spec)
            for i, t in enumerate(times)]
