#!/usr/bin/env bash
# ashlight quick start on Debian 12 / Ubuntu 22.04+.
#   scripts/quickstart.sh run    install what is needed, build, show the default scene
#                                (a window where there is a display, ashlight.png otherwise)
#   scripts/quickstart.sh test   install what is needed, build, run every test
# System packages are installed with apt-get (through sudo when not root); cargo runs as you.
set -euo pipefail
cd "$(dirname "$0")/.."

mode="${1:-run}"
case "$mode" in run|test|setup) ;; *) echo "usage: $0 run|test|setup" >&2; exit 2;; esac

packages=(libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers libshaderc-dev glslang-dev
          spirv-tools vulkan-tools xvfb xauth pkg-config)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  echo "installing: ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi

if ! command -v cargo >/dev/null 2>&1; then
  if [ ! -x "$HOME/.cargo/bin/cargo" ]; then
    # A fresh machine: install the Rust toolchain this project is built with, for this user.
    command -v curl >/dev/null 2>&1 || { sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"; $sudo apt-get install -y -qq curl ca-certificates; }
    echo "installing Rust 1.95 with rustup (https://rustup.rs) into $HOME/.cargo"
    curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal --default-toolchain 1.95.0
  fi
  export PATH="$HOME/.cargo/bin:$PATH"
fi

case "$mode" in
  setup) cargo build --release --locked ;;
  run) cargo run --release --locked -- ;;
  test)
    # The GPU tests run on lavapipe with the validation layer; the external model corpus is
    # found beside the checkout (../shared/testdata) or through ASHLIGHT_TESTDATA.
    cargo test --release --locked -- --test-threads 2
    ;;
esac
