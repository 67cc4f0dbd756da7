#!/usr/bin/env bash
# Equal-time comparison with Mitsuba 3 on the glossy Cornell box (GGX tall box, glass
# sphere), for BENCHMARKS.md and VALIDATION.md.
#
# There is no independent reference for this scene, so each renderer is measured against
# its own high-spp render (the two scenes differ in one term, see benches/mitsuba_scene.py),
# and the two references are compared with each other, which checks the translation and
# both renderers' glass and GGX. Per round, seeded by the round:
#   Mitsuba llvm at SPP (time T), wavepath `mis` at SPP (for its efficiency), and wavepath
#   `mis` at the spp that takes it T (the equal-time run), each image's relMSE against
#   its own renderer's reference.
# usage: benches/glossy_peers.sh [rounds] [spp] [reference spp] [threads]
# needs: the venv of benches/peers.sh ($MITSUBA_PYTHON, libLLVM 19). References are kept in
#        target/glossy-peers/ and reused when present.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}; spp=${2:-256}; ref_spp=${3:-8192}; threads=${4:-2}
scene=scenes/cornell-box-glossy/scene.toml
py=${MITSUBA_PYTHON:-../.venv-mitsuba/bin/python}
export DRJIT_LIBLLVM_PATH=${DRJIT_LIBLLVM_PATH:-$(ldconfig -p | sed -n 's/.*=> \(.*libLLVM.so.19[^ ]*\)$/\1/p' | head -n 1)}
cargo build --release --quiet
wp=./target/release/wavepath
keep=target/glossy-peers; mkdir -p "$keep"
tmp=$(mktemp -d)
mitsuba() { "$py" benches/mitsuba_scene.py "$scene" "$@" --threads "$threads"; }
wavepath_s() { "$wp" render "$scene" --threads "$threads" --estimator mis "$@" 2>/dev/null | tail -n 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["seconds"])'; }
relmse() { "$wp" compare "$1" "$2" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["all"]["relmse"])'; }

mi_ref=$keep/mitsuba-llvm-$ref_spp.exr; wp_ref=$keep/wavepath-mis-$ref_spp.exr
[ -f "$mi_ref" ] || mitsuba "$ref_spp" "$mi_ref" --seed 1000 --passes $((ref_spp / 256)) > "$keep/mitsuba-ref.json"
[ -f "$wp_ref" ] || wavepath_s --spp "$ref_spp" --seed 1000 --out "$wp_ref" > "$keep/wavepath-ref.seconds"
echo "references: $mi_ref ($(cat "$keep/mitsuba-ref.json" 2>/dev/null | python3 -c 'import json,sys; print(round(json.load(sys.stdin)["render_s"], 1), "s")' 2>/dev/null || echo "time not kept")), $wp_ref ($(cat "$keep/wavepath-ref.seconds" 2>/dev/null || echo "?") s)"
echo "wavepath reference against Mitsuba's (relative bias per region):"
"$wp" compare "$wp_ref" "$mi_ref" --json | python3 -c '
import json, sys
d = json.load(sys.stdin)
for region, v in d.items():
    if isinstance(v, dict) and "relative_bias" in v:
        rel, bias = v["relmse"], " / ".join(f"{100 * b:+.3f} %" for b in v["relative_bias"])
        print(f"  {region:<18} relMSE {rel:.3e}  relative bias {bias}")
'
# The first llvm run compiles and caches Mitsuba's kernels: do it before timing.
mitsuba 16 "$tmp/warm.exr" > /dev/null
for round in $(seq "$rounds"); do
  t_mi=$(mitsuba "$spp" "$tmp/mi.exr" --seed "$round" | python3 -c 'import json,sys; print(json.load(sys.stdin)["render_s"])')
  echo "mitsuba-llvm $round $spp $t_mi $(relmse "$tmp/mi.exr" "$mi_ref")"
  t_wp=$(wavepath_s --spp "$spp" --seed "$round" --out "$tmp/wp.exr")
  echo "wavepath-mis $round $spp $t_wp $(relmse "$tmp/wp.exr" "$wp_ref")"
  equal_spp=$(python3 -c "print(max(1, round($spp * $t_mi / $t_wp)))")
  t_eq=$(wavepath_s --spp "$equal_spp" --seed "$((round + 100))" --out "$tmp/wp-eq.exr")
  echo "wavepath-mis-equal-time $round $equal_spp $t_eq $(relmse "$tmp/wp-eq.exr" "$wp_ref")"
done | tee "$tmp/runs.txt"
python3 - "$tmp/runs.txt" <<'PY'
import sys, statistics, collections
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    name, _, spp, s, rel = line.split()
    runs[name].append((int(spp), float(s), float(rel)))
print("\nmedians over rounds, 256x256, each against its own renderer's reference:")
print(f"{'run':<26}{'spp':>6}{'seconds':>9}{'relMSE':>11}{'1/(relMSE*s)':>14}")
for name, v in runs.items():
    spp = statistics.median(x[0] for x in v); s = statistics.median(x[1] for x in v)
    r = statistics.median(x[2] for x in v); e = statistics.median(1 / (x[2] * x[1]) for x in v)
    print(f"{name:<26}{spp:>6.0f}{s:>9.3f}{r:>11.3e}{e:>14.2f}")
ratio = [w[2] / m[2] for w, m in zip(runs["wavepath-mis-equal-time"], runs["mitsuba-llvm"])]
print("equal-time relMSE, wavepath / Mitsuba, per round:", " ".join(f"{x:.3f}" for x in ratio),
      f"(median {statistics.median(ratio):.3f})")
PY
rm -rf "$tmp"
