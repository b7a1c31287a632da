#!/usr/bin/env bash
# Sets up, builds, and runs the main job on defaults the project obtains itself: real meshes from
# Debian's libcgal-demo package (default: hand.off, 1197 vertices, and cow.off, 2904 vertices; any
# two genus-0 meshes of that package can be named, e.g. `scripts/demo.sh bull triceratops`).
#  1. The first mesh is mapped to the sphere with the defaults (--init auto --solver newton) and
#     its map is certified.
#  2. The two meshes are morphed (`spheremorph morph`, maps by the native newton back-end): merged
#     meshes, glTF morph target, rendered frames and GIF. Output in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)" --target spheremorph
mkdir -p out
A=${1:-hand}
B=${2:-cow}
for m in "$A" "$B"; do
  tar -xzf /usr/share/doc/libcgal-dev/data.tar.gz -C out --strip-components=2 "data/meshes/$m.off"
done
./build/cli/spheremorph info "out/$A.off"
./build/cli/spheremorph param "out/$A.off" -o "out/$A-sphere.obj" --stats "out/$A-stats.json"
./build/cli/spheremorph check "out/$A.off" "out/$A-sphere.obj"
echo "demo: out/$A-sphere.obj is a certified-valid spherical map; run record in out/$A-stats.json"
./build/cli/spheremorph morph "out/$A.off" "out/$B.off" -o "out/morph-$A-$B" --solver newton
echo "demo: morph in out/morph-$A-$B/ (merged_a.obj, merged_b.obj, morph.glb, frames/, morph.gif, stats.json; open viewer.html in a browser)"
