"""A starter profile for a camera never seen before, proposed from one of its videos.

`drivelake calibrate VIDEO` writes every section a first `ingest` and `process` need, each with
the evidence it rests on, and a PNG showing every box and line on a frame:
- the frame size;
- the overlay boxes and formats (`ingest.overlay.detect`);
- the hood line: the top of the block of bottom rows that never change (their luma varies over
  the sampled frames less than `STATIC_SHARE` of what the scene rows vary), where a matt hood,
  the dashboard or a dark overlay band sits; failing that (a glossy hood mirrors the moving
  scenery), the strongest horizontal edge that stays put in every frame (the temporal median
  of each row's vertical luma step: the scene's edges move and average out, the hood's
  silhouette does not), sought from a quarter of the way below the horizon down to the
  overlay, so that the far road edge and a band's top are not taken for it; failing that (a
  dark hood at night, sensor noise on it), the row in that band where the variation over time
  falls to under `MAX_DROP_RATIO` of the rows just above it;
- the stop-line ROI just above it: the paper's 500x100 box at 1920x1080, scaled, centred;
- the horizon: the vanishing point of the lane and curb edges (`processors.calibration`);
- a commented `time_zone` line to fill in: nothing in a video says which zone its clock keeps.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import cv2
import numpy as np

from drivelake.ingest.overlay.detect import Proposal, propose
from drivelake.media.video import is_image, iter_frames, probe
from drivelake.processors.calibration import HorizonEstimator

MAX_SAMPLES: Final = 120
SAMPLE_WIDTH_PX: Final = 320  # the hood search runs on copies this wide
STATIC_SHARE: Final = 0.15
MIN_MOVING_ROWS: Final = 3  # consecutive moving rows that end the static block
EDGE_PROMINENCE: Final = 2.0  # a hood edge stands this many times over the search band's median
EDGE_SPAN_ROWS: Final = 3  # a hood's silhouette is soft: luma steps over this many rows
BELOW_HORIZON_SHARE: Final = 0.25  # the hood is sought this far from the horizon to the bottom
MAX_DROP_RATIO: Final = 0.45  # variation more than halved within DROP_SPAN_ROWS: the hood
DROP_SPAN_ROWS: Final = 2
STOPLINE_BOX_1080P: Final = (500, 100)  # the paper's ROI, width x height at 1920x1080
OVERLAY_FRAMES: Final = 3


@dataclass
class Calibration:
    size_px: tuple[int, int]
    overlay: Proposal
    hood_row_px: int | None
    horizon_row_px: float | None
    stopline_box_px: tuple[int, int, int, int] | None
    evidence: dict[str, str] = field(default_factory=dict)

    def to_toml(self, source: Path) -> str:
        w, h = self.size_px
        lines = [f"# drivelake vehicle profile proposed by `drivelake calibrate` from "
                 f"{source.name}",
                 f"# on {dt.date.today().isoformat()}: check every value against the PNG.",
                 'vehicle = ""',
                 '# time_zone = "America/New_York"  # FILL IN (required): the IANA zone of the '
                 "camera's clock", ""]
        overlay = self.overlay.to_toml("scene").splitlines()
        glob = "scene*" if source.name.lower().startswith("scene") else f"*{source.suffix.lower()}"
        lines += [overlay[0], overlay[1], f'file_glob = "{glob}"', *overlay[2:]]
        if self.overlay.spec is None:
            lines.append("# no overlay: the drive clock comes from the drive log "
                         "(see docs/input.md)")
        lines.append(f"# hood line: {self.evidence['hood']}")
        if self.stopline_box_px:
            lines += ["[scene.stopline]", f"box_px = [{', '.join(map(str, self.stopline_box_px))}]"]
        lines.append(f"# horizon: {self.evidence['horizon']}")
        if self.horizon_row_px is not None:
            lines += ["[scene.camera]", f"horizon_row_px = {self.horizon_row_px:.0f}",
                      "# height_m, hfov_deg, bumper_ahead_m: from the mount and the spec sheet"]
        lines.append(f"# frame: {w}x{h}")
        return "\n".join(lines) + "\n"

    def draw(self, bgr: np.ndarray) -> np.ndarray:
        out = bgr.copy()
        thick = max(1, bgr.shape[1] // 640)
        spec = self.overlay.spec
        boxes = [] if spec is None else list(spec.boxes().items())
        if self.stopline_box_px:
            boxes.append(("stopline", self.stopline_box_px))
        for name, box in boxes:
            if box is None:
                continue
            x0, y0, x1, y1 = (int(v) for v in box)
            cv2.rectangle(out, (x0, y0), (x1, y1), (0, 255, 0), thick)
            cv2.putText(out, name, (x0, max(12, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX,
                        0.4 * thick, (0, 255, 0), thick)
        for name, row, colour in (("hood", self.hood_row_px, (0, 0, 255)),
                                  ("horizon", self.horizon_row_px, (255, 128, 0))):
            if row is not None:
                cv2.line(out, (0, int(row)), (out.shape[1], int(row)), colour, thick)
                cv2.putText(out, name, (4, int(row) - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4 * thick,
                            colour, thick)
        return out


def _samples(path: Path) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(gray frames spread over the video, the first few BGR frames for the overlay)."""
    if is_image(path):
        image = cv2.imread(str(path))
        if image is None:
            raise ValueError(f"{path}: cannot read as an image")
        return [cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)], [image]
    n = probe(path).n_frames
    stride = max(1, n // MAX_SAMPLES) if n else 5
    grays, colour = [], []
    for frame in iter_frames([path]):
        if frame.index % stride == 0:
            grays.append(frame.gray().copy())
            if len(colour) < OVERLAY_FRAMES:
                colour.append(frame.bgr())
    if not grays:
        raise ValueError(f"{path}: no frames decoded")
    return grays, colour


def _small(grays: list[np.ndarray]) -> tuple[np.ndarray, float]:
    height, width = grays[0].shape
    scale = SAMPLE_WIDTH_PX / width
    size = (SAMPLE_WIDTH_PX, max(1, round(height * scale)))
    small = [cv2.resize(g, size, interpolation=cv2.INTER_AREA) for g in grays]
    return np.stack(small).astype(np.float32), scale


def _static_block(small: np.ndarray) -> tuple[int | None, float]:
    """First row (in `small` rows) of the bottom block that never changes, or None; and how
    much the scene rows change."""
    row_change = np.median(small.std(axis=0), axis=1)
    rows = len(row_change)
    scene = float(np.median(row_change[int(0.3 * rows):int(0.7 * rows)]))
    moving = row_change >= STATIC_SHARE * scene
    run = 0
    for r in range(rows - 1, -1, -1):
        run = run + 1 if moving[r] else 0
        if run >= MIN_MOVING_ROWS:
            first = r + MIN_MOVING_ROWS
            return (first if first < rows else None), scene
    return None, scene


def _persistent_edge(small: np.ndarray, top: int, bottom: int) -> int | None:
    """Row (in `small` rows) of the strongest horizontal edge present in every frame between
    rows `top` and `bottom`, or None where none stands out."""
    cols = small.shape[2]
    if bottom - top < 2 * EDGE_SPAN_ROWS:
        return None
    centre = small[:, :bottom, int(0.2 * cols):int(0.8 * cols)]
    blurred = np.stack([cv2.GaussianBlur(f, (0, 0), 1.0) for f in centre])
    step = np.abs(blurred[:, EDGE_SPAN_ROWS:] - blurred[:, :-EDGE_SPAN_ROWS]).mean(axis=2)
    persistent = np.median(step, axis=0)[top:]
    best = int(np.argmax(persistent))
    if persistent[best] < EDGE_PROMINENCE * max(float(np.median(persistent)), 1e-6):
        return None
    return top + best + EDGE_SPAN_ROWS // 2 + 1


def _variation_drop(small: np.ndarray, top: int, bottom: int) -> int | None:
    """Row (in `small` rows) between `top` and `bottom` where each pixel's variation over time
    drops most sharply, if it drops to under MAX_DROP_RATIO; else None."""
    change = np.median(small.std(axis=0), axis=1) + 0.5  # + noise floor: no 0/0 on flat rows
    if bottom - top <= DROP_SPAN_ROWS:
        return None
    ratio = change[top + DROP_SPAN_ROWS:bottom] / change[top:bottom - DROP_SPAN_ROWS]
    best = int(np.argmin(ratio))
    return top + best + DROP_SPAN_ROWS if ratio[best] < MAX_DROP_RATIO else None


def _refined_edge_row(grays: list[np.ndarray], row_px: int, reach_px: int) -> int:
    """The full-resolution row within `reach_px` of `row_px` where the persistent luma step
    is largest: the first row below the edge."""
    height, width = grays[0].shape
    lo, hi = max(1, row_px - reach_px), min(height - 1, row_px + reach_px + 1)
    band = np.stack([cv2.GaussianBlur(g[lo - 1:hi + 1, int(0.2 * width):int(0.8 * width)],
                                      (0, 0), 1.0) for g in grays]).astype(np.float32)
    step = np.median(np.abs(band[:, 2:] - band[:, :-2]).mean(axis=2), axis=0)  # rows lo..hi-1
    return lo + int(np.argmax(step)) + 1


def hood_row(grays: list[np.ndarray], horizon_px: float | None,
             overlay_top_px: int | None = None) -> tuple[int | None, str]:
    """The first row of the hood (the frame height where none is in view), and why; a
    burned-in band's edge (rows from `overlay_top_px` down) is not taken for the hood's."""
    height = grays[0].shape[0]
    if len(grays) < 10:
        return None, f"only {len(grays)} frame(s): too few to tell static rows from the scene"
    small, scale = _small(grays)
    block, scene = _static_block(small)
    if scene <= 1.0:
        return None, "the scene hardly changes over the clip (parked?): no hood line"
    if block is not None:
        row_px = round(block / scale)
        return row_px, (f"rows {row_px}-{height - 1} vary under {STATIC_SHARE:.0%} of the "
                        f"scene's variation over {len(grays)} frames (hood, dashboard or band)")
    bottom_px = height if overlay_top_px is None else overlay_top_px
    horizon = horizon_px if horizon_px is not None else height / 2
    top_px = horizon + BELOW_HORIZON_SHARE * (bottom_px - horizon)
    band = (int(top_px * scale), int(bottom_px * scale))
    edge = _persistent_edge(small, *band)
    if edge is not None:
        row_px = _refined_edge_row(grays, round(edge / scale), round(2 / scale))
        return row_px, (f"a horizontal edge at row {row_px} stays put over {len(grays)} frames "
                        f"(a glossy hood's silhouette)")
    drop = _variation_drop(small, *band)
    if drop is not None:
        row_px = _refined_edge_row(grays, round(drop / scale), round(2 / scale))
        return row_px, (f"below row {row_px} the frames vary under {MAX_DROP_RATIO:.0%} as much "
                        f"as just above it, over {len(grays)} frames (a dark or noisy hood)")
    return height, f"every row down to the bottom changes over {len(grays)} frames: no hood in view"


def stopline_box(hood_px: int, size_px: tuple[int, int]) -> tuple[int, int, int, int]:
    w, h = size_px
    box_w, box_h = STOPLINE_BOX_1080P[0] * w / 1920, STOPLINE_BOX_1080P[1] * h / 1080
    bottom = max(int(box_h) + 1, hood_px - max(1, h // 100))
    x0 = int(round((w - box_w) / 2))
    return x0, int(bottom - box_h), int(round(x0 + box_w)), bottom


def calibrate(path: str | Path) -> tuple[Calibration, np.ndarray]:
    """The proposal for `path`'s camera and the frame it is drawn on."""
    path = Path(path)
    grays, colour = _samples(path)
    height, width = grays[0].shape
    proposal = propose(colour)
    tops = [] if proposal.spec is None else [  # a band reaches about a text height above
        2 * box[1] - box[3] for box in proposal.spec.boxes().values() if box[1] > height / 2]
    overlay_top = int(min(tops)) if tops else None
    horizon = HorizonEstimator(overlay_top or height, every_n=1)
    for gray in grays:
        horizon.add(gray)
    row = horizon.row_px()
    horizon_why = (f"median row of {horizon.n_points} meeting points of lane and curb edges"
                   if row is not None else
                   f"too few straight road edges ({horizon.n_points} meeting points); "
                   f"processors estimate it per drive")
    hood, hood_why = hood_row(grays, row, overlay_top)
    box = stopline_box(hood, (width, height)) if hood is not None else None
    return Calibration((width, height), proposal, hood, row, box,
                       {"hood": hood_why, "horizon": horizon_why}), colour[0]


def write_calibration(video: str | Path,
                      out: str | Path | None) -> tuple[Path | None, Path | None, str]:
    """Calibrate from `video`; write the profile to `out` and the PNG beside it (as
    `<out stem>_calibration.png`), or return the text alone when `out` is None."""
    calibration, frame = calibrate(video)
    text = calibration.to_toml(Path(video))
    if out is None:
        return None, None, text
    out = Path(out)
    png = out.with_name(f"{out.stem}_calibration.png")
    out.write_text(text)
    if not cv2.imwrite(str(png), calibration.draw(frame)):
        raise OSError(f"{png}: cannot write the PNG")
    return out, png, text
