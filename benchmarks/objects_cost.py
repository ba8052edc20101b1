"""`objects` cost per option (ms/frame) and what each finds on the ApolloScape frames.

    python -m benchmarks.objects_cost

Baseline in the same run: the plain 300x300 SSD pass on the same frames. Reports ms/frame for
plain, upper-crop (a second pass on the upper-central quarter) and every-3rd-frame, and the
number of frames with a traffic light / stop sign / car for each option, and 3 upper tiles.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2

from processors.detectors import SsdMobileNet, UpperCrop, UpperTiles

APOLLO = Path(__file__).resolve().parents[1].parent / "shared/realdata/apolloscape-road05-subset/ColorImage_road05"


def _frames() -> list:
    files = sorted(APOLLO.glob("*.jpg"))
    if not files:
        raise SystemExit(f"{APOLLO}: ApolloScape sample absent")
    return [cv2.resize(cv2.imread(str(f)), (1920, 1534)) for f in files]


def main() -> None:
    frames = _frames()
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
    print(f"{len(frames)} ApolloScape frames resized to 1920 wide")
    for name, (ms, found) in results.items():
        counts = {c: sum(any(d.cls == c for d in f) for f in found)
                  for c in ("traffic light", "stop sign", "car")}
        print(f"{name:13s} {ms:6.1f} ms/frame ({ms / base_ms:.2f}x plain); frames with "
              + ", ".join(f"{c}: {n}" for c, n in counts.items()))
    print(f"every 3rd frame: {base_ms / 3:.1f} ms/frame on average (signage rule then > 20/3 frames)")


if __name__ == "__main__":
    main()
