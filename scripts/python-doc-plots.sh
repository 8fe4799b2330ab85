#!/usr/bin/env bash
# Makes the images of docs/python.md by running its examples in docs/img/python/ (with the Python
# of target/venv and the package that scripts/test-python.sh stages in target/python-pkg).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p docs/img/python
export LOBES_MEASURED="${LOBES_MEASURED:-$PWD/../shared/data/measured}"
export PYTHONPATH="$PWD/target/python-pkg"
exec target/venv/bin/python crates/lobes-py/tests/doc_examples.py "$PWD/docs/python.md" "$PWD/docs/img/python"
