#!/usr/bin/env python3
"""Summarise bench_ring JSON output: medians, spread and ShmRing/boost ratios.

  bench_ring --benchmark_enable_random_interleaving=true \
             --benchmark_out=ring.json --benchmark_out_format=json
  python3 bench/ring/summarize.py ring.json

Throughput rows give items/s (median, min..max over the repetitions); round-trip rows give the
real time per round trip. The ratio column is ShmRing / boost for throughput and boost / ShmRing
for round trips, so > 1 always means ShmRing is better. cpu = the lower of the two threads' median
CPU shares: well below 1 means other processes took the CPUs during the run.
"""
import json
import sys
from collections import defaultdict


def main(path):
    with open(path) as f:
        data = json.load(f)
    rows = defaultdict(dict)
    for b in data["benchmarks"]:
        if b.get("run_type") != "aggregate":
            continue
        # e.g. "Throughput/batch/8B/ShmRing/min_time:0.500/repeats:5/real_time_median"
        name = b["run_name"].split("/min_time")[0].split("/repeats")[0].split("/real_time")[0]
        rows[name][b["aggregate_name"]] = b
    print(f"{'benchmark':36} {'median':>12} {'min':>10} {'max':>10} {'cv':>7} {'cpu':>5}")
    results = {}
    for name in sorted(rows):
        agg = rows[name]
        med, lo, hi = agg.get("median"), agg.get("min"), agg.get("max")
        if med is None:
            continue
        cpu = min(med.get("producer_cpu", 0.0), med.get("consumer_cpu", 0.0))
        cv = agg.get("cv", {})
        if "Throughput" in name.split("/")[0]:
            value = med["items_per_second"]
            text = (f"{value / 1e6:9.1f} M/s {lo['items_per_second'] / 1e6:8.1f}  "
                    f"{hi['items_per_second'] / 1e6:8.1f}  "
                    f"{100 * cv.get('items_per_second', 0.0):5.1f}%")
        else:
            value = med["real_time"]
            text = (f"{value:9.0f} ns  {lo['real_time']:8.0f}  {hi['real_time']:8.0f}  "
                    f"{100 * cv.get('real_time', 0.0):5.1f}%")
        results[name] = value
        print(f"{name:36} {text} {cpu:5.2f}")
    print()
    for name, value in sorted(results.items()):
        if not name.endswith("/ShmRing"):
            continue
        other = name[: -len("ShmRing")] + "boost_spsc"
        if other in results:
            if "Throughput" in name.split("/")[0]:
                ratio = value / results[other]
            else:
                ratio = results[other] / value
            print(f"{name[: -len('/ShmRing')]:30} ShmRing vs boost: {ratio:5.2f}x")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "ring.json")
