"""Yaw accuracy of `headpose` on the simulated driver, per 15 deg bin of true yaw.

    python -m benchmarks.headpose_accuracy [--size 640x360] [--step-deg 2]
        [--faces driver,hopper,astronaut] [--mounts windscreen,a_pillar,dash]
        [--lights day,dusk,ir] [--plot headpose_accuracy.png]

For each face, cabin camera mount and cabin light, the mesh head (`sim.head`) turns from
straight ahead to 135 deg left, across to 135 deg right and back (yaw relative to the
driver's straight-ahead; a driver starts looking ahead, so the face is seen first). Every
frame goes through the processor's own path: head crop, CLAHE, face box tracking, the pose
model, unsure head-square readings left out, the median track over `smooth_frames` (3 deg
steps are a 90 deg/s scan at 30 fps) and the dropping of stretches no head could have turned
to (`driver_yaw_deg`: those frames have no angle, and the share of frames with one is
printed); `max_yaw_deg` is not
applied, so every other frame's angle counts, a misread included.
The estimate is referred to the driver's straight-ahead as the pipeline does it, by the
camera's forward offset: here the median raw yaw over the frames within 3 deg of straight
ahead. `--set KEY=VALUE` changes a processor parameter. Prints MAE and mean signed error per
bin over all configurations, overall MAE +- SD and RMSE beside the paper's 6.75 +- 5.0 deg /
8.4 deg, MAE per configuration with the share of frames the face detector saw the face, and
writes a plot of the errors.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from drivelake.processors.headpose import (
    Headpose,
    HeadposeEstimator,
    driver_yaw_deg,
    median_track_deg,
    wrap_deg,
)
from drivelake.sim.cabin import MOUNTS, CabinRenderer, head_crop_box
from drivelake.sim.cli import parse_size
from drivelake.sim.head import FACES, Look

LIMIT_DEG = 135.0
SWEEP_FPS = 30.0  # the sweep's frame rate: 3 deg steps are 90 deg/s
BIN_DEG = 15.0
AHEAD_DEG = 3.0
PAPER = {"mae": 6.75, "sd": 5.0, "rmse": 8.4}
MOUNT_OFFSET_DEG = {"windscreen": 15.0, "a_pillar": -30.0, "dash": 0.0}


def sweep_deg(step_deg: float) -> np.ndarray:
    """Ahead -> +135 -> -135 -> ahead: a driver starts and ends looking ahead."""
    out_left = np.arange(0.0, LIMIT_DEG, step_deg)
    across = np.arange(LIMIT_DEG, -LIMIT_DEG, -step_deg)
    back = np.arange(-LIMIT_DEG, step_deg / 2, step_deg)
    return np.concatenate([out_left, across, back])


def measure(width_px: int, height_px: int, face: str, mount: str, light: str,
            step_deg: float, params: dict[str, float] | None = None,
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(true yaw, yaw error, face found) per frame of one sweep; the error is NaN where the
    processor gave no angle."""
    renderer = CabinRenderer(width_px, height_px, np.random.default_rng(0),
                             MOUNT_OFFSET_DEG[mount], 1.0, Look(face), MOUNTS[mount].tilt_deg,
                             light)
    estimator_params = {**Headpose.defaults, **(params or {})}
    crop = tuple(int(v) for v in head_crop_box(width_px, height_px))
    estimator = HeadposeEstimator(estimator_params, crop)
    truth = sweep_deg(step_deg)
    rows = [estimator.estimate(renderer.render(float(y))) for y in truth]
    window = int(estimator_params["smooth_frames"])
    raw = np.array([np.nan if r["yaw_raw_deg"] is None else r["yaw_raw_deg"] for r in rows])
    offset = float(np.nanmedian(median_track_deg(raw, window)[np.abs(truth) <= AHEAD_DEG]))
    driver = driver_yaw_deg(rows, np.arange(len(truth)) / SWEEP_FPS, offset, window)
    return truth, wrap_deg(driver - truth), np.array([r["face_found"] for r in rows])


