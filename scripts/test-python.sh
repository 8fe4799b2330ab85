#!/usr/bin/env bash
# The Python package's tests: builds the extension module (crates/lobes-py) with cargo, stages it
# with the package's Python files in target/python-pkg/lobes, and runs pytest there with the
# Python of target/venv (made by scripts/setup.sh).
#
# The build is the test suite's own (scripts/test.sh runs `cargo test --workspace` first): the
# whole workspace in the test profile with its tests, binaries and examples, the units `cargo test`
# builds, so that the dependencies' features are unified the same way and only PyO3 and the
# extension module compile here (about 40 s on two cores, against five and a half minutes for a
# wheel of its own). It also makes target/debug/lobes, the CLI the tests compare against bit for
# bit. PYO3_BUILD_EXTENSION_MODULE is what maturin sets: the module leaves libpython's symbols to
# the interpreter that loads it. A user's `pip install ./crates/lobes-py` builds the same code with
# maturin in the release profile.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="$PWD/target/venv"
export PATH="$VENV/bin:$PATH"
PYO3_BUILD_EXTENSION_MODULE=1 cargo build -q --profile test --workspace --locked --lib --bins --tests --examples
pkg=target/python-pkg
rm -rf "$pkg.tmp"
mkdir -p "$pkg.tmp"
cp -R crates/lobes-py/python/lobes "$pkg.tmp/lobes"
cp target/debug/lib_lobes.so "$pkg.tmp/lobes/_lobes.abi3.so"
rm -rf "$pkg"
mv "$pkg.tmp" "$pkg"
export PYTHONPATH="$PWD/$pkg${PYTHONPATH:+:$PYTHONPATH}"
export LOBES_BIN="${LOBES_BIN:-$PWD/target/debug/lobes}"
cd crates/lobes-py
exec python -m pytest -q -p no:cacheprovider tests "$@"
