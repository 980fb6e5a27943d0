// Validates one glTF file with the Khronos validator and prints a one-line JSON summary:
// {"errors": N, "warnings": N, "messages": ["E:CODE:/pointer:message", ...]}
// Usage: node .ci/validator/validate.mjs FILE.glb   (after `npm install` in this folder)
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const file = process.argv[2];
const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), {
  uri: file,
  maxIssues: 1000000,
  externalResourceFunction: () => Promise.reject(new Error('external resources are not allowed')),
});
const severity = ['E', 'W', 'I', 'H'];
console.log(JSON.stringify({
  errors: report.issues.numErrors,
  warnings: report.issues.numWarnings,
  messages: report.issues.messages.map((m) => `${severity[m.severity]}:${m.code}:${m.pointer ?? ''}:${m.message}`),
}));
