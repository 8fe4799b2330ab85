#!/usr/bin/env bash
# Makes the images of docs/python.md by running its examples in docs/img/python/ (with the Python
# package installed in target/venv by scripts/test-python.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p docs/img/python
export LOBES_MEASURED="${LOBES_MEASURED:-$PWD/../shared/data/measured}"
exec target/venv/bin/python crates/lobes-py/tests/doc_examples.py "$PWD/docs/python.md" "$PWD/docs/img/python"
