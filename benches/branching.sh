#!/usr/bin/env bash
# What the lecture's "distributed ray tracing" costs: the branching estimator's time and
# rays per camera sample as N (children per vertex) and D (vertices) grow, against
# `lecture` capped at the same depth (the same expectation: tests/baselines.rs), interleaved
# round by round on the Cornell box, medians. For BENCHMARKS.md and docs/estimators.md.
# usage: benches/branching.sh [rounds] [spp] [width]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}; spp=${2:-16}; width=${3:-128}
cargo build --release --quiet
tmp=$(mktemp -d)
# label:flags
variants=(
  "lecture:4:--estimator lecture --max-depth 4"
  "branching1:4:--estimator branching --branching 1 --max-depth 4"
  "branching2:4:--estimator branching --branching 2 --max-depth 4"
  "branching3:4:--estimator branching --branching 3 --max-depth 4"
  "branching4:4:--estimator branching --branching 4 --max-depth 4"
  "branching2:2:--estimator branching --branching 2 --max-depth 2"
  "branching2:6:--estimator branching --branching 2 --max-depth 6"
  "branching2:8:--estimator branching --branching 2 --max-depth 8"
)
for round in $(seq "$rounds"); do
  for v in "${variants[@]}"; do
    label=${v%:*}; flags=${v##*:}
    # shellcheck disable=SC2086
    ./target/release/wavepath render scenes/cornell-box/scene.toml --spp "$spp" \
      --width "$width" --height "$width" $flags --out "$tmp/out.exr" 2>/dev/null | tail -n 1 |
      python3 -c 'import json,sys; d=json.load(sys.stdin); print(sys.argv[1], d["seconds"], d["rays"], d["paths"], d["peak_queue_paths"])' "$label"
  done
done | tee "$tmp/runs.txt"
python3 - "$tmp/runs.txt" <<'PY'
import sys, statistics, collections
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    label, seconds, rays, paths, peak = line.split()
    runs[label].append((float(seconds), int(rays), int(paths), int(peak)))
base = statistics.median(s for s, *_ in runs["lecture:4"])
print("| estimator | seconds (median) | × lecture:4 | rays per camera sample | peak paths in a worker's queue |")
print("|---|---:|---:|---:|---:|")
for label, r in runs.items():
    s = statistics.median(x[0] for x in r)
    print(f"| `{label}` | {s:.3f} | {s / base:.2f} | {r[0][1] / r[0][2]:.1f} | {r[0][3]} |")
PY
