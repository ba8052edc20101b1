"""`drivelake view`: write a visit's (or a drive's) recording, then show it.

With `--out` the .rrd is the result. Otherwise the recording goes to the lake's `views/`
folder and opens in the native Rerun viewer where a display exists, else (or with `--serve`)
in the web viewer served on 127.0.0.1 only. Rerun's anonymous usage analytics are turned off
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
from drivelake.warehouse import Lake

LOCALHOST: Final = "127.0.0.1"


def rerun_cli() -> list[str]:
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def disable_analytics() -> None:
    subprocess.run([*rerun_cli(), "analytics", "disable"], capture_output=True, check=False)


def has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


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
    """Open the recording: native viewer, or the web viewer on localhost (blocks)."""
    disable_analytics()
    if serve or not has_display():
        print(f"serving the web viewer on http://{LOCALHOST}:{port} (Ctrl-C to stop)")
        cmd = [*rerun_cli(), "--web-viewer", "--bind", LOCALHOST, "--web-viewer-port",
               str(port), "--port", str(port + 1), str(path)]  # its gRPC proxy next to it
    else:
        cmd = [*rerun_cli(), str(path)]
    return subprocess.call(cmd)
