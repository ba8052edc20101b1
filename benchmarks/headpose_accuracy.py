"""Yaw accuracy of `headpose` on the simulator's rendered driver, per 15 deg bin of true yaw.

    python -m benchmarks.headpose_accuracy [--size 640x360] [--plot headpose_accuracy.png]

The driver's head sweeps -135..+135 deg and back at 60 deg/s, as in a wide scan, under two
cabin lights (bright, dim) with the camera on the driver's straight-ahead; each frame goes
through the processor's own path (head crop, CLAHE, face box tracking, WHENet). Prints MAE
per bin, overall MAE +- SD and RMSE beside the paper's 6.75 +- 5.0 deg / 8.4 deg, and the share
of frames where the face detector saw the face; writes the error plot.
"""

from __future__ import annotations

import argparse

import numpy as np

from drivelake.processors.headpose import Headpose, HeadposeEstimator
from drivelake.sim.cabin import CabinRenderer
from drivelake.sim.cli import parse_size

SWEEP_DEG_PER_S = 60.0
FPS = 30.0
LIMIT_DEG = 135.0
BIN_DEG = 15.0
PAPER = {"mae": 6.75, "sd": 5.0, "rmse": 8.4}


def sweep_deg() -> np.ndarray:
    """-135 -> +135 -> -135 at SWEEP_DEG_PER_S, one value per frame."""
    step = SWEEP_DEG_PER_S / FPS
    up = np.arange(-LIMIT_DEG, LIMIT_DEG + step / 2, step)
    return np.concatenate([up, up[::-1][1:]])


def measure(width_px: int, height_px: int,
            light: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(true yaw, estimated yaw, face found) per frame of one sweep."""
    crop = (int(width_px * 0.42 - height_px * 0.28), int(height_px * 0.42 - height_px * 0.21),
            int(width_px * 0.42 + height_px * 0.28), int(height_px * 0.42 + height_px * 0.21))
    renderer = CabinRenderer(width_px, height_px, np.random.default_rng(0), 0.0, light)
    estimator = HeadposeEstimator(Headpose.defaults, crop)
    truth = sweep_deg()
    rows = [estimator.estimate(renderer.render(float(y))) for y in truth]
    return (truth, np.array([r["yaw_raw_deg"] for r in rows]),
            np.array([r["face_found"] for r in rows]))


def bin_table(truth: np.ndarray, est: np.ndarray) -> list[tuple[float, int, float, float]]:
    """(bin start, frames, MAE, mean signed error) per BIN_DEG bin of true yaw."""
    err = est - truth
    out = []
    for lo in np.arange(-LIMIT_DEG, LIMIT_DEG, BIN_DEG):
        m = (truth >= lo) & (truth < lo + BIN_DEG)
        if m.any():
            out.append((float(lo), int(m.sum()), float(np.abs(err[m]).mean()),
                        float(err[m].mean())))
    return out


def plot(results: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for label, (truth, est, _found) in results.items():
        ax1.plot(truth, est, ".", ms=3, label=label)
        table = bin_table(truth, est)
        ax2.bar([t[0] + BIN_DEG / 2 + (3 if label == "dim" else -3) for t in table],
                [t[2] for t in table], width=6, label=label)
    ax1.plot([-LIMIT_DEG, LIMIT_DEG], [-LIMIT_DEG, LIMIT_DEG], "k--", lw=1)
    ax1.set(xlabel="true yaw (deg, + = driver's left)", ylabel="estimated yaw (deg)",
            title="headpose on the simulated driver")
    ax2.axhline(PAPER["mae"], color="k", ls="--", lw=1, label="paper MAE 6.75")
    ax2.set(xlabel="true yaw bin (deg)", ylabel="MAE (deg)", title="MAE per 15 deg bin")
    for ax in (ax1, ax2):
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360", help="cabin frame size WxH")
    parser.add_argument("--plot", default="headpose_accuracy.png")
    args = parser.parse_args()
    w, h = parse_size(args.size)
    results = {label: measure(w, h, light) for label, light in (("bright", 1.0), ("dim", 0.45))}
    print(f"cabin {w}x{h}; sweep +-{LIMIT_DEG:g} deg at {SWEEP_DEG_PER_S:g} deg/s")
    print("bin (deg)     " + "".join(f"{label:>16}" for label in results))
    tables = {label: bin_table(t, e) for label, (t, e, _f) in results.items()}
    for row in zip(*tables.values()):
        print(f"[{row[0][0]:5.0f},{row[0][0] + BIN_DEG:5.0f})  "
              + "".join(f"   MAE {r[2]:5.1f} ({r[3]:+5.1f})" for r in row))
    for label, (truth, est, found) in results.items():
        err = np.abs(est - truth)
        print(f"{label:>6}: MAE {err.mean():.2f} +- {err.std():.2f} deg, RMSE "
              f"{np.sqrt((err ** 2).mean()):.2f} deg, face found on {found.mean():.0%} of frames "
              f"(paper: {PAPER['mae']} +- {PAPER['sd']}, RMSE {PAPER['rmse']})")
    plot(results, args.plot)
    print(f"plot -> {args.plot}")


if __name__ == "__main__":
    main()
