#!/usr/bin/env bash
# Wavefront against the per-path loop (megakernel), each with the kernels specialised to
# the scene and with the general ones (--no-specialize), interleaved round by round on
# the same machine, for BENCHMARKS.md. All four variants produce the same image bits
# (tests/pipelines.rs), so only their speed differs.
# usage: benches/pipelines.sh [rounds] [spp] [scene.toml...]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}; spp=${2:-64}; shift $(( $# < 2 ? $# : 2 ))
scenes=("$@"); [ ${#scenes[@]} -gt 0 ] || scenes=(scenes/cornell-box/scene.toml scenes/cornell-box-glossy/scene.toml)
cargo build --release --quiet
tmp=$(mktemp -d)
variants=("wavefront:" "wavefront:--no-specialize" "megakernel:" "megakernel:--no-specialize")
for round in $(seq "$rounds"); do
  for scene in "${scenes[@]}"; do
    for v in "${variants[@]}"; do
      pipeline=${v%%:*}; flag=${v#*:}
      # shellcheck disable=SC2086
      ./target/release/wavepath render "$scene" --spp "$spp" --pipeline "$pipeline" $flag \
        --out "$tmp/out.exr" 2>/dev/null | tail -n 1 |
        python3 -c 'import json,sys; d=json.load(sys.stdin); print(sys.argv[1], sys.argv[2], d["paths_per_second"])' \
          "$(basename "$(dirname "$scene")")" "$pipeline${flag:+/general}"
    done
  done
done | tee "$tmp/runs.txt"
python3 - "$tmp/runs.txt" "$spp" <<'PY'
import sys, statistics, collections
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    scene, variant, pps = line.split()
    runs[(scene, variant)].append(float(pps))
print(f"\nmedian Mpaths/s, {sys.argv[2]} spp:")
scenes = sorted({s for s, _ in runs})
for scene in scenes:
    med = {v: statistics.median(p) / 1e6 for (s, v), p in runs.items() if s == scene}
    w, m = med["wavefront"], med["megakernel"]
    print(f"{scene}: " + ", ".join(f"{v} {x:.3f}" for v, x in med.items())
          + f" | wavefront/megakernel {w / m:.2f}, specialised/general {w / med['wavefront/general']:.2f}")
PY
rm -rf "$tmp"
