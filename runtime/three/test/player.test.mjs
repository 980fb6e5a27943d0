// The player against esk: for every demo, the .glb esk wrote (with its live sets, mesh and
// baked clip) loads through GLTFLoader with the plugin, and 1,000 scattered controller inputs
// pose every joint within 1e-6 × the character's size of esk's own evaluation. Expected values
// come from a Rust test that `.ci/run` runs first into ESK_RUNTIME_EXPECTED_DIR. Also: the
// scene's nodes follow, a damaged extension falls back to the clip without throwing, and one
// iguana evaluation's time (reported, not asserted).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync, readdirSync } from 'node:fs';
import { Vector3 } from 'three';
import { loadGlb, glbJson, withJson } from './load.mjs';
import { validate } from './load.mjs';

const dir = process.env.ESK_RUNTIME_EXPECTED_DIR;
const required = process.env.ESK_REQUIRE_RUNTIME_EXPECTED === '1';
const missing = !dir || !existsSync(dir);
if (missing && required) throw new Error(`no expected values at ${dir} (ESK_RUNTIME_EXPECTED_DIR)`);
const skip = missing ? 'no ESK_RUNTIME_EXPECTED_DIR (cargo test -p esk_io --test it expected_values_for_the_players with it set)' : false;
// Every written file with its cases (the switch's frames have no .glb of their own).
const demos = missing ? [] : readdirSync(dir)
  .filter((f) => f.endsWith('.json') && existsSync(`${dir}/${f.slice(0, -5)}.glb`))
  .map((f) => f.slice(0, -5));

test('expected values are there for every demo', { skip }, () => {
  assert.ok(demos.length >= 6, `${demos}`);
});

for (const demo of demos) {
  test(`player = esk: ${demo}`, async () => {
    const bytes = readFileSync(`${dir}/${demo}.glb`);
    assert.ok(validate(glbJson(bytes).extensions.ESK_spatial_keyframes), JSON.stringify(validate.errors?.slice(0, 3)));
    const gltf = await loadGlb(bytes);
    const esk = gltf.userData.esk;
    assert.ok(esk, `${gltf.userData.eskError}`);
    assert.equal(gltf.animations.length, 1, 'the baked clip is there too');
    const file = JSON.parse(readFileSync(`${dir}/${demo}.json`, 'utf8'));
    assert.equal(file.cases.length, 1000);
    let worst = 0;
    for (const c of file.cases) {
      esk.input = c.input.map((v) => [...v]);
      esk.bank = c.bank;
      esk.evaluate();
      c.positions.forEach((expected, j) => {
        const p = esk.jointModelPosition(j);
        worst = Math.max(worst, Math.hypot(p[0] - expected[0], p[1] - expected[1], p[2] - expected[2]));
      });
    }
    assert.ok(worst <= file.tolerance, `${demo}: ${worst} over ${file.tolerance}`);
    console.log(`${demo}: 1000 inputs, largest joint position difference ${worst.toExponential(2)} (${(worst / file.size).toExponential(2)} × size)`);
    // The scene's nodes follow the evaluation: three's world positions (f32 matrices) agree.
    const last = file.cases[file.cases.length - 1];
    esk.update();
    gltf.scene.updateMatrixWorld(true);
    const root = esk.nodes[0].parent;
    const sceneFromModel = root ? root.matrixWorld : null;
    let sceneWorst = 0;
    esk.nodes.forEach((node, j) => {
      const world = new Vector3().setFromMatrixPosition(node.matrixWorld);
      const expected = new Vector3(...last.positions[j]);
      if (sceneFromModel) expected.applyMatrix4(sceneFromModel);
      sceneWorst = Math.max(sceneWorst, world.distanceTo(expected));
    });
    assert.ok(sceneWorst <= 1e-5 * file.size, `${demo}: scene nodes ${sceneWorst} off`);
  });
}

