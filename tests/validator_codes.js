// Runs the Khronos glTF validator (npm package gltf-validator) on each file named and prints one
// JSON object: for each file, the issue codes it reports as errors and as warnings. Exit 2 when the
// validator cannot run.
const validator = require('gltf-validator');
const fs = require('fs');
(async () => {
  const out = {};
  for (const file of process.argv.slice(2)) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {maxIssues: 0, format: file.endsWith('.glb') ? 'glb' : 'gltf'});
    const codes = (severity) => [...new Set(report.issues.messages.filter((m) => m.severity === severity).map((m) => m.code))];
    out[file] = {errors: codes(0), warnings: codes(1)};
  }
  console.log(JSON.stringify(out));
})().catch((e) => { console.error(String(e)); process.exit(2); });
