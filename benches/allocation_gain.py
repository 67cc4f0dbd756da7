"""What spreading the samples over the pixels could buy: the largest relMSE gain any per-pixel
sample allocation can give an image at the same total number of samples.

relMSE is the mean over pixels of r_i / n_i, where r_i = sigma_i^2 / (ref_i^2 + 0.01) is a
pixel's relative variance per sample (averaged over its channels) and n_i its samples.
Spending the same total N = sum n_i as n_i proportional to sqrt(r_i) (Lagrange) lowers it
from mean(r) / n to mean(sqrt(r))^2 / n, so the gain is

    gain = mean(r) / mean(sqrt(r))^2  (>= 1, equal only where every pixel is alike).

This is a bound: it assumes every sample costs the same (a path's cost varies with the
pixel), that r is known exactly (an adaptive renderer must estimate it from a pilot, whose
samples it must then weight without bias), and it ignores the pilot's cost.

r_i comes either from one render's `variance` layer (the variance of the mean times its
count; exact in expectation for the independent sampler only: Sobol samples are not
independent, so their sample variance overstates the error), or from several renders of one
scene with different seeds: their mean squared error against the reference, times spp. With
few renders the per-pixel estimate is noisy, and the noise raises the gain (Jensen's
inequality lowers mean(sqrt(r))); compare both on the independent sampler to see how much.

usage: allocation_gain.py REFERENCE.exr RENDER.exr [RENDER.exr ...]
    One RENDER: its variance layer. Several: their squared error against REFERENCE.
Prints one JSON line: renders, source, relmse, gain, and the share of the relMSE in the top
1 % and 10 % of pixels.

Needs numpy and Mitsuba 3's Python package (for reading EXR), as benches/peers.sh does:
run it with that Python (MITSUBA_PYTHON there)."""
import json
import sys

import mitsuba as mi
import numpy as np

EPSILON = 0.01  # as wavepath compare's relMSE (src/compare.rs)


def layers(path):
    """The EXR's layers by name, each as a dict of channel name -> 2D array."""
    out = {}
    for name, bitmap in mi.Bitmap(path).split():
        fields = bitmap.struct_()
        data = np.array(bitmap)
        if data.ndim == 2:
            data = data[:, :, None]
        out[name] = {fields[i].name: data[:, :, i] for i in range(len(fields))}
    return out


def rgb(layer):
    return np.stack([layer["R"], layer["G"], layer["B"]], axis=2).astype(np.float64)


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    mi.set_variant("scalar_rgb")
    reference = rgb(layers(argv[1])["<root>"])
    denominator = reference**2 + EPSILON
    renders = [layers(p) for p in argv[2:]]
    for path, render in zip(argv[2:], renders):
        if rgb(render["<root>"]).shape != reference.shape:
            sys.exit(f"{path}: resolution differs from the reference's")
    counts = np.stack([r["<root>"]["count"] for r in renders]).astype(np.float64)
    if len(renders) == 1:
        source = "variance layer"
        per_sample = rgb(renders[0]["variance"]) * counts[0][:, :, None]
    else:
        source = "squared error over seeds"
        errors = [(rgb(r["<root>"]) - reference) ** 2 for r in renders]
        per_sample = np.mean(errors, axis=0) * counts.mean(axis=0)[:, :, None]
    r = (per_sample / denominator).mean(axis=2).ravel()
    ranked = np.sort(r)[::-1]
    top = lambda share: ranked[: max(1, int(share * ranked.size))].sum() / ranked.sum()
    print(json.dumps({
        "renders": len(renders),
        "source": source,
        "relmse": float((r / counts.mean(axis=0).ravel()).mean()),
        "gain": float(r.mean() / np.sqrt(r).mean() ** 2),
        "top_1_percent_share": float(top(0.01)),
        "top_10_percent_share": float(top(0.10)),
    }))


if __name__ == "__main__":
    main(sys.argv)
