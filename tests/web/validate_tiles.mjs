// Every GLB tile of a run folder (tiles/*.glb, as `pipeslam render` writes them) through the
// Khronos glTF validator (npm gltf-validator, installed by setup.sh's npm ci): any error fails,
// warnings are printed. Usage: node validate_tiles.mjs RUN_DIR
import {readdirSync, readFileSync} from 'node:fs';
import {join} from 'node:path';
import {createRequire} from 'node:module';

const require = createRequire(new URL('../../web/ui/package.json', import.meta.url));
const validator = require('gltf-validator');

const dir = join(process.argv[2], 'tiles');
const tiles = readdirSync(dir).filter(f => f.endsWith('.glb')).sort();
if (tiles.length === 0) {
  console.error(`${dir}: no GLB tiles`);
  process.exit(1);
}
let errors = 0, warnings = 0, bytes = 0;
for (const name of tiles) {
  const data = new Uint8Array(readFileSync(join(dir, name)));
  bytes += data.length;
  const report = await validator.validateBytes(data, {maxIssues: 20});
  errors += report.issues.numErrors;
  warnings += report.issues.numWarnings;
  for (const m of report.issues.messages) {
    if (m.severity <= 1) console.log(`${name}: ${m.severity === 0 ? 'error' : 'warning'} ${m.code} at ${m.pointer}: ${m.message}`);
  }
}
console.log(`${tiles.length} tiles (${(bytes / 1e6).toFixed(1)} MB): ${errors} errors, ${warnings} warnings`);
process.exit(errors === 0 ? 0 : 1);
