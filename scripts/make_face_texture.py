"""Make sim/assets/face_texture.png, the simulated driver's face, from a real driver frame.

Source: frame 000200 of jonibek95/Driver-Head-Pose-Estimation (Apache-2.0; copied into
../shared/realdata/driver-headturn-fsanet-frames/), a near-frontal face (peer yaw -8.7 deg)
with FSA-Net's pose axes drawn on it. The drawn axes are painted out (saturated red, green and
blue strokes, inpainted), and the face is made left-right symmetric by mirroring its cleaner
image-left half about the eyes' midline, so that the texture itself looks straight ahead.
Run from the repository root: python scripts/make_face_texture.py
"""

from pathlib import Path

import cv2
import numpy as np

SRC = Path("../shared/realdata/driver-headturn-fsanet-frames/demo/img/000200.png")
OUT = Path("sim/assets/face_texture.png")
CROP = (700, 100, 960, 360)  # x0, y0, x1, y1 around the head in the 1280x720 frame
MIDLINE_X = 126  # eyes' midline in the 260 px crop
TEXTURE_PX = (160, 200)  # width, height: the head's frontal projection


def main() -> None:
    frame = cv2.imread(str(SRC))
    x0, y0, x1, y1 = CROP
    crop = frame[y0:y1, x0:x1]
    hsv = cv2.cvtColor(crop, cv2.COLOR_BGR2HSV)
    strokes = ((hsv[..., 1] > 150) & (hsv[..., 2] > 120)).astype(np.uint8) * 255
    strokes = cv2.dilate(strokes, np.ones((5, 5), np.uint8))
    clean = cv2.inpaint(crop, strokes, 5, cv2.INPAINT_TELEA)
    left = clean[:, :MIDLINE_X]
    sym = np.concatenate([left, left[:, ::-1]], axis=1)
    # the head's frontal ellipse spans most of the crop: keep a margin of hair at the top
    face = sym[0:250, MIDLINE_X - 100:MIDLINE_X + 100]
    cv2.imwrite(str(OUT), cv2.resize(face, TEXTURE_PX, interpolation=cv2.INTER_AREA))
    print(f"{OUT}: {TEXTURE_PX[0]}x{TEXTURE_PX[1]}")


if __name__ == "__main__":
    main()
