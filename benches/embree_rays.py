"""Trace the rays `wavepath rays --write-rays DIR` wrote, through Intel Embree 4 (PyPI
`embreex`), so both tracers see the very same triangles and rays.

usage: embree_rays.py DIR [--reps 5] [--threads 1 2] [--robust]
Prints one JSON line per (ray set, threads) in the format of `wavepath rays`.

Timing follows ../shared/peers/embree_rays.py: embreex's run() is a Cython loop of
rtcIntersect1 / rtcOccluded1 with the GIL released, so N Python threads trace N slices in
parallel; each timed sample repeats the batch until it lasts >= 0.5 s; best and median of
--reps samples. That loop costs a few ns per ray on top of Embree's traversal, so these
figures are a floor for Embree itself.
"""
import argparse, glob, json, os, threading, time
import numpy as np
import embreex
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

ap = argparse.ArgumentParser()
ap.add_argument("dir")
ap.add_argument("--reps", type=int, default=5)
ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
ap.add_argument("--robust", action="store_true")
a = ap.parse_args()

tris = np.fromfile(os.path.join(a.dir, "triangles.f32"), "<f4").reshape(-1, 3, 3)
V = np.ascontiguousarray(tris.reshape(-1, 3), np.float32)
F = np.arange(len(V), dtype=np.int32).reshape(-1, 3)
t0 = time.perf_counter()
scene = rtcs.EmbreeScene(robust=a.robust)
mesh = TriangleMesh(scene, V, F)
scene.run(V[:1] + 1e3, np.ones((1, 3), np.float32))  # commits the scene: the BVH build
build_s = time.perf_counter() - t0


def trace(org, d, tfar, query, threads, loops):
    chunks = np.array_split(np.arange(len(org)), threads)
    out = [None] * threads

    def work(k):
        s = slice(chunks[k][0], chunks[k][-1] + 1)
        for _ in range(loops):
            out[k] = scene.run(org[s], d[s], dists=tfar[s].copy(), query=query)

    pool = [threading.Thread(target=work, args=(k,)) for k in range(threads)]
    start = time.perf_counter()
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    return (time.perf_counter() - start) / loops, np.concatenate(out)


for path in sorted(glob.glob(os.path.join(a.dir, "*-*.f32"))):
    name, query = os.path.basename(path)[:-4].split("-")
    rays = np.fromfile(path, "<f4").reshape(-1, 7)
    org = np.ascontiguousarray(rays[:, 0:3])
    d = np.ascontiguousarray(rays[:, 3:6])
    tfar = np.ascontiguousarray(np.where(np.isinf(rays[:, 6]), np.float32(1e30), rays[:, 6]))
    for threads in a.threads:
        first, _ = trace(org, d, tfar, query, threads, 1)
        loops = max(1, int(np.ceil(0.5 / first)))
        samples = [trace(org, d, tfar, query, threads, loops) for _ in range(a.reps)]
        seconds = sorted(s for s, _ in samples)
        best, median = seconds[0], seconds[len(seconds) // 2]
        hit = float((samples[0][1] >= 0).mean())
        print(json.dumps({"tracer": "embree", "embreex": getattr(embreex, "__version__", "?"),
                          "triangles": len(F), "build_s": build_s, "rays": name, "query": query,
                          "threads": threads, "n": len(org), "best_s": best, "median_s": median,
                          "mrays_s": len(org) / best / 1e6, "median_mrays_s": len(org) / median / 1e6,
                          "hit_or_occluded_frac": hit, "robust": a.robust}), flush=True)
