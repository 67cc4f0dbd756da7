#!/usr/bin/env bash
# Raw ray throughput of wavepath's intersect/occlude stages against Embree 4 (embreex) on
# the very same triangles and rays, interleaved round by round, for BENCHMARKS.md.
# Needs a Python with embreex and numpy: PYTHON=../.venv-mitsuba/bin/python (pip install embreex).
# usage: benches/rays.sh [rounds] [rays]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}; rays=${2:-1048576}; python=${PYTHON:-../.venv-mitsuba/bin/python}
cargo build --release --quiet
big=scenes/bigmesh/displaced-sphere.obj
[ -f "$big" ] || ./target/release/wavepath gen displaced-sphere --out "$big"
tmp=$(mktemp -d)
for round in $(seq "$rounds"); do
  for scene in cornell-box bigmesh; do
    write=(); [ "$round" = 1 ] && write=(--write-rays "$tmp/$scene")
    ./target/release/wavepath rays "scenes/$scene/scene.toml" --rays "$rays" --reps 3 "${write[@]}" 2>/dev/null |
      sed "s/^{/{\"scene\":\"$scene\",/"
    "$python" benches/embree_rays.py "$tmp/$scene" --reps 3 | sed "s/^{/{\"scene\":\"$scene\",/"
  done
done | tee "$tmp/runs.jsonl"
python3 - "$tmp/runs.jsonl" <<'PY'
import json, sys, statistics, collections
runs = collections.defaultdict(list)
frac = {}
for line in open(sys.argv[1]):
    d = json.loads(line)
    key = (d["scene"], d["rays"], d["query"], d["threads"])
    runs[key + (d["tracer"],)].append(d["mrays_s"])
    frac[key + (d["tracer"],)] = d["hit_or_occluded_frac"]
    if d["tracer"] == "wavepath":
        frac[(d["scene"], "build")] = d["build_s"]
print("\nmedian over rounds of the best-of-3 Mrays/s")
print(f"{'scene':<12}{'rays':<9}{'query':<10}{'thr':>4}{'wavepath':>10}{'embree':>9}{'ratio':>7}  hit fraction (wavepath / embree)")
for key in sorted({k[:4] for k in runs}):
    w = statistics.median(runs[key + ("wavepath",)]); e = statistics.median(runs[key + ("embree",)])
    print(f"{key[0]:<12}{key[1]:<9}{key[2]:<10}{key[3]:>4}{w:>10.2f}{e:>9.2f}{w / e:>7.2f}  {frac[key + ('wavepath',)]:.6f} / {frac[key + ('embree',)]:.6f}")
for scene in ("cornell-box", "bigmesh"):
    print(f"wavepath BVH build, {scene}: {frac[(scene, 'build')]:.3f} s")
PY
rm -rf "$tmp"
