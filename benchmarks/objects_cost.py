"""`objects` cost per detector and option (ms/frame) and what each finds on the ApolloScape frames.

    python -m benchmarks.objects_cost [--yolox PATH]

Baseline in the same run: the packaged SSD's plain 300x300 pass on the same frames. Each
detector runs on one thread (as in a pipeline worker) plain, with the upper-crop pass and with
3 upper tiles; every row's detections are cleaned as the `objects` processor cleans them (one
box per vehicle, none on the hood estimated from these frames). Per class it reports the
frame recall against our presence labels (`benchmarks/data/apolloscape_presence.csv`: frames
where a person sees the class, found by the option) and the frames where it reports a class
nobody saw; the SSD's uncleaned pass shows what cleaning removed.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import cv2

from drivelake.processors.detection_filters import Cleaned, EgoMask
from drivelake.processors.detectors import SsdMobileNet, UpperCrop, UpperTiles
from drivelake.processors.hood import HoodRows
from drivelake.processors.yolox import YoloxOnnx

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
APOLLO = SHARED / "realdata/apolloscape-road05-subset/ColorImage_road05"
YOLOX = SHARED / "models/yolox-nano/yolox_nano.onnx"
PRESENCE = Path(__file__).with_name("data") / "apolloscape_presence.csv"
CLASSES = ("car", "person", "bicycle", "motorcycle", "truck", "traffic light")


def _frames() -> tuple[list, list[set[str]]]:
    """The frames at 1920 wide and, per frame, the classes a person sees in it."""
    with open(PRESENCE, newline="") as fh:
        seen = {row.pop("file"): {c.replace("_", " ") for c, v in row.items() if v == "1"}
                for row in csv.DictReader(fh)}
    files = sorted(APOLLO.glob("*.jpg"))
    if not files:
        raise SystemExit(f"{APOLLO}: ApolloScape sample absent")
    return ([cv2.resize(cv2.imread(str(f)), (1920, 1534)) for f in files],
            [seen[f.name] for f in files])


def recall_line(found: list, seen: list[set[str]]) -> str:
    """Per class: frames found / frames seen, and frames reported where nobody saw one."""
    parts = []
    for cls in CLASSES:
        reported = [any(d.cls == cls for d in f) for f in found]
        n_seen = sum(cls in s for s in seen)
        hits = sum(r and cls in s for r, s in zip(reported, seen, strict=True))
        extra = sum(r and cls not in s for r, s in zip(reported, seen, strict=True))
        parts.append(f"{hits}/{n_seen} (+{extra})")
    return " | ".join(parts)


def hood_mask(frames: list) -> EgoMask:
    """The hood estimated from the frames, as the processor estimates it from a drive."""
    rows = HoodRows(fps=1.0)
    for i, frame in enumerate(frames):
        rows.add(i, cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
    return EgoMask(rows.hood_row_px())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--yolox", default=str(YOLOX), help="a YOLOX ONNX export")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    frames, seen = _frames()
    mask = hood_mask(frames)
    ssd, yolox = SsdMobileNet(), YoloxOnnx(args.yolox)
    options = {"ssd uncleaned": ssd}
    for name, inner in (("ssd", ssd), ("yolox-nano", yolox)):
        options[f"{name} plain"] = Cleaned(inner, mask)
        options[f"{name} upper crop"] = Cleaned(UpperCrop(inner), mask)
        options[f"{name} 3 upper tiles"] = Cleaned(UpperTiles(inner, 3), mask)
    results = {}
    for name, detector in options.items():
        detector.detect(frames[0])  # warm up
        t0 = time.perf_counter()
        found = [detector.detect(f) for f in frames]
        results[name] = ((time.perf_counter() - t0) / len(frames) * 1000, found)
    base_ms = results["ssd uncleaned"][0]
    print(f"{len(frames)} ApolloScape frames resized to 1920 wide, one thread; hood row "
          f"{mask.hood_row_px}; per class: frames found / frames a person sees it in "
          f"(+ frames reporting one nobody saw)\n")
    print("| option | ms/frame | x SSD plain | " + " | ".join(CLASSES) + " |")
    print("|---" * (3 + len(CLASSES)) + "|")
    for name, (ms, found) in results.items():
        print(f"| {name} | {ms:.1f} | {ms / base_ms:.2f} | {recall_line(found, seen)} |")


if __name__ == "__main__":
    main()
