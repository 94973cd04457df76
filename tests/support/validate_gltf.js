// Runs the Khronos glTF-Validator on each file named on the command line and prints one JSON
// line per file: {"file", "errors", "warnings", "messages": [[code, severity, pointer], ...]}.
// External resources (a .gltf's .bin) are loaded from beside the file.
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require(process.env.GLTF_VALIDATOR_MODULE || 'gltf-validator');

async function check(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  const messages = report.issues.messages.map((m) => [m.code, m.severity, m.pointer || '', m.message]);
  return { file, errors: report.issues.numErrors, warnings: report.issues.numWarnings, messages };
}

(async () => {
  for (const file of process.argv.slice(2)) {
    try {
      console.log(JSON.stringify(await check(file)));
    } catch (e) {
      console.log(JSON.stringify({ file, errors: 1, warnings: 0, messages: [['EXCEPTION', 0, '', String(e)]] }));
    }
  }
})();
