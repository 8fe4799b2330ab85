#!/usr/bin/env bash
# Makes docs/models/img/<model>.png: the `lobes plot` figure of one representative preset per
# model at theta_i = 45 degrees, for the model pages in docs/models/.
#
# Usage: scripts/model-plots.sh            (builds the release binary first)
#        LOBES=path/to/lobes scripts/model-plots.sh
# Options through the environment: SIZE (default 1600x1200), THETA_I (45), PHI_I (30: off the
# tangent, so that anisotropic lobes show their orientation).
set -euo pipefail
cd "$(dirname "$0")/.."

if [[ -z "${LOBES:-}" ]]; then
    cargo build --release --quiet -p lobes-cli
    LOBES=target/release/lobes
    [[ -n "${CARGO_TARGET_DIR:-}" ]] && LOBES="$CARGO_TARGET_DIR/release/lobes"
fi
SIZE=${SIZE:-1600x1200}
THETA_I=${THETA_I:-45}
PHI_I=${PHI_I:-30}
OUT=docs/models/img
mkdir -p "$OUT"

# model:preset, in the order `lobes list` prints the models.
PLOTS=(
    lambert:white_lambert
    phong:phong_plastic
    blinn_phong:blinn_plastic
    lafortune:matte_finished_steel
    banks:banks_brushed
    ward:brushed_aluminium
    cook_torrance:ggx_anisotropic
    ashikhmin_shirley:satin
    kajiya_kay:silk_fibres
    fakefur:brown_fur
)

for entry in "${PLOTS[@]}"; do
    model=${entry%%:*}
    preset=${entry#*:}
    "$LOBES" plot "$preset" --theta-i "$THETA_I" --phi-i "$PHI_I" --size "$SIZE" -o "$OUT/$model.png"
    bytes=$(wc -c <"$OUT/$model.png")
    echo "$OUT/$model.png  ($preset, $((bytes / 1024)) KiB)"
    if ((bytes > 300 * 1024)); then
        echo "warning: $OUT/$model.png is over 300 KiB; try a smaller SIZE" >&2
    fi
done
