#!/usr/bin/env bash
# The Python package's tests: builds crates/lobes-py into target/venv (made by scripts/setup.sh)
# with pip, as a user installs it, then runs pytest. Needs target/debug/lobes (the CLI, which the
# tests compare against bit for bit): scripts/test.sh builds it first.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="$PWD/target/venv"
export PATH="$VENV/bin:$PATH"
# The optimised profile without whole-program LTO (Cargo.toml, profile.python-test); a user's
# `pip install ./crates/lobes-py` gets the release profile.
MATURIN_PEP517_ARGS="--profile python-test" \
  pip install -q --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./crates/lobes-py
export LOBES_BIN="${LOBES_BIN:-$PWD/target/debug/lobes}"
cd crates/lobes-py
exec python -m pytest -q -p no:cacheprovider tests "$@"
