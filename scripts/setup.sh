#!/usr/bin/env bash
# Installs what lobes needs to build and test on a fresh Debian/Ubuntu machine, then returns.
# Called by scripts/gallery.sh and scripts/test.sh; safe to run again (it only installs what is missing).
set -euo pipefail

# System packages (Debian names). The CPU core and CLI are pure Rust; a C toolchain links them.
# glslang-tools validates the GLSL shader library; mesa-vulkan-drivers is lavapipe, the software
# Vulkan device on which the GPU tests run where no GPU is present.
APT_PACKAGES=(build-essential pkg-config glslang-tools mesa-vulkan-drivers)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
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
