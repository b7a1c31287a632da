#!/usr/bin/env bash
# Installs every Debian 12 package spheremorph needs. Idempotent: packages already present are
# skipped, so rerunning it is cheap. Needs root (or sudo) only when something is missing.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  coinor-libipopt-dev libnlopt-cxx-dev libceres-dev libeigen3-dev libopenmesh-dev
  libosmesa6-dev libpng-dev libstb-dev libbenchmark-dev libgtest-dev libgmock-dev libcli11-dev
  nlohmann-json3-dev libqhull-dev libcgal-dev libtinygltf-dev gnuplot-nox libcgal-demo
  imagemagick  # morph.gif from the rendered frames (render/gif.cpp runs `convert`)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "setup: missing packages (${missing[*]}) and not root, no sudo" >&2; exit 1
  fi
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
