#!/usr/bin/env bash
# Fuzzes every file reader (fuzz/fuzz_targets/) with cargo-fuzz and libFuzzer, each target for
# SECONDS (default 60), from seed corpora made here from the shipped files and small inputs that
# lobes itself writes. A crash, a panic, a hang over 10 s or an allocation over 2 GiB fails the
# run; libFuzzer saves the input under fuzz/artifacts/TARGET/.
#
#   scripts/fuzz.sh [SECONDS] [TARGET ...]
#
# FUZZ_JOBS=N runs N targets at a time. FUZZ_FLAGS adds cargo-fuzz build options: the test suite
# (scripts/test.sh) runs every target for a few seconds as a smoke test with "--dev --sanitizer
# none" (unoptimised and uninstrumented, a quicker build); long runs keep the default (optimised,
# with AddressSanitizer).
#
# Needs the nightly toolchain and cargo-fuzz (scripts/setup-fuzz.sh installs it). Corpora grow in
# target/fuzz-corpus/TARGET (kept between runs, not committed); the summary line of each target
# (executions, corpus size) is printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
scripts/setup-fuzz.sh
all=$(sed -n 's/^name = "\([a-z_]*\)"$/\1/p' fuzz/Cargo.toml | grep -v '^lobes-fuzz$')
targets=${*:-$all}
seeds=target/fuzz-seeds
corpus=target/fuzz-corpus
rm -rf "$seeds"
for t in $all; do mkdir -p "$seeds/$t" "$corpus/$t"; done

# Seeds: what lobes ships and small files made with lobes itself, by the CLI at LOBES_BIN (the
# test suite passes the one its `cargo test` built), else by a build of the test profile. (A
# `cargo build -p lobes-cli` after `cargo test --workspace` would not reuse that build: its
# dependencies' features are unified over fewer packages, so most of the workspace and wgpu
# would compile again.)
lobes=${LOBES_BIN:-}
if [ -z "$lobes" ]; then
  cargo build -q --profile test -p lobes-cli
  lobes=target/debug/lobes
fi
cat > "$seeds/tiny.toml" <<'TOML'
[film]
width = 4
height = 4
[render]
spp = 1
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 30
[[lights]]
type = "point"
position = [0, 0, 4]
intensity = 9
[[shapes]]
type = "sphere"
material = { model = "lambert", albedo = 0.5 }
TOML
"$lobes" render "$seeds/tiny.toml" -o "$seeds/image_exr/tiny.exr" -q
"$lobes" render "$seeds/tiny.toml" -o "$seeds/texture_png/tiny.png" -q
cp scenes/*.toml "$seeds/tiny.toml" "$seeds/scene_toml/"
# Small OBJ seeds (the shipped meshes are 64 to 244 KB, which makes every execution slow): a
# tetrahedron with texture coordinates and normals, and a quad with relative (negative) indices.
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n'\
'f 1/1/1 2/2/1 3/3/1\nf 1/1/1 2/2/1 4/3/1\nf 1/1 3/2 4/3\nf 2//1 3//1 4//1\n' > "$seeds/mesh_obj/tetra.obj"
printf 'o quad\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf -4 -3 -2 -1\n' > "$seeds/mesh_obj/quad.obj"
cp scenes/meshes/*.gltf "$seeds/mesh_gltf/"
cp scenes/textures/*.png "$seeds/texture_png/"
printf '#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 2\n\x80\x80\x80\x81\x40\x40\x40\x81' > "$seeds/image_hdr/tiny.hdr"
"$lobes" sample white_lambert --wo 0,0,1 -n 8 -o "$seeds/directions_npy/sample.npy" --seed 1
"$lobes" sample white_lambert --wo 0,0,1 -n 8 -o "$seeds/directions_csv/sample.csv" --seed 1
for m in lambert phong blinn_phong banks ward cook_torrance ashikhmin_shirley kajiya_kay fakefur; do
  echo "{\"model\": \"$m\"}" > "$seeds/material_json/$m.json"
  echo "model = \"$m\"" > "$seeds/material_toml/$m.toml"
done
echo '{"model": "lafortune", "diffuse": 0.1, "lobes": [{"cxy": -1, "cz": 1, "n": 20}, {"cx": -0.5, "cy": -0.8, "cz": 0.9, "n": [5, 6, 7]}]}' \
  > "$seeds/material_json/lafortune.json"
echo '{"model": "fakefur", "skin": {"model": "ward", "alpha_x": 0.1}}' > "$seeds/material_json/fur-ward.json"
printf 'model = "lafortune"\n[[lobes]]\ncxy = -1\ncz = 1\nn = 20\n' > "$seeds/material_toml/lafortune.toml"
cp crates/lobes/presets/presets.toml "$seeds/material_toml/"
# A 2 x 2 x 2 MERL table (three int32 extents, then three channels of doubles).
python3 -c "import struct,sys; sys.stdout.buffer.write(struct.pack('<3i', 2, 2, 2) + struct.pack('<24d', *[0.5] * 24))" \
  > "$seeds/measured_merl/tiny.binary"
# The shared RGL measurements, where this checkout has them (read there, never copied in).
if [ -d ../shared/data/measured ]; then
  smallest=$(ls -S ../shared/data/measured/*.bsdf | tail -1)
  cp "$smallest" "$seeds/measured_rgl/"
fi

# Build every target once, then run up to FUZZ_JOBS of them at a time (default 1; each is one
# libFuzzer process on one core).
read -r -a flags <<< "${FUZZ_FLAGS:-}"
if ! cargo +nightly fuzz build --fuzz-dir fuzz "${flags[@]}" > target/fuzz-build.log 2>&1; then
  tail -50 target/fuzz-build.log
  exit 1
fi
jobs=${FUZZ_JOBS:-1}
fuzz_one() {
  local t=$1
  if cargo +nightly fuzz run --fuzz-dir fuzz "${flags[@]}" "$t" "$corpus/$t" "$seeds/$t" -- \
      -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048 -print_final_stats=1 \
      > "target/fuzz-$t.log" 2>&1; then
    echo ok > "target/fuzz-$t.status"
  else
    echo failed > "target/fuzz-$t.status"
  fi
}
for t in $targets; do
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  echo "== $t: $seconds s"
  rm -f "target/fuzz-$t.status"
  fuzz_one "$t" &
done
wait

failed=()
for t in $targets; do
  if [ "$(cat "target/fuzz-$t.status" 2>/dev/null)" != ok ]; then
    failed+=("$t")
    tail -40 "target/fuzz-$t.log"
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "target/fuzz-$t.log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "target/fuzz-$t.log" | tail -1)
  echo "  $t: ${runs:-?} executions, corpus $(ls "$corpus/$t" | wc -l) files, peak RSS ${rss:-?} MB"
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzzing found failures in: ${failed[*]} (inputs under fuzz/artifacts/)" >&2
  exit 1
fi
