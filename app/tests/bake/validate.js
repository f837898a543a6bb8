// Validates glTF/GLB files with the Khronos glTF-Validator; prints one JSON summary per file
// and exits 1 when any has errors, or warnings other than the ones allowed for it.
// Arguments: files, each optionally preceded by --allow=CODE[,CODE...] (warnings allowed
// for the next file only) and --source (a source file, reported but not judged: its
// external resources are not provided, so it has I/O errors).
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');
let bad = 0;
(async () => {
  let allowed = [];
  let judged = true;
  for (const arg of process.argv.slice(2)) {
    if (arg.startsWith('--allow=')) { allowed = arg.slice(8).split(','); continue; }
    if (arg === '--source') { judged = false; continue; }
    const data = new Uint8Array(fs.readFileSync(arg));
    const report = await validator.validateBytes(data, {
      uri: path.basename(arg),
      externalResourceFunction: (uri) => Promise.reject(new Error('external ' + uri)),
    });
    const issues = report.issues;
    const serious = issues.messages.filter(m => m.severity <= 1);
    const unexpected = serious.filter(m => m.severity === 0 || !allowed.includes(m.code));
    console.log(JSON.stringify({ file: arg, judged, errors: issues.numErrors,
      warnings: issues.numWarnings, infos: issues.numInfos, allowed,
      codes: [...new Set(serious.map(m => m.code))],
      unexpected: unexpected.slice(0, 10) }));
    if (judged && unexpected.length > 0) bad++;
    allowed = [];
    judged = true;
  }
  process.exit(bad ? 1 : 0);
})();
