#!/usr/bin/env bash
# The main job: build lobes and make the gallery in out/gallery: every preset rendered on a sphere
# (and each anisotropic one on a brushed disc), plotted, a contact sheet and index.md. Arguments are
# passed on to `lobes gallery` (e.g. --spp 64 --size 512). Builds into $CARGO_TARGET_DIR if set.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release --locked -p lobes-cli
"${CARGO_TARGET_DIR:-target}/release/lobes" gallery -o out/gallery "$@"
echo "gallery written to out/gallery (contact sheet: out/gallery/contact-sheet.png, index: out/gallery/index.md)"
