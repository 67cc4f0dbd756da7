#!/usr/bin/env bash
# Error per second of every estimator on one scene, interleaved round by round, for
# BENCHMARKS.md: each render is compared with REFERENCE.exr (relMSE, as in `wavepath
# compare`), and efficiency = 1 / (relMSE · seconds).
# usage: benches/estimators.sh SCENE.toml REFERENCE.exr [rounds] [spp] [estimators...]
set -euo pipefail
cd "$(dirname "$0")/.."
scene=$1; ref=$2; rounds=${3:-3}; spp=${4:-256}; shift $(( $# < 4 ? $# : 4 ))
estimators=("$@"); [ ${#estimators[@]} -gt 0 ] || estimators=(lecture cosine mis bsdf)
cargo build --release --quiet
tmp=$(mktemp -d)
for round in $(seq "$rounds"); do
  for e in "${estimators[@]}"; do
    ./target/release/wavepath render "$scene" --spp "$spp" --estimator "$e" --seed "$round" \
      --out "$tmp/$e.exr" --reference "$ref" 2>/dev/null | tail -n 1 |
      python3 -c 'import json,sys; d=json.load(sys.stdin); print(sys.argv[1], d["seconds"], d["relmse"], d["paths_per_second"], d["rays_per_second"])' "$e"
  done
done | tee "$tmp/runs.txt"
python3 - "$tmp/runs.txt" "$spp" <<'PY'
import sys, statistics, collections
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    e, s, rel, pps, rps = line.split()
    runs[e].append((float(s), float(rel), float(pps), float(rps)))
print(f"\nmedians, {sys.argv[2]} spp:")
print(f"{'estimator':<10}{'seconds':>9}{'Mpaths/s':>10}{'Mrays/s':>9}{'relMSE':>11}{'1/(relMSE*s)':>14}")
for e, v in runs.items():
    med = lambda k: statistics.median(x[k] for x in v)
    print(f"{e:<10}{med(0):>9.2f}{med(2)/1e6:>10.3f}{med(3)/1e6:>9.2f}{med(1):>11.3e}{1/(med(1)*med(0)):>14.1f}")
PY
rm -rf "$tmp"
