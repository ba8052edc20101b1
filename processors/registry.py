"""The processors `drivelake process` knows, by name."""

from __future__ import annotations

from processors.base import Processor
from processors.headpose import Headpose
from processors.motion import Motion
from processors.objects import Objects
from processors.stoplines import StopLines

PROCESSORS: dict[str, type[Processor]] = {p.name: p for p in (StopLines, Motion, Objects,
                                                                   Headpose)}
