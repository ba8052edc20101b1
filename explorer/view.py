"""`drivelake view`: write a visit's (or a drive's) recording, then show it.

With `--out` the .rrd is the result. Otherwise the recording goes to the lake's `views/`
folder and opens in the native Rerun viewer where a display exists, else (or with `--serve`)
in Rerun's web viewer, served by drivelake on 127.0.0.1 only with nothing fetched from outside
(explorer/webviewer.py). Rerun's anonymous usage analytics are turned off
first: nothing about a study leaves the machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Final

from drivelake.explorer.data import load
from drivelake.explorer.record import write_recording
from drivelake.warehouse import Lake, connect

LOCALHOST: Final = "127.0.0.1"


def rerun_cli() -> list[str]:
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def disable_analytics() -> None:
    subprocess.run([*rerun_cli(), "analytics", "disable"], capture_output=True, check=False)


def has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def scan_threshold_deg(lake: Lake) -> float:
    """The lake's head-scan yaw threshold (drawn as ±lines on the yaw plot)."""
    return connect(lake).execute("SELECT param('scan_yaw_threshold_deg')").fetchall()[0][0]


def record(lake: Lake, target: str, out: str | Path | None, whole_drive: bool,
           threshold_deg: float) -> tuple[Path, dict]:
    data = load(lake, drive_id=target) if whole_drive else load(lake, visit_id=target)
    path = Path(out) if out else lake.root / "views" / f"{target}.rrd"
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(f".{path.name}.tmp")
    counts = write_recording(data, part, threshold_deg)
    part.replace(path)
    return path, counts


def show(path: Path, serve: bool, port: int) -> int:
    """Open the recording: the native viewer, or drivelake's guarded web viewer on localhost
    (blocks until Ctrl-C)."""
    disable_analytics()
    if serve or not has_display():
        from drivelake.explorer.webviewer import recording_app, viewer_assets
        from drivelake.explorer.webviewer import serve as serve_app

        app = recording_app(path, viewer_assets(rerun_cli()))
        print(f"serving the web viewer on http://{LOCALHOST}:{port} (Ctrl-C to stop)")
        serve_app(app, port)
        return 0
    return subprocess.call([*rerun_cli(), str(path)])
