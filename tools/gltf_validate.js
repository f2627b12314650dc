#!/usr/bin/env node
// Runs the Khronos glTF validator (npm gltf-validator, which tools/setup installs into
// build/node_modules) on FILE.gltf|.glb; prints the counts and the first errors; exits 1 on any
// error, 2 when the validator is not installed.
const fs = require('fs');
const path = require('path');
let validator;
try {
  // build/'s copy, else one on Node's own search path ($NODE_PATH), for other build trees.
  validator = require(require.resolve('gltf-validator', {paths: [path.join(__dirname, '..', 'build'), ...(require.resolve.paths('gltf-validator') || [])]}));
} catch (e) {
  console.error('gltf_validate: gltf-validator is not installed (tools/setup installs it into build/node_modules)');
  process.exit(2);
}
const file = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(bytes, {uri: file}).then((report) => {
  const i = report.issues;
  console.log(`gltf_validate: ${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
  for (const m of i.messages.filter((m) => m.severity === 0).slice(0, 10)) console.log(`  ${m.code}: ${m.message} (${m.pointer || ''})`);
  process.exit(i.numErrors > 0 ? 1 : 0);
}, (err) => {
  console.error(`gltf_validate: ${file}: ${err}`);
  process.exit(1);
});
