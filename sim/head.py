"""The simulated driver's head: a real face mesh on a skull, rendered at any yaw, pitch and roll.

The face is MediaPipe's 468-vertex face mesh measured on a licensed photo and textured from
it (`sim/assets/heads/`, made by `scripts/make_head_meshes.py`). It sits on a skull, jaw, ears
and neck (ellipsoid and cylinder meshes) so that profile and back views show what a camera
sees: an ear, hair, the back of a neck, not a stretched photo. A `Look` picks the face and
adds glasses, a cap, a beard, a darker skin tone and a head size. Rendering is perspective
from ~0.7 m, Lambertian with ambient light, anti-aliased by 2x supersampling.

Head coordinates: x to the face's left side as seen by the camera (the subject's left), y
down, z from the face toward the back of the head, in units of half the face's width at the
ears (~7.5 cm). Yaw is positive to the driver's left (the face turns toward image right);
pitch positive chin up; roll positive when the head tilts clockwise in the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Final, NamedTuple

import cv2
import numpy as np

from drivelake.sim.raster import rasterize

ASSETS: Final = Path(__file__).with_name("assets") / "heads"
FACES: Final = ("driver", "hopper", "astronaut")
# MediaPipe face-mesh landmark rings (its topology's facts)
FACE_OVAL: Final = (10, 109, 67, 103, 54, 21, 162, 127, 234, 93, 132, 58, 172, 136, 150, 149,
                    176, 148, 152, 377, 400, 378, 379, 365, 397, 288, 361, 323, 454, 356, 389,
                    251, 284, 332, 297, 338)
EYES: Final = ((33, 246, 161, 160, 159, 158, 157, 173, 133, 155, 154, 153, 145, 144, 163, 7),
               (263, 466, 388, 387, 386, 385, 384, 398, 362, 382, 381, 380, 374, 373, 390, 249))
INNER_LIPS: Final = (78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14,
                     87, 178, 88, 95)
MOUTH_CORNERS, LOWER_LIP = (61, 291), 17
BEARD_JAW: Final = FACE_OVAL[10:27]  # 132 ... 361 along the jaw under the chin
SKULL_CENTRE: Final = np.array([0.0, -0.3, 0.15])
CAMERA_DISTANCE: Final = 9.0  # head units: ~0.7 m
SUPERSAMPLE: Final = 2
DARK_SKIN_BGR: Final = np.array([0.42, 0.50, 0.62])  # multiplies a light-skinned texture
HAT_BGR: Final = np.array([70.0, 40.0, 30.0])
FRAME_BGR: Final = (25, 25, 30)


@dataclass(frozen=True)
class Look:
    """Who is driving: a face and what they wear."""

    face: str = "driver"
    dark_skin: bool = False
    glasses: bool = False
    cap: bool = False
    beard: bool = False
    size: float = 1.0  # head size relative to the face's own (0.9 small, 1.1 large)


class Mesh(NamedTuple):
    vertices: np.ndarray  # (V, 3) head coordinates
    normals: np.ndarray  # (V, 3) outward unit normals
    triangles: np.ndarray  # (T, 3)
    colour: np.ndarray  # (T, 3) BGR of untextured triangles; NaN where the photo textures them
    grain: np.ndarray  # (T,) strength of the hair's strand pattern (0 on skin)
    uv: np.ndarray  # (V, 2) texture pixels (0 off the face)
    strand_px: np.ndarray  # (V, 2) (row, column) in the strand pattern: polar angle, azimuth


def ellipsoid(centre, axes, rings: int = 24, segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a latitude-longitude ellipsoid."""
    theta = np.linspace(0, math.pi, rings + 1)[:, None]
    phi = np.linspace(0, 2 * math.pi, segments, endpoint=False)[None, :]
    unit = np.stack([np.sin(theta) * np.sin(phi), -np.cos(theta) * np.ones_like(phi),
                     np.sin(theta) * np.cos(phi)], -1).reshape(-1, 3)
    return unit * axes + centre, _grid_triangles(rings, segments)


