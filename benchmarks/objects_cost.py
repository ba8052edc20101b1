"""`objects` cost per option (ms/frame) and what each finds on the ApolloScape frames.

    python -m benchmarks.objects_cost

Baseline in the same run: the plain 300x300 SSD pass on the same frames. Reports ms/frame for
plain, upper-crop (a second pass on the upper-central quarter), 3 upper tiles and
every-3rd-frame, and per class the frame recall against our presence labels
(`benchmarks/data/apolloscape_presence.csv`: frames where a person sees the class, found by the
option) and the frames where it reports a class nobody saw.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import cv2

from drivelake.processors.detectors import SsdMobileNet, UpperCrop, UpperTiles

APOLLO = (Path(__file__).resolve().parents[1].parent
          / "shared/realdata/apolloscape-road05-subset/ColorImage_road05")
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
        parts.append(f"{cls} {hits}/{n_seen} (+{extra})")
    return ", ".join(parts)


def main() -> None:
    frames, seen = _frames()
    plain = SsdMobileNet()
    crop = UpperCrop(plain)
    plain.detect(frames[0])  # warm up
    results = {}
    for name, detector in (("plain", plain), ("upper-crop", crop),
                           ("3 upper tiles", UpperTiles(plain, 3))):
        t0 = time.perf_counter()
        found = [detector.detect(f) for f in frames]
        ms = (time.perf_counter() - t0) / len(frames) * 1000
        results[name] = (ms, found)
    base_ms = results["plain"][0]
    print(f"{len(frames)} ApolloScape frames resized to 1920 wide; per class: frames found / "
          f"frames a person sees it in (+ frames reporting one nobody saw)")
    for name, (ms, found) in results.items():
        print(f"{name:13s} {ms:6.1f} ms/frame ({ms / base_ms:.2f}x plain); "
              f"{recall_line(found, seen)}")
    print(f"every 3rd frame: {base_ms / 3:.1f} ms/frame on average "
          f"(signage rule then > 20/3 frames)")


if __name__ == "__main__":
    main()
