#!/usr/bin/env bash
# The morph's glTF files (morph.glb with colours and texture coordinates, sphere_a/b.glb) pass the
# Khronos glTF validator with no error and no warning. Inputs generated here: a textured OBJ and a
# coloured COFF. Skipped (exit 77, loudly) without Node.js or viewer/node_modules/gltf-validator,
# failed then under CI=true.   Usage: validate_morph_glb.sh SPHEREMORPH SOURCE_DIR WORK_DIR
set -euo pipefail
prog=$1 src=$2 work=$3
if ! command -v node >/dev/null || [ ! -f "$src/viewer/node_modules/gltf-validator/package.json" ]; then
  echo "GLTF VALIDATOR TEST SKIPPED: Node.js or viewer/node_modules/gltf-validator missing (run npm ci in viewer/)"
  [ "${CI:-}" = "true" ] && exit 1
  exit 77
fi
rm -rf "$work" && mkdir -p "$work" && cd "$work"
convert -size 64x64 pattern:checkerboard checker.png
python3 - <<'PY'
import math
n, m = 16, 8
V = [(0, 0, 1)] + [(math.sin(math.pi*i/m)*math.cos(2*math.pi*j/n), math.sin(math.pi*i/m)*math.sin(2*math.pi*j/n),
      math.cos(math.pi*i/m)) for i in range(1, m) for j in range(n)] + [(0, 0, -1)]
vid = lambda i, j: 1 + (i - 1) * n + (j % n)
tid = lambda i, j: i * (n + 1) + j
with open('a.obj', 'w') as f:
    f.write('mtllib a.mtl\n')
    for v in V: f.write('v %.9g %.9g %.9g\n' % v)
    for i in range(m + 1):
        for j in range(n + 1): f.write('vt %.9g %.9g\n' % (j / n, 1 - i / m))
    f.write('usemtl c\n')
    for j in range(n): f.write('f 1/%d %d/%d %d/%d\n' % (tid(0, j) + 1, vid(1, j) + 1, tid(1, j) + 1, vid(1, j + 1) + 1, tid(1, j + 1) + 1))
    for i in range(1, m - 1):
        for j in range(n):
            f.write('f %d/%d %d/%d %d/%d %d/%d\n' % (vid(i, j) + 1, tid(i, j) + 1, vid(i + 1, j) + 1, tid(i + 1, j) + 1,
                                                 vid(i + 1, j + 1) + 1, tid(i + 1, j + 1) + 1, vid(i, j + 1) + 1, tid(i, j + 1) + 1))
    for j in range(n): f.write('f %d/%d %d/%d %d/%d\n' % (vid(m - 1, j) + 1, tid(m - 1, j) + 1, len(V), tid(m, j) + 1,
                                                        vid(m - 1, j + 1) + 1, tid(m - 1, j + 1) + 1))
open('a.mtl', 'w').write('newmtl c\nmap_Kd checker.png\n')
with open('b.off', 'w') as f:  # an octahedron stretched, with colours
    P = [(1.5, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 0.7), (0, 0, -1)]
    C = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255), (255, 0, 255)]
    Fc = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    f.write('COFF\n6 8 0\n')
    for p, c in zip(P, C): f.write('%g %g %g %d %d %d 255\n' % (p + c))
    for t in Fc: f.write('3 %d %d %d\n' % t)
PY
"$prog" morph a.obj b.off -o out --no-render --no-viewer -q
node "$src/viewer/test/validate_gltf.mjs" out/morph.glb out/sphere_a.glb out/sphere_b.glb
