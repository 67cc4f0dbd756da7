"""Render a wavepath scene (scene.toml, its OBJs and MTLs) with Mitsuba 3's path tracer.

A peer for the scenes ../shared/peers/ has no Mitsuba version of (the glossy Cornell box).
It translates the materials wavepath's OBJ loader understands (src/scene/obj.rs) into
their closest Mitsuba 3 BSDFs:

  Lambertian (Kd)              -> diffuse
  emitter (Ke > 0)             -> area emitter (one-sided, as wavepath's) over diffuse Kd
  perfect mirror (illum 3, 5)  -> conductor, material "none", specular_reflectance Ks
  smooth dielectric (illum 4, 6, 7; Ni) -> dielectric, int_ior Ni, ext_ior 1
  rough conductor (Ks, Pr)     -> twosided principled, metallic 1, base_color Ks,
                                  roughness Pr (GGX alpha = Pr^2 in both), specular 0.5

The rough conductor is the one inexact translation: both renderers use GGX with Schlick's
Fresnel from F0 = Ks and sample visible normals, but Mitsuba's masking-shadowing term is the
separable Smith G1(wi) G1(wo), wavepath's the height-correlated G2. Rough plastic (Kd with
Ks and Pr), textures, vertex normals and environment lights are refused rather than
approximated.

Each (OBJ, material) group becomes its own OBJ in a temporary directory, since Mitsuba's OBJ
loader makes one shape per file.

usage: mitsuba_scene.py SCENE.toml SPP OUT.exr [--variant llvm_ad_rgb] [--threads 2]
                        [--seed 0] [--passes 1] [--max-depth -1]
Prints one JSON line: renderer, spp, load_s, render_s (scene load excluded), mean."""
import argparse
import json
import os
import tempfile
import time
import tomllib


def parse_mtl(path):
    """Material name -> {key: [numbers]} for the statements wavepath reads."""
    materials, current = {}, None
    for line in open(path):
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "newmtl":
            current = materials.setdefault(parts[1], {})
        elif current is not None and parts[0] != "map_Kd":
            current[parts[0]] = [float(x) for x in parts[1:]]
        elif parts[0] == "map_Kd":
            raise SystemExit(f"{path}: textures are not translated (map_Kd)")
    return materials


def parse_obj(path):
    """(mtllib paths, {material: [triangle of 3 xyz]}) with polygons split into fans."""
    vertices, groups, libs, material = [], {}, [], None
    for line in open(path):
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "v":
            vertices.append(parts[1:4])
        elif parts[0] == "vn":
            raise SystemExit(f"{path}: vertex normals are not translated")
        elif parts[0] == "mtllib":
            libs.append(os.path.join(os.path.dirname(path), " ".join(parts[1:])))
        elif parts[0] == "usemtl":
            material = parts[1]
        elif parts[0] == "f":
            ids = [int(p.split("/")[0]) for p in parts[1:]]
            ids = [i - 1 if i > 0 else len(vertices) + i for i in ids]
            tris = groups.setdefault(material, [])
            for k in range(1, len(ids) - 1):
                tris.append([vertices[ids[0]], vertices[ids[k]], vertices[ids[k + 1]]])
    return libs, groups


def rgb(values):
    return {"type": "rgb", "value": (values * 3)[:3] if len(values) == 1 else values[:3]}


