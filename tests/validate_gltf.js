// Runs the Khronos glTF validator (npm package gltf-validator) on one file and prints its counts as
// JSON; exit code 1 when it reports errors.
const validator = require('gltf-validator');
const fs = require('fs');
const bytes = new Uint8Array(fs.readFileSync(process.argv[2]));
validator.validateBytes(bytes).then((report) => {
  const messages = report.issues.messages.filter((m) => m.severity <= 1).slice(0, 10).map((m) => `${m.code} ${m.pointer}`);
  console.log(JSON.stringify({errors: report.issues.numErrors, warnings: report.issues.numWarnings,
                              animations: report.info.animationCount, messages}));
  process.exit(report.issues.numErrors > 0 ? 1 : 0);
}).catch((e) => { console.error(String(e)); process.exit(2); });
