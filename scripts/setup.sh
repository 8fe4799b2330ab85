#!/usr/bin/env bash
# Installs what lobes needs to build and test on a fresh Debian/Ubuntu machine, then returns.
# Called by scripts/gallery.sh and scripts/test.sh; safe to run again (it only installs what is missing).
set -euo pipefail

# System packages (Debian names). The CPU core and CLI are pure Rust; a C toolchain links them.
# glslang-tools validates the GLSL shader library; mesa-vulkan-drivers is lavapipe, the software
# Vulkan device on which the GPU tests run where no GPU is present. chromium (headless, WebGL 2 on
# SwiftShader) runs the explorer page's tests (crates/lobes-explore/tests/browser.rs).
APT_PACKAGES=(build-essential pkg-config glslang-tools mesa-vulkan-drivers chromium)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
# Runs an installer with its output kept in a log: one line says what is being installed, and the
# whole log is printed only if the installer fails.
quietly() {
  local what=$1 log
  shift
  log=$(mktemp)
  echo "setup: installing $what" >&2
  if ! "$@" >"$log" 2>&1; then
    cat "$log" >&2
    rm -f "$log"
    echo "setup: installing $what failed (output above)" >&2
    exit 1
  fi
  rm -f "$log"
}
apt_install() {
  $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@"
}
if ((${#missing[@]})); then
  quietly "system packages (${missing[*]})" apt_install "${missing[@]}"
fi

# Rust: edition 2024 needs cargo 1.85 or newer.
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust 1.85+ (https://rustup.rs) and run again" >&2
  exit 1
fi
minor=$(cargo --version | sed -E 's/^cargo 1\.([0-9]+).*/\1/')
if [ "$minor" -lt 85 ]; then
  echo "setup: $(cargo --version) is too old; lobes needs Rust 1.85 or newer (rustup update)" >&2
  exit 1
fi
if ! cargo fmt --version >/dev/null 2>&1; then
  rustup component add rustfmt
fi

# Python: a virtual environment in target/venv with what the Python package builds and tests with
# (maturin builds crates/lobes-py; numpy, pytest, tqdm, Dask and matplotlib run its tests and the
# examples of docs/python.md). Installed once; later runs only check the imports.
PY_PACKAGES=(maturin numpy pytest tqdm "dask[distributed]" matplotlib)
VENV="$(cd "$(dirname "$0")/.." && pwd)/target/venv"
if ! "$VENV/bin/python" -c "import numpy, pytest, tqdm, dask.distributed, matplotlib" >/dev/null 2>&1 \
  || [ ! -x "$VENV/bin/maturin" ]; then
  if ! command -v python3 >/dev/null 2>&1; then
    echo "setup: python3 not found; install Python 3.9 or newer and run again" >&2
    exit 1
  fi
  if ! python3 -m venv "$VENV" >/dev/null 2>&1; then
    quietly "python3-venv" apt_install python3-venv
    python3 -m venv "$VENV"
  fi
  quietly "Python packages (${PY_PACKAGES[*]}) into target/venv" \
    "$VENV/bin/pip" install --disable-pip-version-check "${PY_PACKAGES[@]}"
fi
