"""`drivelake plot VISIT_ID --out visit.png`: one visit's signals as the paper's Figures 5-9, no
viewer needed.

Five panels on one time axis (seconds from the window's start, drive clock): the overlay speed
with the halts shaded (Fig. 5), the stop-line peak rows with the crossings (Fig. 6), the
optical-flow M1 with the turns shaded (Fig. 7), the largest traffic-light and stop-sign boxes
(Fig. 8's density), and head yaw with the scan threshold and the scan peaks (Fig. 9). The
entry and exit the bounds chose are drawn across all five. A panel whose processor has not run
says so instead of drawing an empty axis: not measured is not zero. The rows are the
explorer's (`explorer.data.load`), so the plot and the recording show the same thing.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drivelake.explorer.data import ExplorerData  # noqa: E402

PANELS = ("speed (m/s)", "stop-line row (px in its box)", "M1 (px)", "sign box area (px²)",
          "head yaw (deg)")


def _not_measured(ax, why: str, missing: list[str]) -> None:
    missing.append(why.split()[0])
    ax.text(0.5, 0.5, f"not measured: {why}", transform=ax.transAxes, ha="center",
            va="center", color="0.45")


def _series(rows: list[dict], key: str, ts_of: dict[int, float],
            frame_key: str = "frame") -> tuple[np.ndarray, np.ndarray]:
    rows = [r for r in rows if r[frame_key] in ts_of and r[key] is not None]
    return (np.array([ts_of[r[frame_key]] for r in rows], dtype=float),
            np.array([float(r[key]) for r in rows], dtype=float))


def plot_visit(data: ExplorerData, out: str | Path,
               threshold_deg: float = 20.0) -> tuple[Path, list[str]]:
    """Write the five panels of `data`'s window to `out` (PNG); returns the path and the
    processors whose panels are not measured."""
    missing: list[str] = []
    scene = data.frames["scene"]
    t0 = data.window.start_s
    ts_of = {int(k): float(t) - t0 for k, t in zip(scene["frame"], scene["ts_s"], strict=True)}
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(10, 11), sharex=True)
    speed, peaks, m1, signs, yaw = axes
    speed.plot(scene["ts_s"] - t0, scene["speed_mps"], color="tab:blue")
    for halt in data.tables["halts"]:
        speed.axvspan(halt["start_s"] - t0, halt["end_s"] - t0, color="tab:orange", alpha=0.25)
    rows = data.tables["stopline_peaks"]
    if rows:
        peaks.scatter(*_series(rows, "row_px", ts_of), s=6, color="tab:green")
        peaks.invert_yaxis()  # image rows grow downward, toward the bumper
        for crossing in data.tables["crossings"]:
            peaks.axvline(crossing["ts_s"] - t0, color="tab:green", linestyle=":")
    else:
        _not_measured(peaks, "stoplines has not run on this drive", missing)
    if data.tables["motion"]:
        m1.plot(*_series(data.tables["motion"], "m1_smooth_px", ts_of), color="tab:purple")
        for turn in data.tables["turns"]:
            m1.axvspan(turn["start_s"] - t0, turn["end_s"] - t0, color="tab:purple", alpha=0.15)
            m1.text(turn["peak_s"] - t0, 0, turn["direction"], color="tab:purple", va="bottom")
    else:
        _not_measured(m1, "motion has not run on this drive", missing)
    density = data.tables["sign_density"]
    for cls, colour in (("traffic light", "tab:red"), ("stop sign", "tab:brown")):
        t, area = _series([r for r in density if r["class"] == cls], "area_px", ts_of)
        if t.size:
            signs.scatter(t, area, s=8, color=colour, label=cls)
    if density:
        signs.legend(loc="upper right")
    elif not data.tables["objects"]:
        _not_measured(signs, "objects has not run on this window", missing)
    head = data.tables["headpose"]
    if head:
        yaw.plot([r["ts_s"] - t0 for r in head], [r["yaw_deg"] for r in head],
                 color="tab:gray")
        for sign in (1, -1):
            yaw.axhline(sign * threshold_deg, color="0.6", linestyle="--", linewidth=0.8)
        scans = data.tables["scans"]
        yaw.scatter([s["peak_s"] - t0 for s in scans], [s["peak_yaw_deg"] for s in scans],
                    color="tab:red", zorder=3, label=f"{len(scans)} scan(s)")
        yaw.legend(loc="upper right")
    else:
        _not_measured(yaw, "headpose has not run (or no cabin video)", missing)
    for row in data.summary:
        for key, colour in (("entry_s", "tab:green"), ("exit_s", "magenta")):
            if row.get(key) is not None:
                for ax in axes:
                    ax.axvline(row[key] - t0, color=colour, linewidth=1.5)
    for ax, label in zip(axes, PANELS, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    yaw.set_xlabel("seconds from the window's start (drive clock); green: entry, magenta: exit")
    signage = ", ".join(f"signage {r.get('signage') or 'not measured'}, "
                        f"manoeuvre {r.get('maneuver') or 'not measured'}" for r in data.summary)
    fig.suptitle(f"{data.window.visit_id or data.window.drive_id}: {signage or 'no visit'}")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out, missing
