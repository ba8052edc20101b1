"""Detectors against the simulator's signage and road-user boxes: recall per class, box height
and light.

    python -m benchmarks.detector_signage [--preset hard] [--seed 7301] [--participants 2]
                                          [--drives 3] [--seconds 45] [--every 5] [--src DIR]

A cohort no detector setting was tuned on is rendered (or `--src` reuses one); every `--every`th
frame that holds a drawn stop sign or signal head goes through each detector option, one
thread each, detections cleaned as the `objects` processor cleans them. Baseline in the same
run: the packaged SSD with the upper-crop pass (the demo's setting). Prints ms/frame, the
ratio to the baseline, and recall per class and height bin (IoU >= 0.3, heights at 1080 rows)
for day, dusk and night drives; and the hood row estimated from each drive's frames against
the simulator's truth.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import cv2
import pyarrow.parquet as pq

from drivelake.evaluation.objects import iou, object_recall
from drivelake.media.video import iter_frames
from drivelake.processors.dehaze import dehazed
from drivelake.processors.detection_filters import Cleaned, EgoMask
from drivelake.processors.detectors import SsdMobileNet, UpperCrop, UpperTiles
from drivelake.processors.hood import HoodRows
from drivelake.processors.yolox import YoloxOnnx
from drivelake.sim.cohort import simulate

YOLOX = Path(__file__).resolve().parents[1].parent / "shared/models/yolox-nano/yolox_nano.onnx"
ROAD_USER_CLASS = {"car": "car", "pedestrian": "person"}
MIN_VISIBLE_SHARE = 0.5  # a road user at least this much in view counts toward recall
FALSE_IOU = 0.1


class DehazedInput:
    """The `objects` processor's `dehaze = 1`: the inner detector sees the frame unveiled."""

    def __init__(self, inner):
        self.inner, self.name = inner, f"{inner.name}+dehazed"

    def detect(self, bgr):
        return self.inner.detect(dehazed(bgr))


def options(yolox_path: Path) -> dict[str, object]:
    ssd, yolox = SsdMobileNet(), YoloxOnnx(yolox_path)
    return {"ssd upper crop": UpperCrop(ssd), "ssd plain": ssd, "yolox-nano plain": yolox,
            "yolox-nano upper crop": UpperCrop(yolox),
            "yolox-nano 3 upper tiles": UpperTiles(yolox, 3),
            "yolox-nano 3 tiles dehazed": DehazedInput(UpperTiles(yolox, 3))}


def road_users(src: Path) -> list[dict]:
    """Drawn cars and pedestrians as truth boxes of the detector's classes, with how much of
    each is in view."""
    return [{**r, "class": ROAD_USER_CLASS[r["kind"]]}
            for r in pq.read_table(src / "truth/road_users.parquet").to_pylist()
            if r["kind"] in ROAD_USER_CLASS]


def false_detections(truth: list[dict], found: list[dict]) -> dict[str, int]:
    """Per class, detections overlapping no drawn object of their class on their frame."""
    drawn: dict[tuple, list] = defaultdict(list)
    for t in truth:
        drawn[(t["drive_id"], int(t["frame"]), t["class"])].append(t)
    out: dict[str, int] = defaultdict(int)
    for f in found:
        box = (f["x0_px"], f["y0_px"], f["x1_px"], f["y1_px"])
        if all(iou(box, (t["x0_px"], t["y0_px"], t["x1_px"], t["y1_px"])) < FALSE_IOU
               for t in drawn[(f["drive_id"], int(f["frame"]), f["class"])]):
            out[f["class"]] += 1
    return dict(sorted(out.items()))


