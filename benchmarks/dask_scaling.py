"""`process --executor dask` on 1 worker against 2 workers, on the same cohort, in one run.

    python -m benchmarks.dask_scaling [--drives 4] [--seconds 12] [--size 960x540]

Simulates and ingests a small cohort once, then processes copies of the lake (stoplines,
motion, objects, headpose on whole drives) on a 1-worker and a 2-worker LocalCluster; prints
both wall times, the speed-up, and each worker's peak RSS.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

from drivelake.ingest.pipeline import ingest
from drivelake.processors.engine import run
from drivelake.sim.cli import parse_size
from drivelake.sim.cohort import simulate
from drivelake.warehouse import Lake


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(lake: Lake, workers: int) -> tuple[float, list[float]]:
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        t0 = time.perf_counter()
        failed = run(lake, full=True, executor="dask", scheduler=cluster.scheduler_address,
                     echo=lambda _l: None, progress=False)
        wall = time.perf_counter() - t0
        rss = list(client.run(_peak_rss_mb).values())
    if failed:
        raise SystemExit(f"{failed} processor runs failed")
    return wall, rss


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drives", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument("--size", default="960x540")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="drivelake_bench_dask_"))
    simulate(root / "src", participants=2, drives=max(1, args.drives // 2), seed=4,
             size=parse_size(args.size), duration_s=args.seconds, workers=2)
    base = Lake(root / "base")
    ingest(root / "src", base, progress=False, echo=lambda _l: None)
    results = {}
    for workers in (1, 2):
        shutil.copytree(base.root, root / f"lake{workers}")
        results[workers] = timed(Lake(root / f"lake{workers}"), workers)
    print(f"cohort: {args.drives} drives x {args.seconds:g} s at {args.size}, all processors")
    for workers, (wall, rss) in results.items():
        print(f"{workers} worker(s): {wall:6.1f} s; peak RSS per worker "
              + ", ".join(f"{r:.0f} MB" for r in rss))
    print(f"speed-up 2 vs 1 workers: {results[1][0] / results[2][0]:.2f}x")
    shutil.rmtree(root)


if __name__ == "__main__":
    main()
