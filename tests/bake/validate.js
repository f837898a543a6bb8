// Validates glTF/GLB files with the Khronos glTF-Validator; prints one JSON summary per file
// and exits 1 when any has errors or warnings.
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');
let bad = 0;
(async () => {
  for (const file of process.argv.slice(2)) {
    const data = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(data, {
      uri: path.basename(file),
      externalResourceFunction: (uri) => Promise.reject(new Error('external ' + uri)),
    });
    const issues = report.issues;
    console.log(JSON.stringify({ file, errors: issues.numErrors, warnings: issues.numWarnings,
      infos: issues.numInfos, messages: issues.messages.filter(m => m.severity <= 1).slice(0, 10) }));
    if (issues.numErrors > 0 || issues.numWarnings > 0) bad++;
  }
  process.exit(bad ? 1 : 0);
})();
