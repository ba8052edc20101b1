"""Run every benchmark in turn: `python -m benchmarks`."""

from benchmarks import (
    headpose_accuracy,
    headpose_throughput,
    ingest_throughput,
    objects_cost,
    pipeline_throughput,
    process_throughput,
    sim_render,
    views_latency,
)

if __name__ == "__main__":
    sim_render.main()
    ingest_throughput.main()
    process_throughput.main()
    objects_cost.main()
    views_latency.main()
    headpose_throughput.main()
    headpose_accuracy.main()
    pipeline_throughput.main()
