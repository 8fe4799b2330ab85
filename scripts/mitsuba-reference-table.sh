#!/usr/bin/env bash
# Regenerate the Mitsuba 3 reference tables used by lobes' tests.
#
# What it does:
#   1. Makes N = 4096 random direction pairs (fixed seed) and saves them as
#      crates/lobes/tests/data/mitsuba_dirs.npy: an N x 6 float64 array,
#      columns wi.xyz (toward the light), wo.xyz (toward the viewer), in the local
#      shading frame (z = normal, x = tangent).
#   2. Runs the anchor script mitsuba_eval.py (Mitsuba 3 `roughconductor`, F = 1,
#      uncorrelated Smith G) on those directions for GGX and Beckmann, at
#      (alpha_u, alpha_v) = (0.05, 0.3) and (0.5, 0.2), and saves each result as
#      crates/lobes/tests/data/mitsuba_roughconductor_<dist>_<au>_<av>.npy:
#      an N x 3 float64 array of f * cos(theta_i) (RGB; all three equal since F = 1).
#
# Requirements: Mitsuba 3 installed as /work/shared/anchors/README.md describes
# (libllvm19, a venv with `pip install mitsuba numpy`).
#
# Environment:
#   MITSUBA_PYTHON      python with mitsuba + numpy (default /tmp/mitsuba-venv/bin/python)
#   LOBES_ANCHORS       folder holding mitsuba_eval.py (default ../shared/anchors beside the repo root)
#   DRJIT_LIBLLVM_PATH  LLVM used by Dr.Jit (default /usr/lib/x86_64-linux-gnu/libLLVM-19.so if it exists)
#
# Usage: scripts/mitsuba-reference-table.sh
set -euo pipefail

script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo_root="$(cd "$script_dir/.." && pwd)"

PY="${MITSUBA_PYTHON:-/tmp/mitsuba-venv/bin/python}"
ANCHORS="${LOBES_ANCHORS:-$repo_root/../shared/anchors}"
OUT_DIR="$repo_root/crates/lobes/tests/data"
N=4096
SEED=20240613

# Dr.Jit's LLVM backend misbehaves on LLVM 15; point it at LLVM 19 unless the caller chose one.
if [[ -z "${DRJIT_LIBLLVM_PATH:-}" && -e /usr/lib/x86_64-linux-gnu/libLLVM-19.so ]]; then
  export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so
fi

[[ -x "$PY" ]] || { echo "error: no python at $PY (set MITSUBA_PYTHON)" >&2; exit 1; }
[[ -f "$ANCHORS/mitsuba_eval.py" ]] || { echo "error: no mitsuba_eval.py in $ANCHORS (set LOBES_ANCHORS)" >&2; exit 1; }
mkdir -p "$OUT_DIR"

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# --- 1. direction pairs --------------------------------------------------------------
# Rows are in three blocks, in this order (not shuffled, so tests can pick a block):
#   [0, 3072)     75%  wi and wo both uniform (in solid angle) on the upper hemisphere
#   [3072, 3686)  15%  grazing: wi only, wo only, or both (in thirds) with z in [1e-3, 0.05]
#                      (the other direction uniform on the hemisphere)
#   [3686, 4096)  10%  near-specular: wo uniform with z in [0.05, 1], wi = mirror of wo
#                      (-wo.x, -wo.y, wo.z) plus a Gaussian perturbation whose sigma is
#                      log-uniform in [1e-4, 0.1], renormalized (z kept > 0), so the half
#                      vector sweeps through the peak of a sharp lobe
# Every direction is normalized in float64, then rounded to float32 and stored as float64:
# mitsuba_eval.py feeds Mitsuba float32, so both sides see bit-identical inputs
# (the stored vectors are unit length to ~1e-7).
"$PY" - "$tmp/dirs.npy" "$N" "$SEED" <<'EOF'
import sys
import numpy as np

out, n, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(seed)

def hemi(m, zlo=0.0, zhi=1.0):
    """Uniform in solid angle on the cap zlo <= z <= zhi (z uniform, azimuth uniform)."""
    z = rng.uniform(zlo, zhi, m)
    phi = rng.uniform(0.0, 2.0 * np.pi, m)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)

n_uni = int(round(0.75 * n))
n_graz = int(round(0.15 * n))
n_spec = n - n_uni - n_graz

# uniform block
uni = np.hstack([hemi(n_uni), hemi(n_uni)])

# grazing block: thirds = wi grazing / wo grazing / both grazing
k = n_graz // 3
g = np.hstack([hemi(n_graz), hemi(n_graz)])
g[:k, 0:3] = hemi(k, 1e-3, 0.05)
g[k:2 * k, 3:6] = hemi(k, 1e-3, 0.05)
g[2 * k:, 0:3] = hemi(n_graz - 2 * k, 1e-3, 0.05)
g[2 * k:, 3:6] = hemi(n_graz - 2 * k, 1e-3, 0.05)

# near-specular block
wo = hemi(n_spec, 0.05, 1.0)
mirror = wo * np.array([-1.0, -1.0, 1.0])
sigma = 10.0 ** rng.uniform(-4.0, -1.0, n_spec)
wi = mirror + rng.normal(size=(n_spec, 3)) * sigma[:, None]
wi[:, 2] = np.abs(wi[:, 2])          # stay on the upper hemisphere
wi /= np.linalg.norm(wi, axis=1, keepdims=True)
spec = np.hstack([wi, wo])

d = np.vstack([uni, g, spec])
d[:, 0:3] /= np.linalg.norm(d[:, 0:3], axis=1, keepdims=True)
d[:, 3:6] /= np.linalg.norm(d[:, 3:6], axis=1, keepdims=True)
d = d.astype(np.float32).astype(np.float64)    # exactly what Mitsuba will see
assert d.shape == (n, 6) and np.all(d[:, 2] > 0) and np.all(d[:, 5] > 0)
np.save(out, d)
EOF

# --- 2. Mitsuba reference values -----------------------------------------------------
# check_table FILE: make sure FILE is N x 3 float64 (transpose if it came out 3 x N) and finite.
check_table() {
  "$PY" - "$1" "$N" <<'EOF'
import sys
import numpy as np
path, n = sys.argv[1], int(sys.argv[2])
a = np.asarray(np.load(path), dtype=np.float64)
if a.shape == (3, n):
    a = a.T
assert a.shape == (n, 3), f"{path}: unexpected shape {a.shape}"
assert np.all(np.isfinite(a)), f"{path}: non-finite values"
np.save(path, np.ascontiguousarray(a))
print(f"{path.rsplit('/', 1)[-1]}: shape {a.shape}, max {a.max():.6g}, zeros {(a[:, 0] == 0).sum()}")
EOF
}

cp "$tmp/dirs.npy" "$OUT_DIR/mitsuba_dirs.npy"
for alphas in "0.05 0.3" "0.5 0.2"; do
  read -r au av <<<"$alphas"
  for dist in ggx beckmann; do
    f="$tmp/mitsuba_roughconductor_${dist}_${au}_${av}.npy"
    "$PY" "$ANCHORS/mitsuba_eval.py" --dirs "$tmp/dirs.npy" --out "$f" \
      --distribution "$dist" --alpha-u "$au" --alpha-v "$av"
    check_table "$f"
    cp "$f" "$OUT_DIR/"
  done
done
echo "wrote $N direction pairs and 4 tables to $OUT_DIR"
