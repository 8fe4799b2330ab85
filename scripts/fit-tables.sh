#!/usr/bin/env bash
# Fits every model to each RGL material in ../shared/data/measured (or the folder given) and writes
# what docs/fitting.md shows: out/fit-tables/<material>.md (the --all-models ranking) and, for the
# best model of each, its report with the images copied to docs/img/fitting/<material>/.
# Usage: scripts/fit-tables.sh [DATA_DIR]   (builds the release binary first, unless LOBES names one)
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:-../shared/data/measured}
if [ -z "${LOBES:-}" ]; then
  cargo build --release -q -p lobes-cli
fi
lobes=${LOBES:-${CARGO_TARGET_DIR:-target}/release/lobes}
out=out/fit-tables
mkdir -p "$out"
for f in "$data"/*.bsdf; do
  name=$(basename "$f" .bsdf)
  echo "== $name" >&2
  "$lobes" fit "$f" --all-models -q -o "$out/$name" > "$out/$name.md"
  best=$(grep -m1 '^| 1 |' "$out/$name.md" | cut -d'|' -f3 | xargs)
  model=${best%% *}
  fixes=()
  rest=${best#"$model"}
  case "$model" in
    ward) fixes=(--fix "variant=${rest# }") ;;
    cook_torrance) fixes=(--fix "distribution=${rest# }") ;;
  esac
  "$lobes" fit "$f" --model "$model" "${fixes[@]}" -q -o "$out/$name-best.toml" --report "$out/$name-report" > /dev/null
  mkdir -p "docs/img/fitting/$name"
  cp "$out/$name-report/polar.png" "$out/$name-report/albedo.png" "$out/$name-report/spheres.png" "docs/img/fitting/$name/"
done
