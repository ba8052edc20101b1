"""Make sim/assets/heads/: the simulated drivers' faces as 468-vertex meshes with their photos.

Each licensed face photo goes through MediaPipe's face landmark model (Apache-2.0, in the
mediapipe wheel), which gives the face's 468 landmarks in 3D; MediaPipe's tessellation edges
give their triangles. The mesh is turned into the face's own frame (x along the outer eye
corners, y from forehead to chin, z from the face toward the back of the head; unit: half the
distance between the face's sides at the ears, landmarks 234 and 454) so that a photo taken
slightly turned still gives a frontal head. Texture coordinates are the landmarks' pixels in
the photo crop saved beside the mesh. Hair and skin colours are sampled from the photo.

Photos (see sim/assets/heads/SOURCE.md): Grace Hopper (matplotlib's sample data, public
domain), Eileen Collins (scikit-image's `astronaut`, public domain), and a driver frame of
jonibek95/Driver-Head-Pose-Estimation (Apache-2.0, in ../shared/realdata), whose burned-in
pose axes are painted out first.

Needs mediapipe, which conflicts with the project's numpy, so run it in a venv of its own:
    python3.11 -m venv /tmp/mpvenv
    /tmp/mpvenv/bin/pip install mediapipe==0.10.14 scikit-image==0.25.2
    /tmp/mpvenv/bin/python scripts/make_head_meshes.py
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import cv2
import numpy as np

OUT = Path("sim/assets/heads")
DRIVER_FRAME = Path("../shared/realdata/driver-headturn-fsanet-frames/demo/img/000200.png")
TEXTURE_MAX_PX = 320
EYE_OUTER = (33, 263)  # the subject's right and left outer eye corners
FOREHEAD, CHIN = 10, 152
SIDES = (234, 454)  # the face's contour at the ears
CHEEKS = (50, 280, 205, 425)


def photos() -> dict[str, np.ndarray]:
    import matplotlib
    import skimage.data

    hopper = cv2.imread(os.path.join(matplotlib.get_data_path(), "sample_data", "grace_hopper.jpg"))
    astronaut = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)
    driver = cv2.imread(str(DRIVER_FRAME))
    if driver is None:
        raise SystemExit(f"{DRIVER_FRAME}: missing (run from the repository root beside ../shared)")
    hsv = cv2.cvtColor(driver, cv2.COLOR_BGR2HSV)
    strokes = ((hsv[..., 1] > 150) & (hsv[..., 2] > 120)).astype(np.uint8) * 255
    driver = cv2.inpaint(driver, cv2.dilate(strokes, np.ones((5, 5), np.uint8)), 5,
                         cv2.INPAINT_TELEA)
    return {"hopper": hopper, "astronaut": astronaut, "driver": driver}


def landmarks(image: np.ndarray) -> np.ndarray:
    """(468, 3) landmark pixels (x, y) and depth in x's pixels (smaller = nearer the camera)."""
    import mediapipe as mp

    with mp.solutions.face_mesh.FaceMesh(static_image_mode=True, max_num_faces=1) as mesh:
        found = mesh.process(cv2.cvtColor(image, cv2.COLOR_BGR2RGB)).multi_face_landmarks
    if not found:
        raise SystemExit("no face found")
    h, w = image.shape[:2]
    return np.array([[p.x * w, p.y * h, p.z * w] for p in found[0].landmark[:468]])


def triangles() -> np.ndarray:
    """The tessellation's triangles: the 3-cliques of its edge graph."""
    import mediapipe as mp

    neighbours: dict[int, set[int]] = {}
    for a, b in mp.solutions.face_mesh.FACEMESH_TESSELATION:
        neighbours.setdefault(a, set()).add(b)
        neighbours.setdefault(b, set()).add(a)
    tris = {tuple(sorted((a, b, c))) for a, ns in neighbours.items() for b in ns
            for c in ns & neighbours[b]}
    return np.array(sorted(tris), np.int16)


def face_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Origin, rotation (columns: the face's x, y, z axes in photo axes) and unit length."""
    x = points[EYE_OUTER[1]] - points[EYE_OUTER[0]]
    x /= np.linalg.norm(x)
    y = points[CHIN] - points[FOREHEAD]
    y -= (y @ x) * x
    y /= np.linalg.norm(y)
    origin = (points[SIDES[0]] + points[SIDES[1]]) / 2
    unit = float(np.linalg.norm(points[SIDES[1]] - points[SIDES[0]]) / 2)
    return origin, np.stack([x, y, np.cross(x, y)], axis=1), unit


def sample_bgr(image: np.ndarray, xy: np.ndarray) -> list[float]:
    """Median colour of 9x9 patches around the given pixels."""
    patches = [image[int(y) - 4:int(y) + 5, int(x) - 4:int(x) + 5].reshape(-1, 3) for x, y in xy]
    return [float(v) for v in np.median(np.concatenate(patches), axis=0)]


def build(name: str, image: np.ndarray, tris: np.ndarray) -> dict[str, np.ndarray]:
    points = landmarks(image)
    origin, rot, unit = face_frame(points)
    vertices = (points - origin) @ rot / unit
    # the texture: the face with a margin, scaled so its longer side is TEXTURE_MAX_PX
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    margin = 0.25 * (hi - lo)
    x0, y0 = np.maximum(lo - margin, 0).astype(int)
    x1, y1 = np.minimum(hi + margin, image.shape[1::-1]).astype(int)
    scale = TEXTURE_MAX_PX / max(x1 - x0, y1 - y0)
    crop = cv2.resize(image[y0:y1, x0:x1], None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    uv = (points[:, :2] - (x0, y0)) * scale
    above = points[FOREHEAD, :2] - 0.35 * (points[CHIN, :2] - points[FOREHEAD, :2])
    hair = sample_bgr(image, np.array([above, above + (0.15 * unit, 0), above - (0.15 * unit, 0)]))
    cv2.imwrite(str(OUT / f"{name}.png"), crop)
    return {"vertices": vertices.astype(np.float32), "uv": uv.astype(np.float32),
            "triangles": tris, "skin_bgr": np.array(sample_bgr(image, points[list(CHEEKS), :2])),
            "hair_bgr": np.array(hair)}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    tris = triangles()
    for name, image in photos().items():
        np.savez_compressed(OUT / f"{name}.npz", **build(name, image, tris))
    for path in sorted(OUT.glob("*.np[z]")) + sorted(OUT.glob("*.png")):
        print(f"{path}  sha256 {hashlib.sha256(path.read_bytes()).hexdigest()}")
    print(f"{len(tris)} triangles")


if __name__ == "__main__":
    main()
