"""`drivelake sim`: argument handling around sim.cohort.simulate."""

from __future__ import annotations

import argparse
import sys

from tqdm import tqdm

from drivelake.sim.cohort import GROUP_HABITS, simulate


def parse_size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    size = (int(width), int(height))
    if size[0] < 160 or size[1] < 90 or size[0] % 2 or size[1] % 2:
        raise ValueError(f"--size {text}: need even WxH of at least 160x90")
    return size


def run_sim(args: argparse.Namespace) -> int:
    try:
        size = parse_size(args.size)
        segment_s = getattr(args, "segment", None)
        if segment_s is not None and not segment_s > 0:
            raise ValueError(f"--segment {segment_s}: need a positive number of seconds")
        unknown = {g for g in getattr(args, "groups", "").split(",") if g} - set(GROUP_HABITS)
        if unknown:
            raise ValueError(f"--groups: unknown {', '.join(sorted(unknown))}; known: "
                             f"{', '.join(GROUP_HABITS)}")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    total = args.participants * args.drives
    with tqdm(total=total, desc="sim", unit="drive") as bar:
        simulate(args.out, args.participants, args.drives, args.seed, size, args.fps,
                 args.duration, segment_s=segment_s, preset=args.preset,
                 on_drive=lambda _d: bar.update(), workers=args.workers,
                 groups=tuple(g for g in getattr(args, "groups", "").split(",") if g),
                 days_between_drives=getattr(args, "days_between", 3.0))
    print(f"wrote {total} drive(s) to {args.out} (truth in {args.out}/truth, marks in "
          f"{args.out}/marks.csv)")
    return 0
