#!/usr/bin/env bash
# The main job: build lobes and make the gallery (every preset) in out/gallery.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release --locked -p lobes-cli
"${CARGO_TARGET_DIR:-target}/release/lobes" gallery -o out/gallery "$@"
echo "gallery written to out/gallery (contact sheet: out/gallery/contact-sheet.png)"