def _drive_frames(src: Path, folder: str, wanted: set[int]):
    """(frame, BGR) of the wanted frames, and the hood estimated from the whole video."""
    hood = HoodRows(30.0)
    frames = []
    for frame in iter_frames([src / folder / "scene.mp4"]):
        gray = frame.gray()
        hood.add(frame.index, gray)
        if frame.index in wanted:
            frames.append((frame.index, frame.bgr()))
    return frames, hood


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="hard")
    parser.add_argument("--seed", type=int, default=7301)
    parser.add_argument("--participants", type=int, default=2)
    parser.add_argument("--drives", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=45.0)
    parser.add_argument("--every", type=int, default=5)
    parser.add_argument("--src", type=Path)
    parser.add_argument("--yolox", type=Path, default=YOLOX)
    parser.add_argument("--options", help="comma-separated option names (default: all; the "
                                          "baseline always runs)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    src = args.src
    if src is None:
        src = Path(tempfile.mkdtemp(prefix="drivelake_signage_")) / "src"
        t0 = time.perf_counter()
        simulate(src, args.participants, args.drives, args.seed, fps=30.0,
                 duration_s=args.seconds, workers=2, preset=args.preset)
        print(f"rendered {args.participants} x {args.drives} drives of {args.seconds:g} s "
              f"({args.preset}, seed {args.seed}) in {time.perf_counter() - t0:.0f} s: {src}")
    signage = pq.read_table(src / "truth/signage_boxes.parquet").to_pylist()
    users = road_users(src)
    drawn = signage + users
    truth = signage + [u for u in users if u["visible_share"] >= MIN_VISIBLE_SHARE]
    drives = {r["drive_id"]: r for r in pq.read_table(src / "truth/drives.parquet").to_pylist()}
    detectors = options(args.yolox)
    if args.options:
        keep = {"ssd upper crop", *args.options.split(",")}
        detectors = {name: d for name, d in detectors.items() if name in keep}
    found: dict[str, list[dict]] = defaultdict(list)
    seconds: dict[str, float] = defaultdict(float)
    looked: dict[str, tuple[list[tuple[int, int]], int]] = {}
    heights: dict[str, int] = {}
    n_frames = 0
    for drive_id, drive in sorted(drives.items()):
        wanted = {int(t["frame"]) for t in signage if t["drive_id"] == drive_id
                  and int(t["frame"]) % args.every == 0}
        frames, hood = _drive_frames(src / drive["participant_id"], drive["folder"], wanted)
        print(flush=True)
        glare = " glare" if drive.get("glare") else ""
        print(f"{drive_id} ({drive['lighting']}{glare}): hood row estimated {hood.hood_row_px()}, "
              f"truth {drive['hood_row_px']}; {len(frames)} signage frames")
        mask = EgoMask(hood.hood_row_px(), (tuple(drive["scene_clock_box_px"]),
                                            tuple(drive["scene_speed_box_px"])))
        looked[drive_id] = ([(min(wanted, default=0), max(wanted, default=0))], args.every)
        n_frames += len(frames)
        heights[drive_id] = frames[0][1].shape[0] if frames else 1080
        for name, inner in detectors.items():
            detector = Cleaned(inner, mask)
            t0 = time.perf_counter()
            for index, bgr in frames:
                found[name] += [{"drive_id": drive_id, "frame": index, **d.as_row()}
                                for d in detector.detect(bgr)]
            seconds[name] += time.perf_counter() - t0
    base = seconds["ssd upper crop"]
    for lighting in sorted({d["lighting"] for d in drives.values()}) + ["all"]:
        ids = {d for d, r in drives.items() if lighting in ("all", r["lighting"])}
        print(f"\n## {lighting} ({len(ids)} drives): recall per class and box height "
              f"(at 1080 rows; n boxes)")
        for name in detectors:
            report = object_recall([t for t in truth if t["drive_id"] in ids],
                                   [f for f in found[name] if f["drive_id"] in ids],
                                   looked, heights)
            cells = [f"{cls} {key} {v['recall']:.0%} ({v['n_boxes']})"
                     for cls, bins in report.items() for key, v in bins.items()]
            false = false_detections([t for t in drawn if t["drive_id"] in ids],
                                     [f for f in found[name] if f["drive_id"] in ids])
            cells.append("false " + ", ".join(f"{cls} {n}" for cls, n in false.items()))
            print(f"{name:26s} {seconds[name] / max(n_frames, 1) * 1000:6.1f} ms/frame "
                  f"({seconds[name] / base:.2f}x) | " + "; ".join(cells))


if __name__ == "__main__":
    main()
