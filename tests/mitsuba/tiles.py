# Tile check of wavepath's render against Mitsuba's reference: per channel and per tile of an
# 8x8 grid, |mean difference| within max(4 sigma, 2 % of the reference's mean); sigma from
# wavepath's variance layer (its variance of the mean, averaged over the tile's pixels /
# pixel count) and the reference's own noise estimated from the same formula scaled by the
# spp ratio (the reference used its own spp).
# Needs numpy and Mitsuba 3 (`pip install mitsuba numpy`), whose Bitmap reads both EXRs.
import sys, numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
ours_path, ref_path, ours_spp, ref_spp = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
layers = dict(mi.Bitmap(ours_path).split())
root = layers['<root>']
names = [f.name for f in root.struct_()]
mean = np.array(root).astype(np.float64)[..., [names.index(c) for c in 'RGB']]
vl = layers['variance']
vnames = [f.name for f in vl.struct_()]
var = np.array(vl).astype(np.float64)[..., [vnames.index(c) if c in vnames else vnames.index('variance.' + c) for c in 'RGB']]
ref = np.array(mi.Bitmap(ref_path))[..., :3].astype(np.float64)
h, w, _ = mean.shape
bias = mean.mean(axis=(0, 1)) / ref.mean(axis=(0, 1)) - 1
print('image mean relative bias per channel: %s' % ', '.join('%+.3f%%' % (100 * b) for b in bias))
worst, failed = 0.0, 0
for ty in range(8):
    for tx in range(8):
        ys, xs = slice(ty * h // 8, (ty + 1) * h // 8), slice(tx * w // 8, (tx + 1) * w // 8)
        n = mean[ys, xs].shape[0] * mean[ys, xs].shape[1]
        for c in range(3):
            d = mean[ys, xs, c].mean() - ref[ys, xs, c].mean()
            v_ours = var[ys, xs, c].sum() / n**2
            v_ref = v_ours * ours_spp / ref_spp
            sigma = np.sqrt(v_ours + v_ref)
            allowed = max(4 * sigma, 0.02 * abs(ref[ys, xs, c].mean()))
            worst = max(worst, abs(d) / allowed if allowed > 0 else 0)
            failed += abs(d) > allowed
print('tiles x channels outside max(4 sigma, 2%%): %d of 192; worst |d|/allowed %.2f' % (failed, worst))