def cylinder(centre_xz, radii_xz, y_range, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of an open vertical elliptic cylinder (the neck)."""
    phi = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    rings = [np.stack([centre_xz[0] + radii_xz[0] * np.sin(phi), np.full(segments, y),
                       centre_xz[1] + radii_xz[1] * np.cos(phi)], -1) for y in y_range]
    return np.concatenate(rings), _grid_triangles(1, segments)


def _grid_triangles(rings: int, segments: int) -> np.ndarray:
    r, s = np.mgrid[0:rings, 0:segments]
    a = r * segments + s
    b = r * segments + (s + 1) % segments
    c, d = a + segments, b + segments
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([b, d, c], -1).reshape(-1, 3)])


def fan(ring: tuple[int, ...]) -> np.ndarray:
    """Triangles closing a ring of vertices (the mesh leaves the eyes and mouth open)."""
    return np.array([(ring[0], ring[k], ring[k + 1]) for k in range(1, len(ring) - 1)])


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals, each triangle's turned away from the point `inside`."""
    v = vertices[triangles]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    flip = ((v.mean(axis=1) - inside) * n).sum(axis=1) < 0
    n[flip] *= -1
    out = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(out, triangles[:, k], n)
    return out / (np.linalg.norm(out, axis=1, keepdims=True) + 1e-12)


@cache
def _face(name: str) -> tuple[dict[str, np.ndarray], np.ndarray]:
    path = ASSETS / f"{name}.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: face mesh missing (scripts/make_head_meshes.py)")
    image = cv2.imread(str(ASSETS / f"{name}.png"))
    if image is None:
        raise FileNotFoundError(f"{ASSETS / name}.png: face texture missing")
    with np.load(path) as data:
        return {k: data[k] for k in data.files}, image


@cache
def texture(look: Look) -> np.ndarray:
    """The face photo with the look's beard, glasses and skin tone painted on (float BGR)."""
    data, photo = _face(look.face)
    uv = data["uv"]
    hair = data["hair_bgr"].astype(np.float32)
    # the photo beyond the face's outline (background, a collar) fades into the skin tone
    inner = np.zeros(photo.shape[:2], np.float32)
    cv2.fillPoly(inner, [np.round(uv[list(FACE_OVAL)]).astype(np.int32)], 1.0)
    face_px = float(np.ptp(uv[:, 0]))
    inner = cv2.erode(inner, np.ones((3, 3), np.uint8), iterations=max(1, int(face_px * 0.03)))
    inner = cv2.GaussianBlur(inner, (0, 0), face_px * 0.02)[..., None]
    image = photo.astype(np.float32) * inner + data["skin_bgr"].astype(np.float32) * (1 - inner)
    if look.beard:
        ring = [*[uv[i] for i in BEARD_JAW], uv[MOUTH_CORNERS[1]], uv[LOWER_LIP],
                uv[MOUTH_CORNERS[0]]]
        mask = np.zeros(image.shape[:2], np.float32)
        cv2.fillPoly(mask, [np.round(np.array(ring)).astype(np.int32)], 1.0)
        grain = np.random.default_rng(7).normal(1.0, 0.25, image.shape[:2]).astype(np.float32)
        mask = cv2.GaussianBlur(mask, (0, 0), 2.0)[..., None] * 0.85
        image = image * (1 - mask) + np.minimum(hair, 80) * grain[..., None] * mask
    if look.dark_skin:
        image = image * DARK_SKIN_BGR.astype(np.float32)
    if look.glasses:
        eye_px = np.linalg.norm(uv[EYES[0][0]] - uv[EYES[0][8]])
        thick = max(2, int(round(eye_px / 9)))
        for eye in EYES:
            pts = uv[list(eye)]
            centre = pts.mean(axis=0)
            axes = (0.85 * np.ptp(pts[:, 0]), 1.6 * np.ptp(pts[:, 1]) + 0.25 * eye_px)
            cv2.ellipse(image, (centre, axes, 0.0), FRAME_BGR, thick, cv2.LINE_AA)
        cv2.line(image, tuple(np.round(uv[EYES[0][8]]).astype(int)),
                 tuple(np.round(uv[EYES[1][8]]).astype(int)), FRAME_BGR, thick, cv2.LINE_AA)
    return image


