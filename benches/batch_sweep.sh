#!/usr/bin/env bash
# Batch-size sweep for BENCHMARKS.md: the Cornell box at 256 spp with each --batch value,
# alternating sizes within each round so that machine noise spreads over all of them.
# usage: [SIZES="1024 4096 …"] benches/batch_sweep.sh [threads] [rounds] [spp]
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${1:-1}; rounds=${2:-3}; spp=${3:-256}
cargo build --release --quiet
sizes=(${SIZES:-64 256 1024 4096 16384 65536 1048576})
for round in $(seq "$rounds"); do
  for b in "${sizes[@]}"; do
    json=$(./target/release/wavepath render scenes/cornell-box/scene.toml --spp "$spp" --threads "$threads" \
      --batch "$b" --out /tmp/wavepath-sweep.exr 2>/dev/null | tail -n 1)
    echo "$round $b $json"
  done
done | python3 -c '
import json, sys, statistics, collections
runs = collections.defaultdict(list)
for line in sys.stdin:
    r, b, js = line.split(" ", 2)
    runs[int(b)].append(json.loads(js)["paths_per_second"] / 1e6)
print("batch_paths  median_Mpaths_s  runs")
for b in sorted(runs):
    print(f"{b:>11}  {statistics.median(runs[b]):>15.3f}  " + " ".join(f"{v:.3f}" for v in runs[b]))
'