def bin_table(truth: np.ndarray, err: np.ndarray) -> list[tuple[float, int, float, float]]:
    """(bin start, frames, MAE, mean signed error) per BIN_DEG bin of true yaw."""
    out = []
    for lo in np.arange(-LIMIT_DEG, LIMIT_DEG, BIN_DEG):
        m = (truth >= lo) & (truth < lo + BIN_DEG + (1e-9 if lo + BIN_DEG >= LIMIT_DEG else 0))
        if m.any():
            out.append((float(lo), int(m.sum()), float(np.abs(err[m]).mean()),
                        float(err[m].mean())))
    return out


def plot(results: dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray, np.ndarray]],
         path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for (face, mount, light), (truth, err, _found) in results.items():
        ax1.plot(truth, truth + err, ".", ms=2, alpha=0.5, label=f"{face}/{mount}/{light}")
    truth = np.concatenate([r[0] for r in results.values()])
    err = np.concatenate([r[1] for r in results.values()])
    measured = np.isfinite(err)  # as the printed table: a frame without an angle has no error
    table = bin_table(truth[measured], err[measured])
    ax2.bar([t[0] + BIN_DEG / 2 for t in table], [t[2] for t in table], width=BIN_DEG * 0.8)
    ax1.plot([-LIMIT_DEG, LIMIT_DEG], [-LIMIT_DEG, LIMIT_DEG], "k--", lw=1)
    ax1.set(xlabel="true yaw (deg, + = driver's left)", ylabel="estimated yaw (deg)",
            title="headpose on the simulated drivers")
    ax1.legend(fontsize=5, ncol=2, markerscale=4)
    ax2.axhline(PAPER["mae"], color="k", ls="--", lw=1, label="paper MAE 6.75")
    ax2.axhline(12.0, color="r", ls=":", lw=1, label="12 deg per bin")
    ax2.set(xlabel="true yaw bin (deg)", ylabel="MAE (deg)", title="MAE per 15 deg bin, all")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360", help="cabin frame size WxH")
    parser.add_argument("--step-deg", type=float, default=2.0, help="yaw step between frames")
    parser.add_argument("--faces", default=",".join(FACES))
    parser.add_argument("--mounts", default=",".join(MOUNTS))
    parser.add_argument("--lights", default="day,dusk,ir")
    parser.add_argument("--plot", default="headpose_accuracy.png")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a [processors.headpose] number, e.g. smooth_frames=1")
    args = parser.parse_args()
    params = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
    w, h = parse_size(args.size)
    configs = list(itertools.product(args.faces.split(","), args.mounts.split(","),
                                     args.lights.split(",")))
    results = {}
    started = time.perf_counter()
    for k, config in enumerate(configs, 1):
        results[config] = measure(w, h, *config, args.step_deg, params)
        elapsed_s = time.perf_counter() - started
        print(f"[{k}/{len(configs)}] {'/'.join(config)} done, {elapsed_s:.0f} s", flush=True)
    print(f"cabin {w}x{h}; sweep +-{LIMIT_DEG:g} deg in {args.step_deg:g} deg steps; "
          f"{len(configs)} configurations; parameters {params or 'as default'}")
    truth = np.concatenate([r[0] for r in results.values()])
    err = np.concatenate([r[1] for r in results.values()])
    measured = np.isfinite(err)
    print("bin (deg)      frames    MAE   mean error")
    for lo, n, mae, bias in bin_table(truth[measured], err[measured]):
        print(f"[{lo:5.0f},{lo + BIN_DEG:5.0f})  {n:6d}  {mae:6.1f}  {bias:+6.1f}"
              + ("   > 12" if mae > 12 else ""))
    e = np.abs(err[measured])
    print(f"overall: MAE {e.mean():.2f} +- {e.std():.2f} deg, RMSE {np.sqrt((e ** 2).mean()):.2f}"
          f" deg on {measured.mean():.0%} of frames with an angle (paper: {PAPER['mae']} +- "
          f"{PAPER['sd']}, RMSE {PAPER['rmse']})")
    print("configuration                    MAE    RMSE  face seen")
    for (face, mount, light), (_t, err_c, found) in results.items():
        ec = np.abs(err_c[np.isfinite(err_c)])
        rmse = np.sqrt((ec ** 2).mean())
        print(f"{face:>9}/{mount:<10}/{light:<4}  {ec.mean():6.1f}  {rmse:6.1f}"
              f"  {found.mean():6.0%}")
    plot(results, args.plot)
    print(f"plot -> {args.plot}")


if __name__ == "__main__":
    main()