def bsdf_of(name, m):
    """The Mitsuba BSDF (and emitter, or None) closest to wavepath's reading of `m`."""
    kd, ks = m.get("Kd", [0.0]), m.get("Ks", [0.0])
    ke = m.get("Ke", [0.0])
    illum = int(m["illum"][0]) if "illum" in m else None
    emitter = None
    if max(ke) > 0:
        emitter = {"type": "area", "radiance": rgb(ke)}
    if illum in (3, 5):
        bsdf = {"type": "conductor", "material": "none",
                "specular_reflectance": rgb(ks if "Ks" in m else [1.0])}
    elif illum in (4, 6, 7):
        bsdf = {"type": "dielectric", "int_ior": m.get("Ni", [1.5])[0], "ext_ior": 1.0}
    elif max(ks) > 0 and ("Pr" in m or "Ns" in m):
        if max(kd) > 0:
            raise SystemExit(f"material {name}: rough plastic is not translated")
        if "Pr" not in m:
            raise SystemExit(f"material {name}: only Pr roughness is translated")
        bsdf = {"type": "twosided", "bsdf": {
            "type": "principled", "base_color": rgb(ks), "metallic": 1.0,
            "roughness": m["Pr"][0], "specular": 0.5, "spec_tint": 0.0}}
    else:
        bsdf = {"type": "diffuse", "reflectance": rgb(kd)}
    return bsdf, emitter


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("spp", type=int)
    ap.add_argument("out")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--max-depth", type=int, default=-1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--passes", type=int, default=1, help="split spp into passes (bounds llvm memory)")
    a = ap.parse_args()
    if a.spp % a.passes:
        raise SystemExit("spp must be a multiple of passes")

    import mitsuba as mi
    mi.set_variant(a.variant)
    mi.set_log_level(mi.LogLevel.Warn)
    import drjit as dr
    import numpy as np
    dr.set_thread_count(a.threads)

    scene_dir = os.path.dirname(os.path.abspath(a.scene))
    s = tomllib.load(open(a.scene, "rb"))
    for key in ("environment", "texture"):
        if key in s:
            raise SystemExit(f"{a.scene}: [{key}] is not translated")
    c, film = s["camera"], s["film"]
    sc = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": a.max_depth},
        "sensor": {
            "type": "perspective", "fov": c["vfov"], "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=c["origin"], target=c["target"], up=c["up"]),
            "film": {"type": "hdrfilm", "width": film["width"], "height": film["height"],
                     "rfilter": {"type": "box"}, "pixel_format": "rgb", "component_format": "float32"},
            "sampler": {"type": "independent", "sample_count": a.spp // a.passes, "seed": a.seed},
        },
    }
    tmp = tempfile.TemporaryDirectory()
    for mesh_no, mesh in enumerate(s["mesh"]):
        libs, groups = parse_obj(os.path.join(scene_dir, mesh["obj"]))
        materials = {}
        for lib in libs:
            materials.update(parse_mtl(lib))
        for name, tris in groups.items():
            if name not in materials:
                raise SystemExit(f"{mesh['obj']}: material {name} is not in its MTL files")
            path = os.path.join(tmp.name, f"{mesh_no}-{name}.obj")
            with open(path, "w") as f:
                for tri in tris:
                    for v in tri:
                        f.write(f"v {' '.join(v)}\n")
                for t in range(len(tris)):
                    f.write(f"f {3 * t + 1} {3 * t + 2} {3 * t + 3}\n")
            bsdf, emitter = bsdf_of(name, materials[name])
            shape = {"type": "obj", "filename": path, "face_normals": True, "bsdf": bsdf}
            if emitter:
                shape["emitter"] = emitter
            sc[f"mesh{mesh_no}-{name}"] = shape

    t0 = time.perf_counter()
    scene = mi.load_dict(sc)
    t1 = time.perf_counter()
    acc = None
    for p in range(a.passes):
        img = np.array(mi.render(scene, seed=a.seed * a.passes + p), dtype=np.float64)
        acc = img if acc is None else acc + img
    acc /= a.passes
    t2 = time.perf_counter()
    # Timing is done: on one pool thread (`--threads 1`) Mitsuba 3.9.1 never completes the
    # EXR write (nor exits), with or without `write_async`; a second thread lets it.
    dr.set_thread_count(max(a.threads, 2))
    mi.util.write_bitmap(a.out, mi.TensorXf(acc.astype("float32")))
    print(json.dumps({"renderer": f"mitsuba-{mi.__version__}-{a.variant}", "spp": a.spp,
                      "load_s": t1 - t0, "render_s": t2 - t1, "mean": acc.mean(axis=(0, 1)).tolist()}))


if __name__ == "__main__":
    main()
