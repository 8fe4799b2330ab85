#!/usr/bin/env bash
# The whole test suite: formatting, then every crate's unit, integration and doc tests.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo fmt --all -- --check
cargo test --workspace --locked
