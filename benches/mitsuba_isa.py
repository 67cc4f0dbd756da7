"""Run a Mitsuba 3 render script with Dr.Jit's LLVM backend compiling for another instruction
set than the host's, to see what Mitsuba's llvm variant owes to AVX-512 (BENCHMARKS.md,
"Mitsuba's llvm variant and AVX-512"). On an AVX-512 CPU Dr.Jit compiles its kernels 16 lanes wide with every
AVX-512 feature; on an AVX2-only CPU, 8 lanes wide without them. This runs the second on
the first, on the same cores:

  host      Dr.Jit's own choice, unchanged (what `benches/peers.sh` measures by default)
  avx2      the host CPU with every AVX-512 feature turned off, 8 lanes: Mitsuba as it runs
            on an AVX2-only CPU of the same core
  avx512x8  the host's features, AVX-512 included, but 8 lanes: width alone taken away

It calls Dr.Jit's `jit_llvm_set_target` (exported by libdrjit-core, not by the Python
module) after the variant is set and before the script compiles anything, and prints the
target it set on stderr. Embree, which Mitsuba's CPU variants may trace with, picks its own
ISA and is not changed.

usage: mitsuba_isa.py {host,avx2,avx512x8} SCRIPT [ARGS...]   (e.g. ../shared/peers/mitsuba_render.py)
needs: a Python with mitsuba (3.9.1 measured) and DRJIT_LIBLLVM_PATH set, as peers.sh does."""
import ctypes
import os
import runpy
import sys

import drjit as dr
import mitsuba as mi


def main():
    if len(sys.argv) < 3 or sys.argv[1] not in ("host", "avx2", "avx512x8"):
        sys.exit(__doc__)
    isa, script, args = sys.argv[1], sys.argv[2], sys.argv[3:]
    mi.set_variant("llvm_ad_rgb")
    core = ctypes.CDLL(os.path.join(os.path.dirname(dr.__file__), "libdrjit-core.so"))
    # C++ symbols (drjit-core's jit.h): const char *jit_llvm_target_cpu(),
    # jit_llvm_target_features(), uint32_t jit_llvm_vector_width(), and
    # void jit_llvm_set_target(const char *cpu, const char *features, uint32_t width).
    target_cpu = core._Z19jit_llvm_target_cpuv
    target_features = core._Z24jit_llvm_target_featuresv
    vector_width = core._Z21jit_llvm_vector_widthv
    set_target = core._Z19jit_llvm_set_targetPKcS0_j
    target_cpu.restype = target_features.restype = ctypes.c_char_p
    vector_width.restype = ctypes.c_uint32
    set_target.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_uint32]
    cpu, features = target_cpu(), target_features().decode()
    if isa != "host":
        if isa == "avx2":
            features = ",".join(without_avx512(f) for f in features.split(","))
        set_target(cpu, features.encode(), 8)
    print(
        f"mitsuba_isa: {isa}: cpu {cpu.decode()}, {vector_width()} lanes, "
        f"AVX-512F {'on' if '+avx512f' in target_features().decode() else 'off'}",
        file=sys.stderr,
    )
    sys.argv = [script, *args]
    runpy.run_path(script, run_name="__main__")
    # Mitsuba 3.9.1 on one thread never finishes writing its EXR (benches/peers.sh says
    # why); a second pool thread, once the script is done, lets it.
    dr.set_thread_count(2)


def without_avx512(feature):
    """`+avx512…` and `+evex512` turned off; any other LLVM target feature kept."""
    name = feature[1:]
    if feature.startswith("+") and (name.startswith("avx512") or name == "evex512"):
        return "-" + name
    return feature


if __name__ == "__main__":
    main()
