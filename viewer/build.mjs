// Builds the viewer page template: bundles src/viewer.js with three.js (esbuild: one minified
// script, three.js's licence kept at its end) and inlines it into src/viewer.html in place of the
// <script src="./viewer.js"> element, so that the page needs no other file and opens from file://.
// The template keeps the data marker @SM_VIEWER_DATA@ exactly once; `spheremorph morph` replaces
// it with the morph's JSON (render/viewer_page.cpp). As it is, without data, the page is the
// standalone viewer that opens .glb files.
//
//   node build.mjs OUT.html      (CMake runs it: viewer/embed_template.cmake)
import { build } from 'esbuild';
import { readFileSync, writeFileSync, renameSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUT.html');
  process.exit(1);
}

const MARKER = '@SM_VIEWER_DATA@';
const SCRIPT_TAG = '<script src="./viewer.js"></script>';
const fail = (message) => {
  console.error('viewer/build.mjs: ' + message);
  process.exit(1);
};

const result = await build({
  entryPoints: [join(here, 'src/viewer.js')],
  bundle: true,
  minify: true,
  format: 'iife',
  target: 'es2022',
  legalComments: 'eof',
  write: false,
  logLevel: 'warning',
});
const code = result.outputFiles[0].text;
if (/<\/script/i.test(code)) fail('the bundle contains "</script", which would end the inline script early');
if (code.includes(MARKER)) fail('the bundle contains the data marker ' + MARKER);

const page = readFileSync(join(here, 'src/viewer.html'), 'utf8');
if (page.split(SCRIPT_TAG).length !== 2) fail('src/viewer.html must contain ' + SCRIPT_TAG + ' exactly once');
if (page.split(MARKER).length !== 2) fail('src/viewer.html must contain ' + MARKER + ' exactly once');
// A function as the replacement, so that "$&" and the like in the code are not patterns.
const html = page.replace(SCRIPT_TAG, () => '<script>' + code + '</script>');

const tmp = out + '.tmp' + process.pid;
writeFileSync(tmp, html);
renameSync(tmp, out);
console.log(`viewer/build.mjs: ${out} (${html.length} bytes, script ${code.length} bytes)`);
