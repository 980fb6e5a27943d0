// The conformance set (docs/runtime/conformance): every demo's cases, evaluated by the player,
// within the file's tolerance of every joint's expected model matrix; and every extension
// valid against the JSON Schema.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { loadGlb, glbJson, validate } from './load.mjs';

const docs = fileURLToPath(new URL('../../../docs/runtime/', import.meta.url));
const conformance = `${docs}conformance/`;

const demos = readdirSync(conformance).filter((f) => f.endsWith('.json')).map((f) => f.slice(0, -5));

test('the conformance set has every demo', () => {
  assert.ok(demos.length >= 6, `${demos}`);
});

for (const demo of demos) {
  test(`conformance: ${demo}`, async () => {
    const bytes = readFileSync(`${conformance}${demo}.glb`);
    const extension = glbJson(bytes).extensions.ESK_spatial_keyframes;
    assert.ok(validate(extension), JSON.stringify(validate.errors?.slice(0, 3)));
    const gltf = await loadGlb(bytes);
    const esk = gltf.userData.esk;
    assert.ok(esk, `${gltf.userData.eskError}`);
    const file = JSON.parse(readFileSync(`${conformance}${demo}.json`, 'utf8'));
    let worst = 0;
    for (const c of file.cases) {
      esk.input = c.input.map((v) => [...v]);
      esk.bank = c.bank;
      esk.evaluate();
      c.model_from_joint.forEach((expected, j) => {
        const m = esk.state.model[j];
        for (let i = 0; i < 12; i++) worst = Math.max(worst, Math.abs(m[i] - expected[i]));
      });
    }
    assert.ok(worst <= file.tolerance, `${demo}: ${worst} over ${file.tolerance}`);
    console.log(`${demo}: ${file.cases.length} cases, largest difference ${worst.toExponential(2)} (tolerance ${file.tolerance.toExponential(2)})`);
  });
}
