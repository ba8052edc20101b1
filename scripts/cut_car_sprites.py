"""Cut the simulator's car sprites from a real road clip: two passenger cars seen from behind.

    python scripts/cut_car_sprites.py [../shared/realdata/udacity-vehicle-detection/test_video.mp4]

The simulator's cars were shaded boxes that no COCO-trained detector calls a car, so scene
object counts and tracks could not be measured on simulated drives. This takes frame 0 of
Udacity's CarND-Vehicle-Detection test clip (MIT), separates each car from the road with
OpenCV's GrabCut seeded by a hand-set box (fixed iterations: the same input gives the same
sprite), crops to the car's mask and writes RGBA PNGs to `sim/assets/cars/`, printing their
sha256 for the source note.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT.parent / "shared" / "realdata" / "udacity-vehicle-detection" / "test_video.mp4"
OUT = ROOT / "sim" / "assets" / "cars"
FRAME = 0
CARS = {"dark_sedan": (800, 400, 950, 502), "light_sedan": (995, 398, 1198, 504)}  # x0 y0 x1 y1
GRABCUT_ITERATIONS = 8


def cut(frame: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """The car inside `box` as BGRA, cropped to its mask."""
    mask = np.zeros(frame.shape[:2], np.uint8)
    x0, y0, x1, y1 = box
    rect = (x0, y0, x1 - x0, y1 - y0)
    cv2.setRNGSeed(0)
    cv2.grabCut(frame, mask, rect, np.zeros((1, 65)), np.zeros((1, 65)), GRABCUT_ITERATIONS,
                cv2.GC_INIT_WITH_RECT)
    car = np.isin(mask, (cv2.GC_FGD, cv2.GC_PR_FGD)).astype(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(car)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    contours, _ = cv2.findContours((labels == biggest).astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_SIMPLE)
    car = np.zeros_like(car)  # a car seen from behind is about convex: its hull fills the
    cv2.fillConvexPoly(car, cv2.convexHull(contours[0]), 255)  # glass GrabCut took for road
    ys, xs = np.nonzero(car)
    crop = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    return np.dstack([frame[crop], cv2.GaussianBlur(car[crop], (3, 3), 0)])


def main() -> None:
    clip = Path(sys.argv[1]) if len(sys.argv) > 1 else CLIP
    capture = cv2.VideoCapture(str(clip))
    for _ in range(FRAME + 1):
        ok, frame = capture.read()
    if not ok:
        raise SystemExit(f"{clip}: cannot read frame {FRAME}")
    OUT.mkdir(parents=True, exist_ok=True)
    for name, box in CARS.items():
        path = OUT / f"{name}.png"
        cv2.imwrite(str(path), cut(frame, box))
        print(f"- {path.name} {hashlib.sha256(path.read_bytes()).hexdigest()}")


if __name__ == "__main__":
    main()
