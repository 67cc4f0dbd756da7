#!/usr/bin/env bash
# A/B of two wavepath binaries on one scene, for a noisy machine: the two run interleaved,
# round by round, and what is reported is the median over rounds of each round's ratio
# (B's speed over A's), for the whole render and for each stage's time per item (from
# --stats), so that a minute when the machine is busy slows both sides of a ratio alike.
# Resolution: the same binary on both sides (an A/A run, BENCHMARKS.md "How to read this file") gave
# paths/s 1.009 (0.995-1.014) over 7 rounds, so ratios within about ±1 % are noise. On a
# machine busy in bursts (rounds 0.75-1.31 apart on one Zen 1 machine), run 15 rounds or more
# and read the "best" column beside the median.
# Build each side into its own target directory, e.g.
#   git stash; CARGO_TARGET_DIR=/tmp/a cargo build --release; git stash pop
#   cargo build --release
#   benches/ab.sh 7 scenes/cornell-box/scene.toml 64 /tmp/a/release/wavepath target/release/wavepath --threads 1
# usage: benches/ab.sh rounds scene spp binA binB [render options...]
set -euo pipefail
if [ $# -lt 5 ]; then
  sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
rounds=$1; scene=$2; spp=$3; a=$4; b=$5; shift 5
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for round in $(seq "$rounds"); do
  # Alternate which side goes first, so that neither always gets the warmer minute.
  order=(A B); [ $((round % 2)) = 0 ] && order=(B A)
  for side in "${order[@]}"; do
    bin=$a; [ "$side" = B ] && bin=$b
    "$bin" render "$scene" --spp "$spp" --out "$tmp/out.exr" --stats "$tmp/stats.json" "$@" > /dev/null 2>&1
    python3 - "$tmp/stats.json" "$side" "$round" >> "$tmp/runs.txt" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
per_item = {s["name"]: s["seconds"] / s["items_in"] for s in d["stages"] if s["items_in"] > 0}
print(json.dumps({"side": sys.argv[2], "round": int(sys.argv[3]),
                  "paths_per_second": d["paths"] / d["seconds"], "per_item": per_item}))
PY
  done
done
python3 - "$tmp/runs.txt" <<'PY'
import json, sys, statistics, collections
runs = collections.defaultdict(dict)
for line in open(sys.argv[1]):
    r = json.loads(line)
    runs[r["round"]][r["side"]] = r
pairs = [v for v in runs.values() if "A" in v and "B" in v]
def report(name, a_of, b_of, higher_is_faster):
    speedup = (lambda a, b: b / a) if higher_is_faster else (lambda a, b: a / b)
    best = max if higher_is_faster else min
    ratios = [speedup(a_of(p), b_of(p)) for p in pairs]
    best_ratio = speedup(best(a_of(p) for p in pairs), best(b_of(p) for p in pairs))
    print(f"{name:<14}{statistics.median(a_of(p) for p in pairs):>14.4g}"
          f"{statistics.median(b_of(p) for p in pairs):>14.4g}{statistics.median(ratios):>10.3f}"
          f"{best_ratio:>8.3f}"
          f"   {min(ratios):.3f}-{max(ratios):.3f}, B faster in {sum(x > 1 for x in ratios)} of {len(ratios)}")
print(f"{len(pairs)} rounds; ratio = B's speed over A's (> 1: B faster), median over rounds;")
print("best = B's best round over A's best round (contention only slows a run down, so on a")
print("machine busy in bursts each side's best round is its speed when left alone)")
print(f"{'':<14}{'A':>14}{'B':>14}{'ratio':>10}{'best':>8}   range")
report("paths/s", lambda p: p["A"]["paths_per_second"], lambda p: p["B"]["paths_per_second"], True)
stages = [s for s in pairs[0]["A"]["per_item"] if all(s in p[x]["per_item"] for p in pairs for x in "AB")]
for s in stages:
    report(f"{s} s/item", lambda p, s=s: p["A"]["per_item"][s], lambda p, s=s: p["B"]["per_item"][s], False)
PY
