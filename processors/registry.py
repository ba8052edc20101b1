"""The processors `drivelake process` knows, by name."""

from __future__ import annotations

from drivelake.processors.base import Processor
from drivelake.processors.headpose import Headpose
from drivelake.processors.motion import Motion
from drivelake.processors.objects import Objects
from drivelake.processors.stoplines import StopLines

PROCESSORS: dict[str, type[Processor]] = {p.name: p for p in (StopLines, Motion, Objects,
                                                                   Headpose)}
