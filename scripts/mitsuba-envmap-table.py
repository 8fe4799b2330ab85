#!/usr/bin/env python3
"""Regenerate the Mitsuba 3 `envmap` reference tables used by crates/lobes/tests/envmap.rs.

Run with the Python that has Mitsuba 3 and NumPy (see shared/anchors/README.md), from anywhere:

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so \
        /tmp/mitsuba-venv/bin/python scripts/mitsuba-envmap-table.py

Writes, under crates/lobes/tests/data/ (NumPy .npy, float64, little-endian, C order):

  mitsuba_env_map.npy    16 x 32 x 3: the test map (rows top to bottom, row 0 = +y), every value
                         exactly a float32; random texels over two decades, a one-texel "sun" of
                         (500, 400, 300), a black 2 x 2 block, a bright step, a strongly coloured
                         seam (column 0 red, the last column blue) and pole rows that vary along u.
  mitsuba_env_eval.npy   N x 9: per row a direction d (toward the environment, columns 0..3;
                         float32 values stored as float64, exactly what Mitsuba saw), Mitsuba's
                         emitter.eval for the map as loaded (columns 3..6), and for the map with
                         scale = 2.5 and to_world = rotate([0, 1, 0], 37.5 degrees) (columns 6..9).
                         Rows: 2000 uniform on the sphere, then the poles and directions within
                         1e-3 / 1e-2 rad of them, the u = 0 seam and directions just either side of
                         it, column-0 texel centres and row positions, and v = 1 - epsilon.
  mitsuba_env_bench_sky.json  the FNV-1a 64-bit checksum, size and extremes of the float32 texels
                         that `write_env()` of shared/anchors/mitsuba_render.py writes to its EXR
                         (the function is taken from that file and run as it is; the file is read
                         back with mi.Bitmap), for the test that lobes::envmap::bench_sky matches.

The variant is scalar_rgb (Mitsuba's plain C++ scalar path; no JIT). Deterministic: a rerun gives
identical files.

Environment: LOBES_ANCHORS, the folder holding mitsuba_render.py (default ../shared/anchors beside
the repository root).
"""
import ast
import json
import os
import sys
import tempfile

import numpy as np
import mitsuba as mi
import drjit as dr

mi.set_variant("scalar_rgb")

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(REPO, "crates", "lobes", "tests", "data")
ANCHORS = os.environ.get("LOBES_ANCHORS", os.path.join(REPO, "..", "shared", "anchors"))
W, H = 32, 16
SEED = 20240917
ROT_DEG, SCALE = 37.5, 2.5


def test_map(rng):
    img = np.exp(rng.uniform(np.log(0.01), np.log(1.0), (H, W, 3)))
    img[9:11, 8:10] = 0.0                      # black 2 x 2 block
    img[10:14, 24:28] = [20.0, 20.0, 20.0]     # a bright step
    img[5, 20] = [500.0, 400.0, 300.0]         # a one-texel sun
    img[1:H - 1, 0] = [50.0, 0.02, 0.02]       # the seam: first column red ...
    img[1:H - 1, W - 1] = [0.02, 0.02, 5.0]    # ... last column blue
    return img.astype(np.float32)


def from_uv(u, v):
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    t, p = np.pi * v, 2.0 * np.pi * u
    return np.stack([np.sin(t) * np.sin(p), np.cos(t), -np.sin(t) * np.cos(p)], -1)


def directions(rng):
    z = rng.uniform(-1.0, 1.0, 2000)
    phi = rng.uniform(0.0, 2.0 * np.pi, 2000)
    r = np.sqrt(1.0 - z * z)
    uniform = np.stack([r * np.cos(phi), z, r * np.sin(phi)], -1)
    special = [np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [-0.0, 1.0, -0.0], [0.0, -1.0, -0.0]])]
    for theta in (1e-3, 1e-2):                  # near both poles, eight azimuths each
        us = (np.arange(8) + 0.3) / 8
        special += [from_uv(us, theta / np.pi), from_uv(us, 1.0 - theta / np.pi)]
    vs = np.array([0.03, 0.2, 0.37, 0.5, 0.64, 0.81, 0.97])
    for du in (0.0, 1e-6, -1e-6, 1e-4, -1e-4, 0.5 / W, 0.5 / W + 1e-5, 0.5 / W - 1e-5, 1.0 / W):
        special.append(from_uv(np.full(vs.shape, du), vs))   # the seam and either side
    rows = np.arange(H) / (H - 1)                # Mitsuba's row positions, at two azimuths
    special += [from_uv(np.full(H, 0.3), rows), from_uv(np.full(H, 0.7 + 0.5 / W), rows)]
    special.append(from_uv([0.1, 0.6], [1.0 - 1e-7, 1.0 - 1e-5]))
    d = np.vstack([uniform] + special)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d.astype(np.float32)


def evaluate(emitter, d):
    out = np.empty((len(d), 3))
    for i, v in enumerate(d):
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.wi = mi.Vector3f(-v[0], -v[1], -v[2])   # eval looks along -wi
        out[i] = np.array(emitter.eval(si), dtype=np.float64)
    return out


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def bench_sky_summary():
    """Runs write_env() exactly as mitsuba_render.py defines it and summarises the file it writes."""
    src_path = os.path.join(ANCHORS, "mitsuba_render.py")
    tree = ast.parse(open(src_path).read(), src_path)
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "write_env")
    scope = {"np": np, "mi": mi}
    exec(compile(ast.Module(body=[fn], type_ignores=[]), src_path, "exec"), scope)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "lobes-bench-env.exr")
        scope["write_env"](path)
        bmp = mi.Bitmap(path)
        assert bmp.component_format() == mi.Struct.Type.Float32, bmp.component_format()
        img = np.array(bmp, dtype=np.float32)
    h, w, c = img.shape
    assert c == 3, img.shape
    return {
        "source": "write_env() of shared/anchors/mitsuba_render.py, written by mi.Bitmap and read back",
        "width": w,
        "height": h,
        "fnv1a64_f32_le_rgb_row_major": f"{fnv1a64(img.astype('<f4').tobytes()):016x}",
        "max": float(img.max()),
        "min": float(img.min()),
        "texels_in_sun": int((img[..., 0] > 100.0).sum()),
    }


def main():
    rng = np.random.default_rng(SEED)
    img = test_map(rng)
    d = directions(rng)
    plain = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(img)})
    turned = mi.load_dict({
        "type": "envmap", "bitmap": mi.Bitmap(img), "scale": SCALE,
        "to_world": mi.ScalarTransform4f().rotate([0, 1, 0], ROT_DEG),
    })
    table = np.hstack([d.astype(np.float64), evaluate(plain, d), evaluate(turned, d)])
    assert np.all(np.isfinite(table)), "non-finite values"
    np.save(os.path.join(OUT, "mitsuba_env_map.npy"), img.astype(np.float64))
    np.save(os.path.join(OUT, "mitsuba_env_eval.npy"), table)
    summary = bench_sky_summary()
    with open(os.path.join(OUT, "mitsuba_env_bench_sky.json"), "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    print(f"mitsuba {mi.__version__}: map {img.shape}, {len(d)} directions, bench sky {summary}")


if __name__ == "__main__":
    sys.exit(main())
