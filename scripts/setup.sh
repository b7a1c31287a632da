#!/usr/bin/env bash
# Installs every Debian 12 package spheremorph needs, and the viewer's npm packages (viewer/:
# three.js, esbuild, playwright-core, exactly as viewer/package-lock.json pins them). Idempotent:
# packages already present are skipped and `npm ci` runs only when the lock file changed since it
# last ran, so rerunning it is cheap and quiet. Needs root (or sudo) only when a package is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  coinor-libipopt-dev libnlopt-cxx-dev libceres-dev libeigen3-dev libopenmesh-dev
  libosmesa6-dev libpng-dev libstb-dev libbenchmark-dev libgtest-dev libgmock-dev libcli11-dev
  nlohmann-json3-dev libqhull-dev libcgal-dev libtinygltf-dev gnuplot-nox libcgal-demo
  imagemagick  # morph.gif from the rendered frames (render/gif.cpp runs `convert`)
  python3      # tests/validate_morph_glb.sh generates its textured input
  chromium     # the viewer's browser test (tests/test_viewer.cpp) runs it headless
  snakemake slurm-wlm munge  # the experiment workflow (workflow/) and its one-host Slurm test
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# Node.js and npm build the viewer (viewer/build.mjs); any install of them will do (Debian's
# packages, or a nodejs package that carries npm), so they are looked for as programs.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages and Node.js already installed"
else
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
fi

# The viewer's npm packages. The copy of the lock file in node_modules/ marks a completed `npm ci`.
stamp=viewer/node_modules/.sm-package-lock.json
if cmp -s viewer/package-lock.json "$stamp"; then
  echo "setup: viewer/node_modules up to date"
else
  echo "setup: npm ci in viewer/"
  (cd viewer && npm ci --no-audit --no-fund --loglevel=error)
  cp viewer/package-lock.json "$stamp"
fi
node_major=$(node -p 'process.versions.node.split(".")[0]')
if [ "$node_major" -lt 20 ]; then
  echo "setup: warning: Node.js $(node --version) is older than 20, which playwright-core (the browser test) needs" >&2
fi
