#!/usr/bin/env bash
# The render races, `scripts/race-mitsuba.sh [sphere|path]`:
# - sphere (the default): scenes/bench-sphere.toml, exactly ../shared/anchors/mitsuba_render.py's
#   scene (direct lighting of an anisotropic sphere by the sky);
# - path: scenes/bench-path.toml, exactly ../shared/anchors/mitsuba_path.py's scene (a path-traced
#   torus knot over a floor, a quad light and the sky); the script also checks that the anchor's
#   knot OBJ is, byte for byte, the text lobes' committed mesh was made from.
# Each is rendered at 64 spp by lobes and, when Mitsuba 3 is installed, by Mitsuba's llvm_ad_rgb
# variant, alternating ROUNDS times on this machine. Prints each renderer's median time and samples per
# second and their ratio, the RMSE of each round's image against a high-spp lobes reference (and
# its mean over the rounds; each round renders another seed), the ratio at equal RMSE (the samples
# per second ratio times (RMSE mitsuba / RMSE lobes)^2: the RMSE falls as 1/sqrt(spp)), and the
# mean difference between the two renderers' images with its standard error (from the pixels'
# spread). SAMPLER=independent renders lobes' images with the sampler Mitsuba's anchors use (the
# default is the scene's, Owen-scrambled Sobol'); the reference is always lobes' Sobol' sampler.
# ENV_SAMPLING=luminance samples lobes' environment by luminance, as Mitsuba does, instead of the
# scene's default MIS-compensated density (a copy of the scene beside it, removed on exit); the
# reference always uses the compensated one.
# Mitsuba: as ../shared/anchors/README.md installs it ($MITSUBA_PYTHON, default /tmp/mitsuba-venv).
# Round r costs Mitsuba r + 1 renders (the anchor renders seeds 0 to r and times the last r), so
# the whole race grows with the square of ROUNDS: 10 rounds take about 2 minutes, 30 about 11.
# Outputs under out/race/ (the reference is kept and reused while the scene is unchanged).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${MITSUBA_PYTHON:-/tmp/mitsuba-venv/bin/python}
ANCHORS=${LOBES_ANCHORS:-../shared/anchors}
ROUNDS=${ROUNDS:-3}
REF_SPP=${REF_SPP:-2048}
RACE=${1:-sphere}
case "$RACE" in
  sphere) SCENE=scenes/bench-sphere.toml; ANCHOR=mitsuba_render.py; OUT=out/race
          ANCHOR_FILES=(--env "$OUT/mitsuba-env.exr"); SCENE_FILES=(scenes/env/bench-sky.exr) ;;
  path) SCENE=scenes/bench-path.toml; ANCHOR=mitsuba_path.py; OUT=out/race-path
        ANCHOR_FILES=(--env "$OUT/mitsuba-env.exr" --mesh "$OUT/mitsuba-knot.obj")
        SCENE_FILES=(scenes/env/bench-sky.exr scenes/meshes/bench-knot.glb) ;;
  *) echo "usage: scripts/race-mitsuba.sh [sphere|path]" >&2; exit 2 ;;
esac
export DRJIT_LIBLLVM_PATH=${DRJIT_LIBLLVM_PATH:-/usr/lib/x86_64-linux-gnu/libLLVM-19.so}
cargo build --release --locked -q -p lobes-cli
LOBES="${CARGO_TARGET_DIR:-target}/release/lobes"
mkdir -p "$OUT"

SAMPLER_ARGS=()
[ -n "${SAMPLER:-}" ] && SAMPLER_ARGS=(--sampler "$SAMPLER")
RACE_SCENE=$SCENE
if [ -n "${ENV_SAMPLING:-}" ]; then
  RACE_SCENE="$(dirname "$SCENE")/.race-env-sampling.toml"
  trap 'rm -f "$RACE_SCENE"' EXIT
  sed "/^\[environment\]/a sampling = \"$ENV_SAMPLING\"" "$SCENE" > "$RACE_SCENE"
fi
scene_hash=$( (cat "$SCENE" "${SCENE_FILES[@]}"; echo "sampler sobol, environment compensated") | sha256sum | cut -c1-16)
ref="$OUT/reference-$REF_SPP-$scene_hash.exr"
if [ ! -f "$ref" ]; then
  echo "reference: lobes at $REF_SPP spp (once per scene; kept as $ref)"
  "$LOBES" render "$SCENE" --spp "$REF_SPP" --seed 1000 --sampler sobol -o "$ref"
fi

have_mitsuba=0
if [ -x "$PY" ] && "$PY" -c 'import mitsuba' 2>/dev/null; then have_mitsuba=1; fi
[ "$have_mitsuba" = 1 ] || echo "Mitsuba 3 not found at $PY: timing lobes alone"

