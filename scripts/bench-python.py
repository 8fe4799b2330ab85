"""Python batch-evaluation throughput: lobes' Material.eval against `lobes bench` and Mitsuba 3.

Run with a Python that has lobes installed (a release build: `pip install ./crates/lobes-py`) and,
for the Mitsuba column, Mitsuba 3 as ../shared/anchors/README.md installs it, in the same
environment (DRJIT_LIBLLVM_PATH set). For each of ROUNDS rounds, alternating, it times on the same
2^22 random float32 pairs (uniform on the upper hemisphere, as the Mitsuba anchor draws them):

- lobes: `m.eval(wi, wo, cosine=True)` on ggx_anisotropic (Mitsuba's eval includes the cosine),
  the whole call: conversion, normalisation, evaluation and the result array; and the same with
  `out=` a preallocated array (a loop's steady state);
- `lobes bench ggx_anisotropic` (the CLI's batch evaluator alone, its median of --runs);
- Mitsuba: `bsdf.eval` of roughconductor with the same parameters (llvm_ad_rgb), as the anchor.

Prints each round and the medians with their ratios; --json prints them as JSON.

    python scripts/bench-python.py --lobes target/release/lobes [--rounds 5] [--n 4194304]
"""

import argparse
import json
import statistics
import subprocess
import time

import numpy as np

import lobes

p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--lobes", default="target/release/lobes", help="the release lobes binary for `lobes bench`")
p.add_argument("--rounds", type=int, default=5)
p.add_argument("--runs", type=int, default=5, help="timed calls per round (after one warm-up)")
p.add_argument("--n", type=int, default=1 << 22)
p.add_argument("--json", action="store_true")
a = p.parse_args()

rng = np.random.default_rng(0)


def hemisphere(n):
    v = rng.normal(size=(n, 3)).astype(np.float32)
    v[:, 2] = np.abs(v[:, 2])
    return v / np.linalg.norm(v, axis=1, keepdims=True)


wi, wo = hemisphere(a.n), hemisphere(a.n)
material = lobes.Material("ggx_anisotropic")


def median_rate(call):
    call()
    rates = []
    for _ in range(a.runs):
        t = time.perf_counter()
        call()
        rates.append(a.n / (time.perf_counter() - t) / 1e6)
    return statistics.median(rates)


try:
    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    p = material.params
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx", "alpha_u": p["alpha_x"], "alpha_v": p["alpha_y"]})
    ctx = mi.BSDFContext()

    def mitsuba_inputs(wi, wo):
        si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
        si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
        si.wi = mi.Vector3f(*[wo[:, k] for k in range(3)])  # Mitsuba's wi points to the viewer: our wo
        w = mi.Vector3f(*[wi[:, k] for k in range(3)])
        dr.eval(si.wi, w)
        dr.sync_thread()
        return si, w

    si, w = mitsuba_inputs(wi, wo)

    def mitsuba_eval():
        f = bsdf.eval(ctx, si, w)
        dr.eval(f)
        dr.sync_thread()

    # Both compute f cos(theta_i) for the same pairs: check that before timing.
    ours = material.eval(wi[:4096], wo[:4096], cosine=True)
    theirs = np.array(bsdf.eval(ctx, *mitsuba_inputs(wi[:4096], wo[:4096]))).T
    agree = float(np.max(np.abs(ours - theirs) / np.maximum(np.abs(theirs), 1e-3)))
except ImportError:
    mitsuba_eval, agree = None, None

buffer = np.empty((a.n, 3), np.float32)
rows = []
for r in range(a.rounds):
    py = median_rate(lambda: material.eval(wi, wo, cosine=True))
    py_out = median_rate(lambda: material.eval(wi, wo, cosine=True, out=buffer))
    out = subprocess.run(
        [a.lobes, "bench", "ggx_anisotropic", "--pairs", str(a.n), "--runs", str(a.runs), "--json"],
        capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)[0]["m_evals_per_s"]
    mi_rate = median_rate(mitsuba_eval) if mitsuba_eval else None
    rows.append({"python": py, "python_out": py_out, "cli": cli, "mitsuba": mi_rate})
    if not a.json:
        extra = f", mitsuba {mi_rate:.1f}" if mi_rate else ""
        print(f"round {r + 1}: lobes python {py:.1f} (out= {py_out:.1f}), lobes bench {cli:.1f}{extra} (M evals/s)")

med = {k: statistics.median(x[k] for x in rows) if rows[0][k] else None for k in rows[0]}
summary = {
    "pairs": a.n,
    "rounds": a.rounds,
    "median_m_evals_per_s": med,
    "python_over_cli": med["python"] / med["cli"],
    "python_out_over_cli": med["python_out"] / med["cli"],
    "python_over_mitsuba": med["python"] / med["mitsuba"] if med["mitsuba"] else None,
    "python_out_over_mitsuba": med["python_out"] / med["mitsuba"] if med["mitsuba"] else None,
    "max_relative_difference_vs_mitsuba": agree,
}
if a.json:
    print(json.dumps(summary, indent=2))
else:
    print(f"median M evals/s: lobes python {med['python']:.1f} (with out= {med['python_out']:.1f}), "
          f"lobes bench {med['cli']:.1f} (python / bench {summary['python_over_cli']:.2f}, "
          f"with out= {summary['python_out_over_cli']:.2f})", end="")
    if med["mitsuba"]:
        print(f", mitsuba {med['mitsuba']:.1f} (python / mitsuba {summary['python_over_mitsuba']:.2f}, "
              f"with out= {summary['python_out_over_mitsuba']:.2f}); "
              f"f cos agrees with Mitsuba to {agree:.1e} relative")
    else:
        print("; Mitsuba 3 is not installed in this Python")
