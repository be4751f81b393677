// Runs the Khronos glTF validator on one .gltf or .glb file and prints its report (JSON)
// on stdout. Exit status: 0 when the report has no errors and no warnings, 1 when it has
// some, 2 when the file could not be read or validated at all.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');

const file = process.argv[2];
if (!file || process.argv.length > 3) {
  console.error('usage: node validate.mjs FILE.gltf|FILE.glb');
  process.exit(2);
}

try {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 100,
    // Side files (a .gltf's .bin) are read next to the asset.
    externalResourceFunction: (uri) =>
      readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then(
        (data) => new Uint8Array(data)),
  });
  console.log(JSON.stringify(report, null, 2));
  const { numErrors, numWarnings } = report.issues;
  process.exit(numErrors === 0 && numWarnings === 0 ? 0 : 1);
} catch (e) {
  console.error(`${file}: ${e}`);
  process.exit(2);
}
