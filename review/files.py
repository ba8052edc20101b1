"""The review app's files: written whole or not at all, and versioned against concurrent edits.

Every file the pages save (a marks file, a truth file) is written to a temporary file beside it
and moved into place, so a crash or a full disk never leaves half a file. Its revision is the
sha256 of its bytes: a page sends the revision it loaded, and a save over a file that changed
since (someone else saved, or it was edited by hand) is refused instead of overwriting it.
"""

from __future__ import annotations

import hashlib
import os
import threading
from pathlib import Path
from typing import Final

NO_FILE: Final = "none"
LOCK: Final = threading.Lock()  # one save at a time within the app


class StaleRevision(RuntimeError):
    """The file changed since the page loaded it; the message names the file."""


def revision(path: Path) -> str:
    """sha256 of the file's bytes, or `none` where it does not exist yet."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except FileNotFoundError:
        return NO_FILE


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def save_if_unchanged(path: Path, data: bytes, base_revision: str) -> str:
    """Write `data` if the file is still at `base_revision`; returns the new revision."""
    with LOCK:
        now = revision(path)
        if now != base_revision:
            raise StaleRevision(f"{path} changed since this page loaded it (someone else saved, "
                                f"or it was edited): reload the page; nothing was overwritten")
        write_atomic(path, data)
        return hashlib.sha256(data).hexdigest()
