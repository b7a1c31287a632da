#!/usr/bin/env bash
# Sets up, builds, and runs the main job on a default the project obtains itself: a real mesh
# from Debian's libcgal-demo package (default: hand.off, 1197 vertices; any genus-0 mesh of that
# package can be named, e.g. `scripts/demo.sh cow`) is mapped to the sphere with the defaults
# (--init auto --solver ipopt) and its map is certified. Output in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target spheremorph
mkdir -p out
MESH=${1:-hand}
tar -xzf /usr/share/doc/libcgal-dev/data.tar.gz -C out --strip-components=2 "data/meshes/$MESH.off"
./build/cli/spheremorph info "out/$MESH.off"
./build/cli/spheremorph param "out/$MESH.off" -o "out/$MESH-sphere.obj" --stats "out/$MESH-stats.json"
./build/cli/spheremorph check "out/$MESH.off" "out/$MESH-sphere.obj"
echo "demo: out/$MESH-sphere.obj is a certified-valid spherical map; run record in out/$MESH-stats.json"
