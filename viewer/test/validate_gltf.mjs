// Validates glTF binaries with the Khronos glTF validator (npm gltf-validator): prints one JSON
// line per file (errors, warnings, infos, hints, the first messages) and exits 1 when any file has
// an error or a warning.  Usage: node validate_gltf.mjs FILE.glb...
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const validator = createRequire(import.meta.url)('gltf-validator');
let bad = 0;
for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)));
  const i = report.issues;
  console.log(JSON.stringify({
    file, errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, hints: i.numHints,
    messages: i.messages.slice(0, 5).map((m) => `${m.code} ${m.message} ${m.pointer ?? ''}`),
  }));
  if (i.numErrors > 0 || i.numWarnings > 0) bad = 1;
}
process.exit(bad);
