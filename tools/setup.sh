#!/usr/bin/env bash
# Installs every system package probelight needs on a fresh Debian 12 machine (run as root).
# Idempotent: running it again installs nothing new.
set -euo pipefail

packages=(
  # Vulkan loader, Mesa's software Vulkan driver (lavapipe) and the Khronos validation layer.
  libvulkan1 libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  # shaderc (glslang) is built from source by the shaderc-sys crate.
  cmake ninja-build python3 g++ git pkg-config
  # winit's X11/Wayland back ends for `probelight view`.
  libx11-dev libxkbcommon-dev libxkbcommon-x11-0 libwayland-dev
  # A virtual display for the window tests (xvfb-run needs xauth; xdotool drives the window).
  xvfb xauth xdotool
  # Graphviz: the guide's render-graph pictures (tools/guide_figures.sh).
  graphviz
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all system packages present"
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust (https://rustup.rs) and run this script again" >&2
  exit 1
fi
