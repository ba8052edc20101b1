"""What a processor is: a named, versioned per-frame analyser of one camera with parameters.

The engine decodes each window once and calls `frame()` of every processor of that camera
with the same gray frame; `finish()` turns what was gathered into the processor's tables.
Parameters have the paper's defaults and may be overridden by the vehicle profile's
`[processors.<name>]` table; the hash of the parameters in force is stored on every row. Each
processor states what of its camera's profile it reads (`profile_inputs`): the engine hashes
that into its stamp, so an edited ROI re-runs the processors that use it and no other.
"""

from __future__ import annotations

import datetime as dt
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pyarrow as pa

from drivelake.ingest.profile import CameraSpec
from drivelake.warehouse import params_hash


def utc(unix_s: float) -> dt.datetime | None:
    """Unix seconds -> aware UTC datetime; None for NaN (an unfitted frame)."""
    return None if math.isnan(unix_s) else dt.datetime.fromtimestamp(unix_s, dt.UTC)


@dataclass(frozen=True)
class DriveContext:
    """What a processor may know about the drive: keys, frame clock and odometer, profile."""

    participant_id: str
    drive_id: str
    camera: str
    fps: float
    width_px: int
    height_px: int
    frame_ts_s: np.ndarray  # Unix seconds per frame of this camera (NaN where unfitted)
    frame_dist_m: np.ndarray  # odometer per frame (NaN where unknown)
    frame_speed_mps: np.ndarray
    camera_spec: CameraSpec  # the profile's [scene] / [cabin] section

    @property
    def keys(self) -> dict[str, str]:
        return {"participant_id": self.participant_id, "drive_id": self.drive_id}


def profile_box(ctx: DriveContext, table_name: str) -> tuple[int, int, int, int]:
    """The profile's `[<camera>.<table_name>] box_px` in this video's pixels (ValueError if
    missing or outside the frame)."""
    return ctx.camera_spec.box(table_name, ctx.camera, ctx.width_px, ctx.height_px)


class Processor(ABC):
    """Subclasses set name, version, camera, tables and defaults, and implement the hooks."""

    name: ClassVar[str]
    version: ClassVar[int]
    camera: ClassVar[str]  # scene | cabin
    tables: ClassVar[tuple[str, ...]]
    defaults: ClassVar[dict[str, Any]]
    needs_colour: ClassVar[bool] = False  # the engine converts to BGR only when one asks

    def __init__(self, ctx: DriveContext, overrides: dict[str, Any] | None = None):
        self.ctx = ctx
        self.params = self.merged_params(overrides)
        self.step_frames = self._step_frames()

    def _step_frames(self) -> int:
        """Every how many frames the processor looks at one: `every_n_frames` (else 1), or more
        where the camera runs faster than the processor's `rate_hz` (0 or absent: no limit);
        a value that cannot be either is refused by name."""
        try:
            every_n = int(self.params.get("every_n_frames", 1))
            rate_hz = float(self.params.get("rate_hz", 0))
        except (TypeError, ValueError):
            every_n, rate_hz = 0, -1.0
        if every_n < 1 or not rate_hz >= 0:
            raise ValueError(f"[processors.{self.name}] every_n_frames must be a whole number >= 1 "
                             f"and rate_hz a number >= 0 (0 = no limit), got "
                             f"{self.params.get('every_n_frames')!r} and "
                             f"{self.params.get('rate_hz')!r}")
        by_rate = round(self.ctx.fps / rate_hz) if rate_hz > 0 else 1
        return max(every_n, by_rate)

    def wants_colour(self, index: int) -> bool:
        """Whether frame `index` needs its BGR image: the engine converts a frame to colour
        only when a processor will look at it (a 1080p conversion costs ~1 ms)."""
        return self.needs_colour and index % self.step_frames == 0

    @classmethod
    def merged_params(cls, overrides: dict[str, Any] | None) -> dict[str, Any]:
        """The defaults with a profile's `[processors.<name>]` overrides; unknown keys refused."""
        unknown = set(overrides or {}) - set(cls.defaults)
        if unknown:
            raise ValueError(f"[processors.{cls.name}] unknown parameter(s) {sorted(unknown)}; "
                             f"known: {sorted(cls.defaults)}")
        return {**cls.defaults, **(overrides or {})}

    @classmethod
    def params_hash_for(cls, overrides: dict[str, Any] | None) -> str:
        return params_hash({**cls.defaults, **(overrides or {}), "_version": cls.version})

    @classmethod
    def stamp_for(cls, camera_spec: CameraSpec, overrides: dict[str, Any] | None) -> str:
        """The hash of everything configurable this processor reads: its parameters and its
        camera's profile sections."""
        return params_hash({"params": cls.params_hash_for(overrides),
                            "profile": cls.profile_inputs(camera_spec)})

    @classmethod
    def profile_inputs(cls, camera_spec: CameraSpec) -> dict[str, Any]:
        """What of its camera's profile section the processor reads (none by default)."""
        return {}

    @property
    def provenance(self) -> dict[str, str]:
        return {"processor": f"{self.name}:{self.version}",
                "params_hash": self.params_hash_for(
                    {k: v for k, v in self.params.items() if self.defaults.get(k) != v})}

    @abstractmethod
    def frame(self, index: int, gray: np.ndarray, bgr: np.ndarray | None = None) -> None:
        """Look at one frame: full-size luma (read-only), and BGR if `needs_colour`."""

    @abstractmethod
    def finish(self, windows: list[tuple[int, int]]) -> dict[str, pa.Table]:
        """The processor's tables for everything seen in `windows` ([first, last] frames)."""

    def rows_table(self, table: str, rows: list[dict[str, Any]]) -> pa.Table:
        """Rows (without keys or provenance) as a table in `table`'s declared schema."""
        from drivelake.warehouse.schemas import spec

        full = [{**self.ctx.keys, **r, **self.provenance} for r in rows]
        schema = spec(table).schema
        return pa.Table.from_pylist(full, schema=schema) if full else schema.empty_table()

