#!/usr/bin/env bash
# Side-by-side run for BENCHMARKS.md: wavepath (mis and cosine with the independent and
# the Sobol sampler, lecture) and Mitsuba 3 (llvm with its independent and its low-discrepancy
# sampler, scalar, through ../shared/peers/mitsuba_render.py) render the reference Cornell
# box at the same spp, interleaved round by round, seeded by the round; every image is
# compared with the 16384-spp reference. Prints one line per run, the medians, and each
# wavepath configuration's paths/s and efficiency over Mitsuba llvm's in the same round
# (the targets in BENCHMARKS.md), round by round.
# usage: benches/peers.sh [rounds] [spp] [threads]
# On a noisy machine, fewer configurations per round keep each wavepath run closer in time
# to the Mitsuba run it is divided by: WAVEPATH_CONFIGS="mis:sobol" MITSUBA_CONFIGS="llvm_ad_rgb:independent".
# On an AVX-512 machine, MITSUBA_CONFIGS="llvm_ad_rgb:independent llvm_ad_rgb@avx2:independent"
# also runs Mitsuba as it would run on an AVX2-only CPU (benches/mitsuba_isa.py), and the
# ratios are printed over each llvm configuration.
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
# Mitsuba 3.9.1 on one thread (`dr.set_thread_count(1)`) prints its result and then never
# writes its EXR nor exits: the write waits on Dr.Jit's pool, whose one worker never takes
# it, with or without `write_async` (seen on 2026-12-19). The peer's script is not ours to
# change, so it runs under an interpreter that gives the pool a second thread once the
# script (and its timing) is done; benches/mitsuba_scene.py does the same itself.
mitsuba_render() {
  "$py" -c 'import runpy, sys; sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name="__main__"); import drjit; drjit.set_thread_count(2)' \
    "$peers/mitsuba_render.py" "$@"
}
# A configuration `llvm_ad_rgb@ISA:SAMPLER` (ISA avx2 or avx512x8) runs the llvm variant
# compiled for another instruction set than the host's (benches/mitsuba_isa.py).
mitsuba_render_isa() {
  local isa=$1; shift
  "$py" benches/mitsuba_isa.py "$isa" "$peers/mitsuba_render.py" "$@" 2>/dev/null
}
relmse() { "$wp" compare "$1" "$ref/reference.exr" --json | python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["all"]["relmse"], d["lit_non_emitter"]["relative_bias"][0], d["all"]["relative_bias"][0])'; }
# The first llvm run compiles and caches Mitsuba's kernels: do it before timing.
mitsuba_render "$ref" 16 "$tmp/warm.exr" --variant llvm_ad_rgb --threads "$threads" > /dev/null
for round in $(seq "$rounds"); do
  for config in ${WAVEPATH_CONFIGS:-mis:independent mis:sobol cosine:independent cosine:sobol lecture:independent}; do
    est=${config%:*}; sampler=${config#*:}
    s=$("$wp" render scenes/cornell-box/scene.toml --spp "$spp" --threads "$threads" --estimator "$est" --sampler "$sampler" --seed "$round" --out "$tmp/wp.exr" 2>/dev/null | tail -n 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["seconds"])')
    echo "wavepath-$est-$sampler $round $s $(relmse "$tmp/wp.exr")"
  done
  for config in ${MITSUBA_CONFIGS:-llvm_ad_rgb:independent llvm_ad_rgb:ldsampler scalar_rgb:independent}; do
    variant=${config%:*}; sampler=${config#*:}
    run=(mitsuba_render)
    if [[ $variant == *@* ]]; then run=(mitsuba_render_isa "${variant#*@}"); fi
    s=$("${run[@]}" "$ref" "$spp" "$tmp/mi.exr" --variant "${variant%@*}" --sampler "$sampler" --threads "$threads" --seed "$round" | python3 -c 'import json,sys; print(json.load(sys.stdin)["render_s"])')
    echo "mitsuba-$variant-$sampler $round $s $(relmse "$tmp/mi.exr")"
  done
done | tee "$tmp/runs.txt"
python3 - "$tmp/runs.txt" "$spp" "$pixels" <<'PY'
import sys, statistics, collections
runs = collections.defaultdict(list)
by_round = collections.defaultdict(dict)
for line in open(sys.argv[1]):
    name, rnd, s, rel, lit_bias, all_bias = line.split()
    runs[name].append((float(s), float(rel)))
    by_round[rnd][name] = (float(s), float(rel))
spp, pixels = int(sys.argv[2]), int(sys.argv[3])
print(f"\nmedians over rounds, {spp} spp, 256x256:")
print(f"{'renderer':<24}{'seconds':>9}{'Mpaths/s':>10}{'relMSE':>11}{'1/(relMSE*s)':>14}")
for name, v in runs.items():
    s = statistics.median(x[0] for x in v); r = statistics.median(x[1] for x in v)
    print(f"{name:<24}{s:>9.3f}{pixels*spp/s/1e6:>10.3f}{r:>11.3e}{1/(r*s):>14.1f}")
for peer in (n for n in runs if n.startswith("mitsuba-llvm_ad_rgb") and n.endswith("-independent")):
    print(f"\nover {peer} in the same round: paths/s ratio, efficiency ratio, relMSE ratio")
    for name in (n for n in runs if n.startswith("wavepath-")):
        pairs = [(r[peer], r[name]) for r in by_round.values() if peer in r and name in r]
        speed = [m[0] / w[0] for m, w in pairs]
        eff = [(m[0] * m[1]) / (w[0] * w[1]) for m, w in pairs]
        rel = [w[1] / m[1] for m, w in pairs]
        cells = " ".join(f"{a:.3f}/{b:.2f}" for a, b in zip(speed, eff))
        print(f"{name:<30} rounds {cells}  median {statistics.median(speed):.3f}/{statistics.median(eff):.2f}, relMSE {statistics.median(rel):.3f}")
PY
rm -rf "$tmp"
