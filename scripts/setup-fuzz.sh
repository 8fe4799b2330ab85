#!/usr/bin/env bash
# What scripts/fuzz.sh needs beyond scripts/setup.sh: the nightly toolchain (libFuzzer's
# sanitizer flags are nightly-only) and cargo-fuzz.
set -euo pipefail
if ! rustup toolchain list | grep -q '^nightly'; then
  echo "setup-fuzz: installing the nightly toolchain"
  rustup toolchain install nightly --profile minimal > /dev/null
fi
if ! command -v cargo-fuzz > /dev/null; then
  echo "setup-fuzz: installing cargo-fuzz"
  cargo install cargo-fuzz --locked --quiet
fi
