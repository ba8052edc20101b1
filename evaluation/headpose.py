"""Head pose against the truth frames: yaw error per 15-degree bin of the true yaw, out to
+-135 degrees (the paper's range, section 4.6), and how often a pose was given at all.

Frames count where the head-pose processor looked (it has a row for them); a frame it looked at
without giving a yaw counts against the share with a pose, not in the error.
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np

BIN_DEG: Final = 15.0
RANGE_DEG: Final = 135.0
HEADPOSE_COLUMNS: Final = ("drive_id", "frame", "yaw_deg")


def headpose_measures(true_yaw_deg: np.ndarray, est_yaw_deg: np.ndarray,
                      n_not_processed: int = 0) -> dict[str, Any]:
    """Per bin of the true yaw: frames, share with a pose, MAE and signed bias of the yaw; the
    same overall. `est_yaw_deg` is NaN where the processor gave no pose."""
    true_yaw = np.asarray(true_yaw_deg, dtype=float)
    est = np.asarray(est_yaw_deg, dtype=float)
    edges = np.arange(-RANGE_DEG, RANGE_DEG + BIN_DEG, BIN_DEG)
    bins = {}
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        inside = (true_yaw >= lo) & ((true_yaw < hi) | ((hi == RANGE_DEG) & (true_yaw <= hi)))
        if inside.any():
            bins[f"{lo:+.0f}..{hi:+.0f}"] = _summary(true_yaw[inside], est[inside])
    beyond = np.abs(true_yaw) > RANGE_DEG
    return {"all": _summary(true_yaw, est), "by_yaw_bin": bins,
            "n_beyond_range": int(beyond.sum()), "n_not_processed": int(n_not_processed)}


def _summary(true_yaw: np.ndarray, est: np.ndarray) -> dict[str, Any]:
    posed = ~np.isnan(est)
    err = est[posed] - true_yaw[posed]
    return {"n_frames": int(true_yaw.size),
            "with_pose": float(posed.mean()) if true_yaw.size else None,
            "mae_deg": float(np.mean(np.abs(err))) if err.size else None,
            "bias_deg": float(np.mean(err)) if err.size else None,
            "rmse_deg": float(np.sqrt(np.mean(err ** 2))) if err.size else None}