rmse() { "$LOBES" diff "$1" "$2" --json | python3 -c 'import json,sys; print("%.5f" % json.load(sys.stdin)["rmse"])'; }
lobes_times=() mitsuba_times=() lobes_rmse=() mitsuba_rmse=()
for r in $(seq "$ROUNDS"); do
  line=$("$LOBES" render "$RACE_SCENE" --spp 64 --seed "$r" "${SAMPLER_ARGS[@]}" -o "$OUT/lobes.exr" 2>&1 | tail -1)
  lobes_times+=("$(echo "$line" | sed -E 's/.* in ([0-9.]+) s.*/\1/')")
  lobes_rmse+=("$(rmse "$ref" "$OUT/lobes.exr")")
  msg="round $r: lobes ${lobes_times[-1]} s (RMSE ${lobes_rmse[-1]})"
  if [ "$have_mitsuba" = 1 ]; then
    # The anchor renders seeds 0 (a warm-up, untimed) to --runs and keeps the last image, so
    # round r's image is Mitsuba's seed r: each round's RMSE comes from a different image.
    m=$("$PY" "$ANCHORS/$ANCHOR" --spp 64 --runs "$r" --out "$OUT/mitsuba.exr" "${ANCHOR_FILES[@]}")
    mitsuba_times+=("$(echo "$m" | sed -E 's/.*: ([0-9.]+) s .*/\1/')")
    mitsuba_rmse+=("$(rmse "$ref" "$OUT/mitsuba.exr")")
    msg="$msg, mitsuba ${mitsuba_times[-1]} s (RMSE ${mitsuba_rmse[-1]})"
  fi
  echo "$msg"
done
"$LOBES" render "$RACE_SCENE" --spp 64 --seed 2000 "${SAMPLER_ARGS[@]}" -o "$OUT/lobes-b.exr" -q

samples=$((512 * 512 * 64))
python3 - "$samples" "${lobes_times[*]}" "${mitsuba_times[*]:-}" <<'PY'
import statistics, sys
n = int(sys.argv[1])
lt = statistics.median(float(x) for x in sys.argv[2].split())
print(f"lobes:   median {lt:.3f} s, {n / lt / 1e6:.2f} M samples/s")
if sys.argv[3].strip():
    mt = statistics.median(float(x) for x in sys.argv[3].split())
    print(f"mitsuba: median {mt:.3f} s, {n / mt / 1e6:.2f} M samples/s (llvm_ad_rgb)")
    print(f"ratio lobes / mitsuba samples per second: {mt / lt:.2f}")
PY
# The mean over the rounds and its standard error (each round's image has its own seed).
mean() {
  python3 -c 'import sys, statistics as s; x = [float(v) for v in sys.argv[1:]]
print("%.5f +- %.5f" % (s.mean(x), s.stdev(x) / len(x) ** 0.5 if len(x) > 1 else 0.0))' "$@"
}
echo "RMSE against the $REF_SPP-spp lobes reference, mean over the rounds' images +- its standard error:"
echo "  lobes (sampler: ${SAMPLER:-as in the scene}, environment: ${ENV_SAMPLING:-as in the scene}) $(mean "${lobes_rmse[@]}")$([ "$have_mitsuba" = 1 ] && echo ", mitsuba $(mean "${mitsuba_rmse[@]}")")"
if [ "$have_mitsuba" = 1 ]; then
  python3 - "${lobes_times[*]}" "${mitsuba_times[*]}" "${lobes_rmse[*]}" "${mitsuba_rmse[*]}" <<'PY'
import statistics as s, sys
lt, mt, le, me = ([float(x) for x in a.split()] for a in sys.argv[1:])
ratio, rmse = s.median(mt) / s.median(lt), s.mean(me) / s.mean(le)
print(f"ratio at equal RMSE: {ratio:.2f} x ({s.mean(me):.5f} / {s.mean(le):.5f})^2 = {ratio * rmse * rmse:.2f}")
PY
  if cmp -s <("$LOBES" diff scenes/env/bench-sky.exr "$OUT/mitsuba-env.exr" --json) \
            <(echo '{"mean": [0e0, 0e0, 0e0], "se": [0e0, 0e0, 0e0], "rmse": 0e0, "mean_abs": 0e0, "p999": 0e0}'); then
    echo "environment map: Mitsuba's is identical to scenes/env/bench-sky.exr"
  else
    echo "environment map: Mitsuba's DIFFERS from scenes/env/bench-sky.exr"
  fi
  if [ "$RACE" = path ]; then
    cargo run --release --locked -q -p lobes-render --example make-bench-knot -- "$OUT/lobes-knot.obj"
    if cmp -s "$OUT/lobes-knot.obj" "$OUT/mitsuba-knot.obj"; then
      echo "knot mesh: Mitsuba's OBJ is byte for byte the text scenes/meshes/bench-knot.glb was made from"
    else
      echo "knot mesh: Mitsuba's OBJ DIFFERS from lobes' knot text ($(cmp "$OUT/lobes-knot.obj" "$OUT/mitsuba-knot.obj" | head -1))"
    fi
  fi
  # The mean difference per channel with its standard error (from the pixels' spread: the two
  # renders are independent), and how many standard errors it is.
  mean_diff() {
    "$LOBES" diff "$1" "$2" --json | python3 -c 'import json, sys; d = json.load(sys.stdin)
print("  ".join("%+.2e +- %.2e (%+.1f se)" % (m, e, m / e if e > 0 else 0.0) for m, e in zip(d["mean"], d["se"])))'
  }
  echo "mean difference mitsuba - lobes (64 spp each), per channel, +- its standard error:"
  echo "  $(mean_diff "$OUT/lobes.exr" "$OUT/mitsuba.exr")"
  echo "the same for two lobes renders with different seeds (a check on the standard error):"
  echo "  $(mean_diff "$OUT/lobes.exr" "$OUT/lobes-b.exr")"
fi
