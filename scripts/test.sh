#!/usr/bin/env bash
# The whole test suite: formatting, every crate's unit, integration and doc tests, the Python
# package's tests (scripts/test-python.sh), then a smoke run of every fuzz target (a few seconds
# each, two at a time; scripts/fuzz.sh). The Python tests reuse `cargo test`'s build (only the
# extension module compiles for them), and they and the fuzz seeds use its CLI, target/debug/lobes.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo fmt --all -- --check
cargo test --workspace --locked
scripts/test-python.sh
LOBES_BIN=target/debug/lobes FUZZ_JOBS=2 FUZZ_FLAGS="--dev --sanitizer none" scripts/fuzz.sh 5