test('a damaged extension falls back to the baked clip with its JSON path', { skip }, async () => {
  const bytes = readFileSync(`${dir}/iguana.glb`);
  const json = glbJson(bytes);
  const cases = [
    [(e) => { e.version = '2.0'; }, 'extensions.ESK_spatial_keyframes.version: major version 2'],
    [(e) => { e.sets[0].rbf.coefficients.pop(); }, 'extensions.ESK_spatial_keyframes.sets[0].rbf.coefficients: 41 coefficients for 7 rows of 6 channels'],
    [(e) => { e.joints[3].node = 10000; }, 'extensions.ESK_spatial_keyframes.joints[3].node: node 10000'],
    [(e) => { e.banks[0].order.length = 2; }, "is in no bank's order"],
    [(e) => { e.sets[0].outputs.pose[0].translation[1] = { interpolated: 99 }; }, 'sets[0].outputs.pose[0].translation[1]: column 99'],
  ];
  const warn = console.warn;
  try {
    for (const [damage, message] of cases) {
      const damaged = structuredClone(json);
      damage(damaged.extensions.ESK_spatial_keyframes);
      const warnings = [];
      console.warn = (m) => warnings.push(m);
      const gltf = await loadGlb(withJson(bytes, damaged));
      assert.equal(gltf.userData.esk, undefined);
      assert.ok(gltf.userData.eskError.message.includes(message), `${gltf.userData.eskError.message} lacks ${message}`);
      assert.equal(gltf.animations.length, 1, 'the clip still plays');
      assert.equal(warnings.length, 1, 'one warning, no throw');
    }
  } finally {
    console.warn = warn;
  }
});

test('controllers: names, rest positions in the scene, and a move that moves joints', { skip }, async () => {
  const gltf = await loadGlb(readFileSync(`${dir}/iguana.glb`));
  const esk = gltf.userData.esk;
  const controllers = esk.controllers();
  assert.deepEqual(controllers.filter((c) => c.top).map((c) => c.name), ['Crawling', 'Head', 'Mouth', 'Tail']);
  const top = controllers.find((c) => c.name === 'Crawling');
  assert.equal(top.set, 'Spine & legs');
  assert.ok(top.rest instanceof Vector3);
  esk.update();
  const positions = () => esk.nodes.map((_, j) => esk.jointModelPosition(j));
  const before = positions();
  // At rest the controller is where controllers() says; moved, the body follows.
  assert.ok(esk.controllerPosition('Crawling').distanceTo(top.rest) < 1e-9);
  esk.setController('Crawling', top.rest.clone().add(new Vector3(0, 0, 0.05)));
  esk.update();
  assert.ok(esk.controllerPosition('Crawling').distanceTo(top.rest.clone().add(new Vector3(0, 0, 0.05))) < 1e-9);
  const moved = positions().map((p, j) => Math.hypot(p[0] - before[j][0], p[1] - before[j][1], p[2] - before[j][2]));
  assert.ok(Math.max(...moved) > 1e-3, `joints moved at most ${Math.max(...moved)}`);
});

test('one iguana evaluation, timed (reported)', { skip }, async () => {
  const gltf = await loadGlb(readFileSync(`${dir}/iguana.glb`));
  const esk = gltf.userData.esk;
  const file = JSON.parse(readFileSync(`${dir}/iguana.json`, 'utf8'));
  const inputs = file.cases.map((c) => c.input);
  const run = (n) => {
    const start = process.hrtime.bigint();
    for (let i = 0; i < n; i++) {
      esk.input = inputs[i % inputs.length];
      esk.evaluate();
    }
    return Number(process.hrtime.bigint() - start) / n / 1e3;
  };
  run(20000);
  const us = Math.min(run(20000), run(20000), run(20000));
  console.log(`one iguana evaluation in Node ${process.version}: ${us.toFixed(2)} µs (best of three runs of 20,000)`);
  assert.ok(Number.isFinite(us));
});

