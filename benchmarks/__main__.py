"""Run every benchmark in turn: `python -m benchmarks`."""

from benchmarks import ingest_throughput, objects_cost, process_throughput, views_latency

if __name__ == "__main__":
    ingest_throughput.main()
    process_throughput.main()
    objects_cost.main()
    views_latency.main()
