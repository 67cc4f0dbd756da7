#!/usr/bin/env python3
"""Two or more wavepath binaries' raw ray throughput, interleaved round by round, for
BENCHMARKS.md: `wavepath rays SCENE` with each binary in turn, every round; prints each
ray set's median M rays/s of the first binary and, for each other one, the median of the
per-round ratios to the first (and the ratios themselves).

usage: benches/rays_ab.py ROUNDS SCENE THREADS BINARY_A BINARY_B [BINARY_C ...]
"""
import collections
import json
import statistics
import subprocess
import sys


def main():
    if len(sys.argv) < 6:
        sys.exit(__doc__)
    rounds, scene, threads = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    binaries = sys.argv[4:]
    rates = collections.defaultdict(list)
    for _ in range(rounds):
        for which, binary in enumerate(binaries):
            out = subprocess.run(
                [binary, "rays", scene, "--rays", "1048576", "--reps", "3", "--threads", threads],
                capture_output=True, text=True, check=True,
            ).stdout
            for line in out.splitlines():
                if line.startswith("{"):
                    d = json.loads(line)
                    rates[(d["rays"], d["query"], which)].append(d["mrays_s"])
    for rays, query in sorted({(k[0], k[1]) for k in rates}):
        base = rates[(rays, query, 0)]
        row = [f"{rays:8s} {query:9s} {statistics.median(base):7.2f}"]
        for which in range(1, len(binaries)):
            ratios = [b / a for a, b in zip(base, rates[(rays, query, which)])]
            row.append(f"ratio {statistics.median(ratios):.3f} [{' '.join(f'{r:.2f}' for r in ratios)}]")
        print("  ".join(row))


if __name__ == "__main__":
    main()