test('a bank switch blends as esk inertializes it', { skip }, async () => {
  const gltf = await loadGlb(readFileSync(`${dir}/story.glb`));
  const esk = gltf.userData.esk;
  const file = JSON.parse(readFileSync(`${dir}/story-switch.json`, 'utf8'));
  esk.bank = file.from;
  let worst = 0, jump = 0;
  file.frames.forEach((frame, f) => {
    if (f === file.switch_frame) esk.setBank(file.to, { halfLife: file.half_life });
    esk.input = frame.input.map((v) => [...v]);
    esk.evaluate(file.dt);
    frame.positions.forEach((expected, j) => {
      const p = esk.jointModelPosition(j);
      worst = Math.max(worst, Math.hypot(p[0] - expected[0], p[1] - expected[1], p[2] - expected[2]));
    });
  });
  assert.ok(worst <= file.tolerance, `${worst} over ${file.tolerance}`);
  // And the blend is a blend: a cut would jump at the switch.
  const cut = (await loadGlb(readFileSync(`${dir}/story.glb`))).userData.esk;
  cut.bank = file.from;
  file.frames.forEach((frame, f) => {
    if (f === file.switch_frame) cut.setBank(file.to, { halfLife: 0 });
    cut.input = frame.input.map((v) => [...v]);
    cut.evaluate(file.dt);
    if (f === file.switch_frame) {
      frame.positions.forEach((expected, j) => {
        const p = cut.jointModelPosition(j);
        jump = Math.max(jump, Math.hypot(p[0] - expected[0], p[1] - expected[1], p[2] - expected[2]));
      });
    }
  });
  assert.ok(jump > 100 * file.tolerance, `a cut lands ${jump} from the blend`);
  console.log(`story bank ${file.from} → ${file.to} at frame ${file.switch_frame}: within ${worst.toExponential(2)} of esk's inertialization (a cut is ${jump.toExponential(2)} off)`);
});

test('300 random corruptions of the extension never throw: the player or an error, the clip kept', { skip }, async () => {
  const bytes = readFileSync(`${dir}/fish.glb`);
  const json = glbJson(bytes);
  let seed = 0x2545f491;
  const random = () => {
    seed ^= seed << 13;
    seed ^= seed >>> 17;
    seed ^= seed << 5;
    return (seed >>> 0) / 4294967296;
  };
  // Every value's place in the extension, to pick one and spoil it.
  const places = [];
  const walk = (value, parent, key) => {
    if (parent) places.push([parent, key]);
    if (value && typeof value === 'object') for (const k of Object.keys(value)) walk(value[k], value, k);
  };
  const spoils = [null, -1, 1e308, 'x', [], {}, true, 0.5, 1e9, NaN];
  const warn = console.warn;
  console.warn = () => {};
  let refused = 0, named = 0;
  try {
    for (let n = 0; n < 300; n++) {
      const damaged = structuredClone(json);
      places.length = 0;
      walk(damaged.extensions.ESK_spatial_keyframes, null, null);
      for (let k = 0; k < 1 + Math.floor(3 * random()); k++) {
        const [parent, key] = places[Math.floor(random() * places.length)];
        if (random() < 0.2) delete parent[key];
        else parent[key] = spoils[Math.floor(random() * spoils.length)];
      }
      const gltf = await loadGlb(withJson(bytes, damaged));
      assert.equal(gltf.animations.length, 1, 'the clip stays');
      if (gltf.userData.esk) {
        gltf.userData.esk.update();
      } else {
        const error = gltf.userData.eskError;
        assert.ok(error.path.startsWith('extensions.ESK_spatial_keyframes'), error.message);
        refused++;
        if (!error.message.includes('malformed (')) named++;
      }
    }
  } finally {
    console.warn = warn;
  }
  console.log(`300 corrupted extensions: ${refused} refused (${named} by a check naming the field, the rest as malformed), the others still played; none threw`);
});
