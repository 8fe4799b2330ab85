#!/usr/bin/env bash
# The whole test suite: formatting, every crate's unit, integration and doc tests, then the
# Python package's tests (scripts/test-python.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo fmt --all -- --check
cargo test --workspace --locked
scripts/test-python.sh
