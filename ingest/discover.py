"""Find participants and drives in the ingest input layout.

    SRC/<participant_id>/profile.toml          the vehicle profile
    SRC/<participant_id>/<drive>/scene*.mp4     scene video, one file or ordered segments
                                                (or an image sequence: stills named by time)
    SRC/<participant_id>/<drive>/cabin*.mp4     cabin video (optional)
    SRC/<participant_id>/<drive>/*.csv|*.gpx    the telematics drive log
    SRC/<participant_id>/<drive>/profile.toml   optional, overrides the participant's

SRC may also be one participant folder. A folder with drive videos but no profile gets one
proposed by `ingest.calibrate` (see `ingest.pipeline.ingest`); other folders without a profile
are not participants.
"""

from __future__ import annotations

import fnmatch
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from drivelake.ingest.drivelog import LOG_SUFFIXES
from drivelake.ingest.profile import PROFILE_NAME
from drivelake.media.video import IMAGE_SUFFIXES, is_image

VIDEO_SUFFIXES: Final = (".mp4", ".mov", ".avi", ".mkv", ".m4v", ".ts")
PARTICIPANT_RE: Final = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")


@dataclass
class DriveSource:
    participant_id: str
    folder: Path
    profile_file: Path
    log_file: Path | None = None
    videos: list[Path] = field(default_factory=list)


def natural_key(path: Path) -> list[object]:
    """Sort key that puts `seg_2` before `seg_10`."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", path.name)]


def camera_files(videos: list[Path], glob: str) -> list[Path]:
    """The ordered segment files of one camera, by the profile's file glob: its videos, or,
    where none match, its stills (an image sequence)."""
    matched = sorted((v for v in videos if fnmatch.fnmatch(v.name.lower(), glob.lower())),
                     key=natural_key)
    moving = [v for v in matched if not is_image(v)]
    return moving or matched


def _drives_of(participant: Path) -> list[DriveSource]:
    default_profile = participant / PROFILE_NAME
    drives = []
    for folder in sorted((p for p in participant.iterdir() if p.is_dir()), key=natural_key):
        files = [f for f in folder.iterdir() if f.is_file() and not f.name.startswith(".")]
        media = VIDEO_SUFFIXES + tuple(IMAGE_SUFFIXES)
        videos = sorted((f for f in files if f.suffix.lower() in media), key=natural_key)
        logs = sorted((f for f in files if f.suffix.lower() in LOG_SUFFIXES), key=natural_key)
        if not videos and not logs:
            continue
        own_profile = folder / PROFILE_NAME
        drives.append(DriveSource(participant.name, folder,
                                  own_profile if own_profile.exists() else default_profile,
                                  logs[0] if logs else None, videos))
    return drives


def first_video_without_profile(participant: Path) -> Path | None:
    """The first video in the drive folders of a folder that has no profile, or None (then it
    is no participant at all)."""
    for folder in sorted((p for p in participant.iterdir() if p.is_dir()), key=natural_key):
        videos = sorted((f for f in folder.iterdir()
                         if f.is_file() and f.suffix.lower() in VIDEO_SUFFIXES), key=natural_key)
        if videos:
            return videos[0]
    return None


def discover(src: str | Path) -> tuple[list[DriveSource], list[str]]:
    """Every drive under `src`, and notes on folders that were passed over."""
    src = Path(src)
    if not src.is_dir():
        raise FileNotFoundError(f"{src}: not a folder")
    if (src / PROFILE_NAME).exists():
        participants = [src]
    else:
        participants = sorted((p for p in src.iterdir() if p.is_dir()), key=natural_key)
    drives, notes = [], []
    for participant in participants:
        if not (participant / PROFILE_NAME).exists():
            if participant.name != "truth" and first_video_without_profile(participant) is None:
                notes.append(f"{participant}: no {PROFILE_NAME} and no drive videos, "
                             f"not a participant folder")
            continue
        if not PARTICIPANT_RE.match(participant.name):
            notes.append(f"{participant}: participant folder name must be letters, digits, _ or -")
            continue
        drives.extend(_drives_of(participant))
    return drives, notes