@cache
def head_mesh(look: Look) -> Mesh:
    """Face, skull, jaw, ears and neck (and a cap) as one mesh in head coordinates."""
    data, _photo = _face(look.face)
    hair = data["hair_bgr"].astype(float)
    skin = data["skin_bgr"].astype(float) * (DARK_SKIN_BGR if look.dark_skin else 1.0)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    face_v = data["vertices"].astype(float)
    face_t = np.concatenate([data["triangles"].astype(np.int64),
                             *(fan(ring) for ring in (*EYES, INNER_LIPS))])
    parts.append((face_v, face_t, np.full((len(face_t), 3), np.nan), np.array([0, -0.1, 0.4])))

    skull_v, skull_t = ellipsoid(tuple(SKULL_CENTRE), (0.97, 1.3, 1.3))
    skull_v = tucked(skull_v, face_v, face_t)
    centroid = skull_v[skull_t].mean(axis=1)
    top = centroid[:, 1] < -0.55
    back = (centroid[:, 2] > 0.35) & (centroid[:, 1] < 0.7)
    colour = np.where((top | back)[:, None], hair, skin)
    if look.cap:
        colour[centroid[:, 1] < -0.9] = HAT_BGR
    parts.append((skull_v, skull_t, colour, SKULL_CENTRE))
    for centre, axes in (((0.0, 0.45, 0.0), (0.8, 0.75, 0.85)),  # jaw and cheeks behind the face
                         ((-1.0, 0.05, 0.2), (0.12, 0.33, 0.22)),  # ears
                         ((1.0, 0.05, 0.2), (0.12, 0.33, 0.22))):
        v, t = ellipsoid(centre, axes, 12, 24)
        v = tucked(v, face_v, face_t)
        tone = skin if centre[0] == 0 else skin * 0.85
        parts.append((v, t, np.tile(tone, (len(t), 1)), np.asarray(centre)))
    neck_v, neck_t = cylinder((0.0, 0.35), (0.55, 0.6), (0.3, 3.5))
    neck_colour = np.tile(skin * 0.8, (len(neck_t), 1))
    neck_colour[neck_v[neck_t].mean(axis=1)[:, 2] > 0.5] = hair * 0.8  # hair at the nape
    parts.append((neck_v, neck_t, neck_colour, np.array([0.0, 1.0, 0.35])))
    if look.cap:
        brim_v, brim_t = ellipsoid((0.0, -1.02, -0.75), (0.95, 0.05, 0.8), 8, 32)
        parts.append((brim_v, brim_t, np.tile(HAT_BGR * 0.8, (len(brim_t), 1)),
                      np.array([0.0, -1.02, -0.75])))
    return _joined(parts, data["uv"], hair, look.size)


def tucked(vertices: np.ndarray, face_v: np.ndarray, face_t: np.ndarray,
           margin: float = 0.06) -> np.ndarray:
    """Vertices pushed back to `margin` behind the face wherever they would stand in front of
    it, seen from straight ahead: the skull and jaw never poke through the face."""
    grid_px, half = 256, 1.6
    xy = (face_v[:, :2] / half + 1) * grid_px / 2
    index, bary = rasterize(xy, face_v[:, 2], face_t, grid_px, grid_px)
    front = np.where(index >= 0, (face_v[face_t[np.maximum(index, 0)], 2] * bary).sum(-1),
                     np.inf)
    cell = np.clip(((vertices[:, :2] / half + 1) * grid_px / 2).astype(int), 0, grid_px - 1)
    behind = front[cell[:, 1], cell[:, 0]] + margin
    out = vertices.copy()
    out[:, 2] = np.where(np.isfinite(behind), np.maximum(vertices[:, 2], behind), vertices[:, 2])
    return out


def _joined(parts, face_uv: np.ndarray, hair_bgr: np.ndarray, size: float) -> Mesh:
    vertices, normals, triangles, colours, uvs = [], [], [], [], []
    base = 0
    for k, (v, t, colour, inside) in enumerate(parts):
        vertices.append(v * size)
        normals.append(vertex_normals(v, t, inside))
        triangles.append(t + base)
        colours.append(colour)
        uvs.append(face_uv if k == 0 else np.zeros((len(v), 2)))
        base += len(v)
    colour = np.concatenate(colours)
    grain = np.where(np.abs(colour - hair_bgr).sum(axis=1) < 1.0, 0.25, 0.0)
    joined = np.concatenate(vertices)
    p = joined - SKULL_CENTRE * size
    polar = np.arccos(np.clip(-p[:, 1] / (np.linalg.norm(p, axis=1) + 1e-9), -1, 1))
    azimuth = np.arctan2(p[:, 0], p[:, 2]) + math.pi
    rows, cols = _strands().shape
    strand_px = np.stack([polar / math.pi * (rows - 1), azimuth / (2 * math.pi) * (cols - 1)], 1)
    return Mesh(joined, np.concatenate(normals), np.concatenate(triangles), colour, grain,
                np.concatenate(uvs).astype(np.float32), strand_px.astype(np.float32))


@cache
def _strands() -> np.ndarray:
    """Hair's strand pattern over (polar angle, azimuth) of the skull: noise streaked from
    the crown down, in [-1, 1]."""
    noise = np.random.default_rng(11).normal(0, 1, (96, 384)).astype(np.float32)
    streaks = cv2.GaussianBlur(noise, (0, 0), sigmaX=0.8, sigmaY=5.0)
    return np.clip(streaks / (3 * streaks.std()), -1, 1)


