#!/usr/bin/env bash
# Side-by-side run for BENCHMARKS.md: wavepath (mis and cosine with the independent and
# the Sobol sampler, lecture) and Mitsuba 3 (llvm with its independent and its low-discrepancy
# sampler, scalar, through ../shared/peers/mitsuba_render.py) render the reference Cornell
# box at the same spp, interleaved round by round, seeded by the round; every image is
# compared with the 16384-spp reference. Prints one line per run and the medians.
# usage: benches/peers.sh [rounds] [spp] [threads]
# needs: a venv with mitsuba==3.9.1 at $MITSUBA_PYTHON (default ../.venv-mitsuba/bin/python),
#        libLLVM 19 (see ../shared/peers/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}; spp=${2:-256}; threads=${3:-2}
peers=../shared/peers; ref=../shared/reference/cornell-box
py=${MITSUBA_PYTHON:-../.venv-mitsuba/bin/python}
export DRJIT_LIBLLVM_PATH=${DRJIT_LIBLLVM_PATH:-$(ldconfig -p | sed -n 's/.*=> \(.*libLLVM.so.19[^ ]*\)$/\1/p' | head -n 1)}
cargo build --release --quiet
wp=./target/release/wavepath
tmp=$(mktemp -d)
pixels=$((256 * 256))
relmse() { "$wp" compare "$1" "$ref/reference.exr" --json | python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["all"]["relmse"], d["lit_non_emitter"]["relative_bias"][0], d["all"]["relative_bias"][0])'; }
# The first llvm run compiles and caches Mitsuba's kernels: do it before timing.
"$py" "$peers/mitsuba_render.py" "$ref" 16 "$tmp/warm.exr" --variant llvm_ad_rgb --threads "$threads" > /dev/null
for round in $(seq "$rounds"); do
  for config in mis:independent mis:sobol cosine:independent cosine:sobol lecture:independent; do
    est=${config%:*}; sampler=${config#*:}
    s=$("$wp" render scenes/cornell-box/scene.toml --spp "$spp" --threads "$threads" --estimator "$est" --sampler "$sampler" --seed "$round" --out "$tmp/wp.exr" 2>/dev/null | tail -n 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["seconds"])')
    echo "wavepath-$est-$sampler $round $s $(relmse "$tmp/wp.exr")"
  done
  for config in llvm_ad_rgb:independent llvm_ad_rgb:ldsampler scalar_rgb:independent; do
    variant=${config%:*}; sampler=${config#*:}
    s=$("$py" "$peers/mitsuba_render.py" "$ref" "$spp" "$tmp/mi.exr" --variant "$variant" --sampler "$sampler" --threads "$threads" --seed "$round" | python3 -c 'import json,sys; print(json.load(sys.stdin)["render_s"])')
    echo "mitsuba-$variant-$sampler $round $s $(relmse "$tmp/mi.exr")"
  done
done | tee "$tmp/runs.txt"
python3 - "$tmp/runs.txt" "$spp" "$pixels" <<'PY'
import sys, statistics, collections
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    name, _, s, rel, lit_bias, all_bias = line.split()
    runs[name].append((float(s), float(rel)))
spp, pixels = int(sys.argv[2]), int(sys.argv[3])
print(f"\nmedians over rounds, {spp} spp, 256x256:")
print(f"{'renderer':<24}{'seconds':>9}{'Mpaths/s':>10}{'relMSE':>11}{'1/(relMSE*s)':>14}")
for name, v in runs.items():
    s = statistics.median(x[0] for x in v); r = statistics.median(x[1] for x in v)
    print(f"{name:<24}{s:>9.3f}{pixels*spp/s/1e6:>10.3f}{r:>11.3e}{1/(r*s):>14.1f}")
PY
rm -rf "$tmp"