def bilinear(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Image values at (N, 2) fractional pixel positions, edges clamped."""
    h, w = image.shape[:2]
    x = np.clip(xy[:, 0], 0, w - 1.001)
    y = np.clip(xy[:, 1], 0, h - 1.001)
    x0, y0 = x.astype(int), y.astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    top = image[y0, x0] * (1 - fx) + image[y0, x0 + 1] * fx
    bottom = image[y0 + 1, x0] * (1 - fx) + image[y0 + 1, x0 + 1] * fx
    return top * (1 - fy) + bottom * fy


def rotation(yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """Head -> camera rotation: roll, then pitch (chin up), then yaw (to the driver's left)."""
    y, p, r = (math.radians(a) for a in (yaw_deg, pitch_deg, roll_deg))
    ry = np.array([[math.cos(y), 0, -math.sin(y)], [0, 1, 0], [math.sin(y), 0, math.cos(y)]])
    rx = np.array([[1, 0, 0], [0, math.cos(p), math.sin(p)], [0, -math.sin(p), math.cos(p)]])
    rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return ry @ rx @ rz


def projected(vertices: np.ndarray, r: np.ndarray,
              size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel positions in a size_px square and depths of head points turned by `r`."""
    cam = vertices @ r.T
    depth = cam[:, 2] + CAMERA_DISTANCE
    return cam[:, :2] / depth[:, None] * (size_px * 0.3 * CAMERA_DISTANCE) + size_px / 2, depth


def render_head(size_px: int, yaw_deg: float, pitch_deg: float = 0.0, roll_deg: float = 0.0,
                look: Look = Look(), view: np.ndarray | None = None,
                light_dir: tuple[float, float, float] = (0.3, -0.45, -0.85),
                ambient: float = 0.45) -> tuple[np.ndarray, np.ndarray]:
    """BGR image (float32, 0-255) and coverage alpha (0-1) of the head in a size_px square.

    `view` (3x3) turns head-relative camera axes into the camera's own (a camera off the
    driver's axis); `light_dir` points from the head toward the light, in camera axes (x right,
    y down, z away from the camera). The skull spans ~60% of the square's width.
    """
    mesh = head_mesh(look)
    n_px = size_px * SUPERSAMPLE
    r = rotation(yaw_deg, pitch_deg, roll_deg)
    if view is not None:
        r = view @ r
    xy, depth = projected(mesh.vertices, r, n_px)
    normal = mesh.normals @ r.T
    facing = (normal[mesh.triangles].sum(axis=1)[:, 2] < 0.6) | np.isnan(mesh.colour[:, 0])
    index, bary = rasterize(xy, depth, mesh.triangles[facing], n_px, n_px)
    index = np.where(index >= 0, np.flatnonzero(facing)[index], -1)
    hit = index >= 0
    corners = mesh.triangles[index[hit]]
    # per pixel: the normal, the hair's strand-pattern pixel and the photo's pixel
    attrs = np.concatenate([normal, mesh.strand_px, mesh.uv], axis=1).astype(np.float32)
    at = np.einsum("nk,nkd->nd", bary[hit].astype(np.float32), attrs[corners])
    n = at[:, :3] / (np.linalg.norm(at[:, :3], axis=1, keepdims=True) + 1e-6)
    to_light = np.asarray(light_dir, np.float32) / np.linalg.norm(light_dir)
    shade = ambient + (1 - ambient) * np.clip(n @ to_light, 0, 1)
    colour = mesh.colour[index[hit]].astype(np.float32)
    photo = np.isnan(colour[:, 0])
    if photo.any():
        colour[photo] = bilinear(texture(look), at[photo, 5:7])
    grain = mesh.grain[index[hit]]
    hair = grain > 0
    if hair.any():
        strand = bilinear(_strands()[..., None], at[hair, 3:5][:, ::-1])[:, 0]
        colour[hair] *= (1 + grain[hair] * strand)[:, None]
    image = np.zeros((n_px, n_px, 3), np.float32)
    image[hit] = np.clip(colour * shade[:, None], 0, 255)
    alpha = hit.astype(np.float32)
    small = (size_px, size_px)
    return (cv2.resize(image, small, interpolation=cv2.INTER_AREA),
            cv2.resize(alpha, small, interpolation=cv2.INTER_AREA))
