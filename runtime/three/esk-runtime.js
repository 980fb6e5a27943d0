// The ESK_spatial_keyframes player for three.js: a GLTFLoader plugin that reads a character's
// fitted spatial keyframes from the file (docs/runtime/ESK_spatial_keyframes.md) and poses the
// scene's joints from the sets' controllers, live. An ES module with no build step; `three`
// is its only dependency.
//
//   const loader = new GLTFLoader();
//   loader.register((parser) => new EskRuntimePlugin(parser));
//   const gltf = await loader.loadAsync('iguana.glb');
//   const esk = gltf.userData.esk;            // undefined if the file has no (readable) sets:
//   esk.setController('Crawling', v);         //   gltf.userData.eskError says why, and the
//   esk.update();                             //   baked clip in gltf.animations still plays
//
// This is an implementation independent of esk's Rust one, written from the document; the
// tests hold it to esk's results within 1e-6 of the character's size. Maths is in f64 (JS
// numbers) over preallocated arrays; only the scene's node TRS are three's.

import { Matrix4, Vector3 } from 'three';

export const EXTENSION_NAME = 'ESK_spatial_keyframes';
export const MAJOR_VERSION = 1;

/** A file whose extension cannot be read, with the JSON path of what is wrong. */
export class EskFormatError extends Error {
  constructor(path, problem) {
    super(`${path}: ${problem}`);
    this.name = 'EskFormatError';
    this.path = path;
    this.problem = problem;
  }
}

// ---------------------------------------------------------------------------------------------
// Small f64 vector and quaternion maths on arrays: v = [x, y, z], q = [x, y, z, w], affine
// maps as 12 numbers (3×3 columns x, y, z, then the translation).

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const cross = (a, b) => [
  a[1] * b[2] - a[2] * b[1],
  a[2] * b[0] - a[0] * b[2],
  a[0] * b[1] - a[1] * b[0],
];
const lengthSq = (a) => dot(a, a);
const length = (a) => Math.sqrt(dot(a, a));
const distance = (a, b) => length(sub(a, b));

function tryNormalize(v) {
  const r = 1 / length(v);
  return Number.isFinite(r) && r > 0 ? scale(v, r) : null;
}
const normalizeOrZero = (v) => tryNormalize(v) ?? [0, 0, 0];

/** A unit vector perpendicular to the unit vector `v` (Pixar's orthonormal basis). */
function anyOrthonormal(v) {
  const sign = v[2] > 0 || Object.is(v[2], 0) ? 1 : -1;
  const a = -1 / (sign + v[2]);
  const b = v[0] * v[1] * a;
  return [b, sign + v[1] * v[1] * a, -v[1]];
}

const IDENTITY_QUAT = [0, 0, 0, 1];

function qmul(a, b) {
  return [
    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
    a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
    a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
  ];
}
const qconj = (q) => [-q[0], -q[1], -q[2], q[3]];
const qlength = (q) => Math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
function qnormalize(q) {
  const r = 1 / qlength(q);
  return [q[0] * r, q[1] * r, q[2] * r, q[3] * r];
}
/** `q` applied to the vector `v`. */
function qrotate(q, v) {
  const b = [q[0], q[1], q[2]];
  const w = q[3];
  const b2 = dot(b, b);
  const c = cross(b, v);
  const k = dot(v, b) * 2;
  return [
    v[0] * (w * w - b2) + b[0] * k + c[0] * w * 2,
    v[1] * (w * w - b2) + b[1] * k + c[1] * w * 2,
    v[2] * (w * w - b2) + b[2] * k + c[2] * w * 2,
  ];
}

/** The unit quaternion of a rotation vector (axis × angle). */
function quatExp(v) {
  const angle = length(v);
  if (angle < 1e-12) return qnormalize([0.5 * v[0], 0.5 * v[1], 0.5 * v[2], 1]);
  const s = Math.sin(0.5 * angle) / angle;
  return [v[0] * s, v[1] * s, v[2] * s, Math.cos(0.5 * angle)];
}

/** The rotation matrix of a unit quaternion, columns x, y, z (9 numbers). */
function mat3FromQuat(q) {
  const [x, y, z, w] = q;
  const x2 = x + x, y2 = y + y, z2 = z + z;
  const xx = x * x2, xy = x * y2, xz = x * z2;
  const yy = y * y2, yz = y * z2, zz = z * z2;
  const wx = w * x2, wy = w * y2, wz = w * z2;
  return [1 - (yy + zz), xy + wz, xz - wy, xy - wz, 1 - (xx + zz), yz + wx, xz + wy, yz - wx, 1 - (xx + yy)];
}

/** The quaternion of a rotation matrix given by its unit columns (DirectXMath's branches). */
function quatFromAxes(x, y, z) {
  const [m00, m01, m02] = x, [m10, m11, m12] = y, [m20, m21, m22] = z;
  if (m22 <= 0) {
    const dif10 = m11 - m00, omm22 = 1 - m22;
    if (dif10 <= 0) {
      const f = omm22 - dif10, inv = 0.5 / Math.sqrt(f);
      return [f * inv, (m01 + m10) * inv, (m02 + m20) * inv, (m12 - m21) * inv];
    }
    const f = omm22 + dif10, inv = 0.5 / Math.sqrt(f);
    return [(m01 + m10) * inv, f * inv, (m12 + m21) * inv, (m20 - m02) * inv];
  }
  const sum10 = m11 + m00, opm22 = 1 + m22;
  if (sum10 <= 0) {
    const f = opm22 - sum10, inv = 0.5 / Math.sqrt(f);
    return [(m02 + m20) * inv, (m12 + m21) * inv, f * inv, (m01 - m10) * inv];
  }
  const f = opm22 + sum10, inv = 0.5 / Math.sqrt(f);
  return [(m12 - m21) * inv, (m20 - m02) * inv, (m01 - m10) * inv, f * inv];
}

// Affine maps: 12 numbers in an array (or a subarray of the model buffer).
const axis = (m, c) => [m[3 * c], m[3 * c + 1], m[3 * c + 2]];
const translationOf = (m) => [m[9], m[10], m[11]];
/** `m`'s linear part times `v`. */
const linear = (m, v) => [
  m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
  m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
  m[2] * v[0] + m[5] * v[1] + m[8] * v[2],
];
const transformPoint = (m, p) => add(linear(m, p), translationOf(m));
/** `mᵀ · v` of the linear part. */
const transposeLinear = (m, v) => [
  m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
  m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
  m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
];
/** `a · b` into `out` (which may be `b`, not `a`). */
function affineMul(a, b, out) {
  for (let c = 0; c < 4; c++) {
    const x = b[3 * c], y = b[3 * c + 1], z = b[3 * c + 2];
    const w = c === 3 ? 1 : 0;
    out[3 * c] = a[0] * x + a[3] * y + a[6] * z + a[9] * w;
    out[3 * c + 1] = a[1] * x + a[4] * y + a[7] * z + a[10] * w;
    out[3 * c + 2] = a[2] * x + a[5] * y + a[8] * z + a[11] * w;
  }
  return out;
}
/** `T · R · S` as an affine map. */
function affineTRS(t, q, s, out = new Array(12)) {
  const [x, y, z, w] = q;
  const x2 = x + x, y2 = y + y, z2 = z + z;
  const xx = x * x2, xy = x * y2, xz = x * z2;
  const yy = y * y2, yz = y * z2, zz = z * z2;
  const wx = w * x2, wy = w * y2, wz = w * z2;
  out[0] = (1 - (yy + zz)) * s[0];
  out[1] = (xy + wz) * s[0];
  out[2] = (xz - wy) * s[0];
  out[3] = (xy - wz) * s[1];
  out[4] = (1 - (xx + zz)) * s[1];
  out[5] = (yz + wx) * s[1];
  out[6] = (xz + wy) * s[2];
  out[7] = (yz - wx) * s[2];
  out[8] = (1 - (xx + yy)) * s[2];
  out[9] = t[0];
  out[10] = t[1];
  out[11] = t[2];
  return out;
}
const IDENTITY_AFFINE = [1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0];

/** The rotation of an affine map with positive scale: its columns by Gram–Schmidt. */
function rotationOf(m) {
  const x = normalizeOrZero(axis(m, 0));
  const yAxis = axis(m, 1);
  const y = normalizeOrZero(sub(yAxis, scale(x, dot(yAxis, x))));
  const z = cross(x, y);
  return qnormalize(quatFromAxes(x, y, z));
}

// Euler orders: the three axes in application order; `Xyz` turns about X, then Y, then Z.
const EULER_AXES = { Xyz: [0, 1, 2], Xzy: [0, 2, 1], Yxz: [1, 0, 2], Yzx: [1, 2, 0], Zxy: [2, 0, 1], Zyx: [2, 1, 0] };

function axisQuat(a, angle) {
  const q = [0, 0, 0, Math.cos(0.5 * angle)];
  q[a] = Math.sin(0.5 * angle);
  return q;
}
function eulerToQuat(order, angles) {
  const [a, b, c] = EULER_AXES[order];
  return qmul(axisQuat(c, angles[c]), qmul(axisQuat(b, angles[b]), axisQuat(a, angles[a])));
}
/** Per-axis angles of `q` in `order`, the middle angle in [−π/2, π/2]. */
function eulerFromQuat(order, q) {
  const [a, b, c] = EULER_AXES[order];
  const m = mat3FromQuat(q);
  const r = (row, col) => m[3 * col + row];
  // +1 for the cyclic orders (Xyz, Yzx, Zxy), −1 for the others.
  const s = (b - a + 3) % 3 === 1 ? 1 : -1;
  const angles = [0, 0, 0];
  angles[b] = Math.asin(Math.min(1, Math.max(-1, -s * r(c, a))));
  angles[a] = Math.atan2(s * r(c, b), r(c, c));
  angles[c] = Math.atan2(s * r(b, a), r(a, a));
  return angles;
}

// ---------------------------------------------------------------------------------------------
// Reading the extension: every index, size and number checked, naming the JSON path.

const ROOT = `extensions.${EXTENSION_NAME}`;

function check(condition, path, problem) {
  if (!condition) throw new EskFormatError(`${ROOT}${path ? `.${path}` : ''}`, problem);
}
const isNumber = (x) => typeof x === 'number' && Number.isFinite(x);
const isVec = (v, n) => Array.isArray(v) && v.length === n && v.every(isNumber);
const isIndex = (i, below) => Number.isInteger(i) && i >= 0 && i < below;

function readTransform(t, path) {
  check(t && typeof t === 'object', path, 'is not a transform');
  check(isVec(t.translation, 3), `${path}.translation`, 'is not a finite vec3');
  check(isVec(t.rotation, 4), `${path}.rotation`, 'is not a finite quaternion');
  if ('scale' in t) check(isVec(t.scale, 3), `${path}.scale`, 'is not a finite vec3');
  return { t: t.translation, q: t.rotation, s: t.scale };
}

const KERNELS = {
  Multiquadric: (r2, d) => -Math.sqrt(r2 + d * d),
  InverseMultiquadric: (r2, d) => 1 / Math.sqrt(r2 + d * d),
  InverseQuadratic: (r2, d) => 1 / (1 + r2 / (d * d)),
  Gaussian: (r2, d) => Math.exp(-r2 / (d * d)),
  Linear: (r2) => -Math.sqrt(r2),
  Cubic: (r2) => Math.sqrt(r2) ** 3,
  ThinPlate: (r2) => (r2 > 0 ? 0.5 * r2 * Math.log(r2) : 0),
};

function readRbf(rbf, path) {
  check(KERNELS[rbf.kernel] !== undefined, `${path}.kernel`, `unknown kernel ${JSON.stringify(rbf.kernel)}`);
  check(isVec(rbf.origin, 3), `${path}.origin`, 'is not a finite vec3');
  check(isNumber(rbf.inv_kernel_scale) && rbf.inv_kernel_scale > 0, `${path}.inv_kernel_scale`, 'is not finite and > 0');
  check(Array.isArray(rbf.centres) && rbf.centres.every((c) => isVec(c, 3)), `${path}.centres`, 'a centre is not a finite vec3');
  const k = rbf.centres.length;
  check(Array.isArray(rbf.widths) && rbf.widths.length === k, `${path}.widths`, `${rbf.widths?.length} widths for ${k} centres`);
  check(rbf.widths.every((w) => isNumber(w) && w >= 0), `${path}.widths`, 'a width is not finite and ≥ 0');
  check(Array.isArray(rbf.tail_axes) && rbf.tail_axes.length <= 3 && rbf.tail_axes.every((a) => isVec(a, 3)), `${path}.tail_axes`, 'more than three axes, or one not finite');
  check(typeof rbf.has_constant === 'boolean', `${path}.has_constant`, 'is not a boolean');
  const rows = k + (rbf.has_constant ? 1 : 0) + rbf.tail_axes.length;
  const n = rbf.channels;
  check(Number.isInteger(n) && n > 0 && Array.isArray(rbf.coefficients) && rbf.coefficients.length === rows * n,
    `${path}.coefficients`, `${rbf.coefficients?.length} coefficients for ${rows} rows of ${n} channels`);
  check(rbf.coefficients.every(isNumber), `${path}.coefficients`, 'a coefficient is not finite');
  return {
    phi: KERNELS[rbf.kernel],
    origin: rbf.origin,
    s: rbf.inv_kernel_scale,
    centres: Float64Array.from(rbf.centres.flat()),
    widths: Float64Array.from(rbf.widths),
    tailAxes: rbf.tail_axes,
    hasConstant: rbf.has_constant,
    channels: n,
    w: Float64Array.from(rbf.coefficients),
  };
}

/** Channels as numbers: −1 free, −2 constant (value beside), else the interpolant's column. */
function readChannel(ch, columns, path) {
  if (ch === 'free') return { kind: -1, value: 0 };
  check(ch && typeof ch === 'object', path, 'is not a channel');
  if ('constant' in ch) {
    check(isNumber(ch.constant), path, 'is not finite');
    return { kind: -2, value: ch.constant };
  }
  check(isIndex(ch.interpolated, columns), path, `column ${ch.interpolated} is not below the interpolant's ${columns}`);
  return { kind: ch.interpolated, value: 0 };
}
const readChannels = (list, n, columns, path) => {
  check(Array.isArray(list) && list.length === n, path, `is not ${n} channels`);
  return list.map((c, i) => readChannel(c, columns, `${path}[${i}]`));
};

function readRotation(r, columns, path) {
  if (r === 'free') return { mode: 'free' };
  check(r && typeof r === 'object', path, 'is not a rotation output');
  if (r.log) {
    check(isVec(r.log.reference, 4) && Math.abs(qlength(r.log.reference) - 1) <= 1e-6, `${path}.log.reference`, 'is not a unit quaternion');
    return { mode: 'log', reference: r.log.reference, channels: readChannels(r.log.channels, 3, columns, `${path}.log.channels`) };
  }
  if (r.quaternion) {
    return { mode: 'quaternion', channels: readChannels(r.quaternion.channels, 4, columns, `${path}.quaternion.channels`) };
  }
  check(r.euler && EULER_AXES[r.euler.order], `${path}`, 'is not free, log, quaternion or euler');
  return { mode: 'euler', order: r.euler.order, channels: readChannels(r.euler.channels, 3, columns, `${path}.euler.channels`) };
}

/** Checks the extension object and compiles it; `nodeCount` is the document's. */
export function compileProgram(ext, nodeCount) {
  check(ext && typeof ext === 'object', '', 'is not an object');
  const version = String(ext.version ?? '');
  const m = /^(\d+)\.(\d+)$/.exec(version);
  check(m, 'version', `${JSON.stringify(ext.version)} is not "major.minor"`);
  check(Number(m[1]) === MAJOR_VERSION, 'version', `major version ${m[1]} is not ${MAJOR_VERSION}, the one read here`);
  for (const list of ['joints', 'manipulators', 'sets', 'banks']) check(Array.isArray(ext[list]), list, 'is not a list');
  const nj = ext.joints.length;
  check(nj > 0, 'joints', 'no joints');
  const joints = ext.joints.map((j, i) => {
    const path = `joints[${i}]`;
    check(typeof j.name === 'string' && j.name.length > 0, `${path}.name`, 'is not a non-empty string');
    check(isIndex(j.node, nodeCount), `${path}.node`, `node ${j.node} is not below the file's ${nodeCount} nodes`);
    check(j.parent === null || (Number.isInteger(j.parent) && j.parent >= 0 && j.parent < i), `${path}.parent`, `${j.parent} is not below ${i}`);
    const rest = readTransform(j.rest, `${path}.rest`);
    check(rest.s !== undefined, `${path}.rest.scale`, 'is missing');
    return { name: j.name, node: j.node, parent: j.parent, rest };
  });
  const nm = ext.manipulators.length;
  const manipulators = ext.manipulators.map((mp, slot) => {
    const path = `manipulators[${slot}]`;
    const rest = readTransform(mp.rest, `${path}.rest`);
    check(Math.abs(qlength(rest.q) - 1) <= 1e-6, `${path}.rest.rotation`, 'is not a unit quaternion');
    let kind;
    const checkChain = (chain, p) => {
      check(Array.isArray(chain) && chain.length >= 2, `${p}.chain`, 'fewer than two joints');
      chain.forEach((j, k) => {
        check(isIndex(j, nj), `${p}.chain[${k}]`, `joint ${j} is not below ${nj} joints`);
        if (k > 0) check(joints[j].parent === chain[k - 1], `${p}.chain[${k}]`, `joint ${j}'s parent is not ${chain[k - 1]}`);
      });
    };
    const isLocator = (m) => isIndex(m, nm) && ext.manipulators[m].kind === 'locator';
    if (mp.kind === 'locator') kind = { type: 'locator' };
    else if (mp.kind?.curve) {
      const c = mp.kind.curve;
      const p = `${path}.kind.curve`;
      checkChain(c.chain, p);
      check(Array.isArray(c.points) && c.points.length >= 2 && c.points.length <= 64, `${p}.points`, `${c.points?.length} control points: a curve takes 2 to 64`);
      const points = c.points.map((point, k) => {
        check(isLocator(point.manipulator), `${p}.points[${k}].manipulator`, `${point.manipulator} is not a locator manipulator`);
        check(point.parent === null || isIndex(point.parent, nj), `${p}.points[${k}].parent`, `joint ${point.parent} is not below ${nj} joints`);
        check(point.axes === 'Joint' || point.axes === 'Model', `${p}.points[${k}].axes`, 'is not "Joint" or "Model"');
        return { manipulator: point.manipulator, parent: point.parent, modelAxes: point.axes === 'Model' };
      });
      check(typeof c.stretch === 'boolean', `${p}.stretch`, 'is not a boolean');
      kind = { type: 'curve', chain: c.chain, points, stretch: c.stretch };
    } else if (mp.kind?.joint) {
      check(isIndex(mp.kind.joint.joint, nj), `${path}.kind.joint.joint`, `joint ${mp.kind.joint.joint} is not below ${nj} joints`);
      kind = { type: 'joint', joint: mp.kind.joint.joint };
    } else {
      const ik = mp.kind?.ik;
      const p = `${path}.kind.ik`;
      check(ik && typeof ik === 'object', `${path}.kind`, 'is not joint, ik, curve or locator');
      checkChain(ik.chain, p);
      check(Array.isArray(ik.rest_in_parent) && ik.rest_in_parent.length === ik.chain.length && ik.rest_in_parent.every((v) => isVec(v, 3)),
        `${p}.rest_in_parent`, `${ik.rest_in_parent?.length} finite points for ${ik.chain.length} chain joints`);
      check(ik.space === null || isIndex(ik.space, nj), `${p}.space`, `joint ${ik.space} is not below ${nj} joints`);
      check(ik.axes === 'Joint' || ik.axes === 'Model', `${p}.axes`, 'is not "Joint" or "Model"');
      check(isNumber(ik.softness) && ik.softness >= 0 && ik.softness < 1, `${p}.softness`, `${ik.softness} is not in [0, 1)`);
      let pole = null;
      if (ik.pole === 'none') pole = null;
      else if (ik.pole?.in_space) {
        check(isVec(ik.pole.in_space, 3), `${p}.pole.in_space`, 'is not finite');
        pole = { inSpace: ik.pole.in_space };
      } else {
        const l = ik.pole?.locator;
        check(l && isLocator(l.manipulator), `${p}.pole.locator.manipulator`, `${l?.manipulator} is not a locator manipulator`);
        check(l.parent === null || isIndex(l.parent, nj), `${p}.pole.locator.parent`, `joint ${l.parent} is not below ${nj} joints`);
        check(l.axes === undefined || l.axes === 'Joint' || l.axes === 'Model', `${p}.pole.locator.axes`, 'is not "Joint" or "Model"');
        pole = { locator: l.manipulator, parent: l.parent, modelAxes: l.axes === 'Model' };
      }
      kind = { type: 'ik', chain: ik.chain, restInParent: ik.rest_in_parent, space: ik.space, modelAxes: ik.axes === 'Model', pole, softness: ik.softness };
    }
    return { name: mp.name, rest: { t: rest.t, q: rest.q }, kind };
  });
  const ns = ext.sets.length;
  const nb = ext.banks.length;
  check(nb > 0, 'banks', 'no banks');
  const sets = ext.sets.map((set, i) => {
    const path = `sets[${i}]`;
    check(set.parent === null || isIndex(set.parent, ns), `${path}.parent`, `${set.parent} is not below ${ns} sets`);
    check(isIndex(set.bank, nb), `${path}.bank`, `${set.bank} is not below ${nb} banks`);
    check(set.frame === null || isIndex(set.frame, nj), `${path}.frame`, `joint ${set.frame} is not below ${nj} joints`);
    check(isVec(set.rest, 3), `${path}.rest`, 'is not finite');
    check(typeof set.controller === 'string', `${path}.controller`, 'is not a string');
    const rbf = set.rbf === null ? null : readRbf(set.rbf, `${path}.rbf`);
    const columns = rbf ? rbf.channels : 0;
    let pose = null, controllers = null;
    if (set.outputs?.pose) {
      pose = set.outputs.pose.map((o, k) => {
        const p = `${path}.outputs.pose[${k}]`;
        check(isIndex(o.manipulator, nm), `${p}.manipulator`, `${o.manipulator} is not below ${nm} manipulators`);
        return { manipulator: o.manipulator, translation: readChannels(o.translation, 3, columns, `${p}.translation`), rotation: readRotation(o.rotation, columns, `${p}.rotation`) };
      });
    } else {
      check(Array.isArray(set.outputs?.controllers), `${path}.outputs`, 'is not pose or controllers');
      controllers = set.outputs.controllers.map((o, k) => {
        const p = `${path}.outputs.controllers[${k}]`;
        check(isIndex(o.set, ns), `${p}.set`, `${o.set} is not below ${ns} sets`);
        return { set: o.set, axes: readChannels(o.axes, 3, columns, `${p}.axes`) };
      });
    }
    return { name: set.name, controller: set.controller, parent: set.parent, bank: set.bank, frame: set.frame, rest: set.rest, active: set.active === true, rbf, pose, controllers };
  });
  const seen = new Array(ns).fill(false);
  const banks = ext.banks.map((bank, b) => {
    check(Array.isArray(bank.order), `banks[${b}].order`, 'is not a list');
    bank.order.forEach((slot, k) => {
      const path = `banks[${b}].order[${k}]`;
      check(isIndex(slot, ns), path, `${slot} is not below ${ns} sets`);
      check(sets[slot].bank === b, path, `set ${slot} is in bank ${sets[slot].bank}`);
      check(!seen[slot], path, `set ${slot} is listed twice`);
      const parent = sets[slot].parent;
      check(parent === null || seen[parent], path, `set ${slot} comes before its parent ${parent}`);
      seen[slot] = true;
    });
    return { name: bank.name, order: bank.order };
  });
  const missing = seen.indexOf(false);
  check(missing < 0, `sets[${missing}]`, "is in no bank's order");

  // The IK solves in order of each chain's first joint (stable), and what forward kinematics
  // composes before them: every joint outside the chains' subtrees.
  const subtreeEnd = new Array(nj).fill(0).map((_, i) => i + 1);
  for (let i = nj - 1; i >= 0; i--) {
    const p = joints[i].parent;
    if (p !== null) subtreeEnd[p] = Math.max(subtreeEnd[p], subtreeEnd[i]);
  }
  const ik = manipulators
    .map((mp, slot) => ({ slot, ...mp.kind }))
    .filter((k) => k.type === 'ik' || k.type === 'curve')
    .sort((a, b) => a.chain[0] - b.chain[0]);
  const inIk = new Array(nj).fill(false);
  for (const h of ik) {
    for (let j = h.chain[0]; j < subtreeEnd[h.chain[0]]; j++) inIk[j] = true;
    const inChain = new Set(h.chain);
    h.followers = [];
    for (let j = h.chain[0] + 1; j < subtreeEnd[h.chain[0]]; j++) if (!inChain.has(j)) h.followers.push(j);
  }
  const beforeIk = [];
  for (let j = 0; j < nj; j++) if (!inIk[j]) beforeIk.push(j);
  const maxChannels = Math.max(0, ...sets.map((s) => (s.rbf ? s.rbf.channels : 0)));
  return { version, joints, manipulators, sets, banks, ik, beforeIk, maxChannels };
}

// ---------------------------------------------------------------------------------------------
// Evaluation (docs/runtime/ESK_spatial_keyframes.md, "Evaluation").

function evalRbf(rbf, x, out) {
  const n = rbf.channels;
  out.fill(0, 0, n);
  const qx = (x[0] - rbf.origin[0]) * rbf.s, qy = (x[1] - rbf.origin[1]) * rbf.s, qz = (x[2] - rbf.origin[2]) * rbf.s;
  const k = rbf.widths.length;
  const w = rbf.w;
  for (let i = 0; i < k; i++) {
    const dx = qx - rbf.centres[3 * i], dy = qy - rbf.centres[3 * i + 1], dz = qz - rbf.centres[3 * i + 2];
    const phi = rbf.phi(dx * dx + dy * dy + dz * dz, rbf.widths[i]);
    for (let j = 0; j < n; j++) out[j] += phi * w[i * n + j];
  }
  let row = k;
  if (rbf.hasConstant) {
    for (let j = 0; j < n; j++) out[j] += w[row * n + j];
    row++;
  }
  const offset = sub(x, rbf.origin);
  for (const a of rbf.tailAxes) {
    const u = dot(a, offset);
    for (let j = 0; j < n; j++) out[j] += u * w[row * n + j];
    row++;
  }
}

const read = (ch, channels, base) => (ch.kind === -1 ? base : ch.kind === -2 ? ch.value : channels[ch.kind]);

function readRotationOutput(r, channels, base) {
  switch (r.mode) {
    case 'free':
      return base;
    case 'log': {
      const c = r.channels;
      return qmul(r.reference, quatExp([read(c[0], channels, 0), read(c[1], channels, 0), read(c[2], channels, 0)]));
    }
    case 'quaternion': {
      const q = r.channels.map((c, i) => read(c, channels, base[i]));
      const l = qlength(q);
      return l > 1e-12 && Number.isFinite(l) ? q.map((x) => x / l) : base;
    }
    default: {
      const baseAngles = eulerFromQuat(r.order, base);
      return eulerToQuat(r.order, r.channels.map((c, i) => read(c, channels, baseAngles[i])));
    }
  }
}

function softReach(d, minReach, maxReach, softness) {
  const s = Math.min(0.99, Math.max(0, softness));
  const start = maxReach * (1 - s);
  let reach;
  if (s > 0 && d > start) {
    const band = maxReach - start;
    reach = start + band * (1 - Math.exp(-(d - start) / band));
  } else reach = Math.min(d, maxReach);
  return Math.max(reach, minReach + 1e-12 * maxReach);
}

function perpendicularPart(v, unitAxis) {
  const p = sub(v, scale(unitAxis, dot(v, unitAxis)));
  return length(p) > 1e-9 * Math.max(length(v), 1e-300) ? tryNormalize(p) : null;
}

/** The shortest arc from `from` to `to`, unnormalised; null for a zero or non-finite pair. */
function arcUnnormalized(from, to, lengthProduct) {
  if (!(lengthProduct > 0 && Number.isFinite(lengthProduct))) return null;
  const d = dot(from, to);
  if (d < (-1 + 1e-12) * lengthProduct) {
    const a = anyOrthonormal(from);
    return [a[0], a[1], a[2], 0];
  }
  const c = cross(from, to);
  return [c[0], c[1], c[2], lengthProduct + d];
}

const complexMul = (a, b) => [a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]];
const MAX_CACHED_BONES = 32;

/** The curl of the current pose onto a target no farther than its end; null if none. */
function curl(current0, totalLength, target, pole) {
  const n = current0.length;
  const root = current0[0];
  const toTarget = sub(target, root);
  const d = length(toTarget);
  const currentChord = sub(current0[n - 1], root);
  let preTurn = IDENTITY_QUAT;
  if (pole) {
    const lp = Math.sqrt(lengthSq(currentChord) * lengthSq(toTarget));
    const arc = arcUnnormalized(currentChord, toTarget, lp);
    if (arc) preTurn = qnormalize(arc);
  }
  const current = current0.map((p) => add(root, qrotate(preTurn, sub(p, root))));
  const chord = sub(current[n - 1], root);
  const along = tryNormalize(chord);
  if (!along || d > length(chord)) return null;
  let interior = [0, 0, 0];
  for (let k = 1; k < n - 1; k++) interior = add(interior, sub(current[k], root));
  const side = (pole && perpendicularPart(sub(pole, root), along)) || perpendicularPart(interior, along) || anyOrthonormal(along);
  const ax = cross(side, along);
  const across = cross(ax, along);
  const bones = n - 1;
  if (bones > MAX_CACHED_BONES) return null;
  const normal = [], planar = [];
  for (let k = 0; k < bones; k++) {
    const v = sub(current[k + 1], current[k]);
    normal.push(dot(v, ax));
    planar.push([dot(v, along), dot(v, across)]);
  }
  const outOfPlane = normal.reduce((a, b) => a + b, 0);
  const residual = (theta) => {
    const step = [Math.cos(theta), Math.sin(theta)];
    let turn = [1, 0], sum = [0, 0], slope = [0, 0];
    planar.forEach((part, k) => {
      const t = complexMul(turn, part);
      sum = [sum[0] + t[0], sum[1] + t[1]];
      slope = [slope[0] - k * t[1], slope[1] + k * t[0]];
      turn = complexMul(turn, step);
    });
    const f = outOfPlane * outOfPlane + sum[0] * sum[0] + sum[1] * sum[1] - d * d;
    return [f, 2 * (sum[0] * slope[0] + sum[1] * slope[1])];
  };
  const tolerance = 2 * Math.max(d, 1e-300) * 1e-12 * totalLength;
  let low = 0, high = (2 * Math.PI) / bones;
  let bracketed = null;
  let sum = [0, 0], first = [0, 0], second = [0, 0];
  planar.forEach((part, k) => {
    sum = [sum[0] + part[0], sum[1] + part[1]];
    first = [first[0] - k * part[1], first[1] + k * part[0]];
    second = [second[0] - k * k * part[0], second[1] - k * k * part[1]];
  });
  const f0 = outOfPlane * outOfPlane + sum[0] * sum[0] + sum[1] * sum[1] - d * d;
  const slope0 = 2 * (sum[0] * first[0] + sum[1] * first[1]);
  const curvature0 = 2 * (first[0] * first[0] + first[1] * first[1] + sum[0] * second[0] + sum[1] * second[1]);
  const discriminant = slope0 * slope0 - 2 * curvature0 * f0;
  const guess = curvature0 < 0 && discriminant >= 0 ? (-slope0 - Math.sqrt(discriminant)) / curvature0 : -f0 / Math.min(slope0, -1e-300);
  let theta = Number.isFinite(guess) ? Math.min(Math.max(guess, 0), 0.5 * high) : 0;
  let solved = false;
  for (let it = 0; it < 100; it++) {
    const [f, slope] = residual(theta);
    if (Math.abs(f) <= tolerance) {
      solved = true;
      break;
    }
    if (f > 0) low = theta;
    else high = theta;
    const newton = theta - f / slope;
    if (newton > low && newton < high) theta = newton;
    else {
      if (bracketed === null) bracketed = residual(high)[0] <= 0;
      if (bracketed) theta = 0.5 * (low + high);
      else break;
    }
  }
  if (!solved) return null;
  const step = [Math.cos(theta), Math.sin(theta)];
  let turn = [1, 0];
  const points = [root];
  planar.forEach((part, k) => {
    const t = complexMul(turn, part);
    points.push(add(points[k], add(scale(ax, normal[k]), add(scale(along, t[0]), scale(across, t[1])))));
    turn = complexMul(turn, step);
  });
  const end = sub(points[n - 1], root);
  const arc = arcUnnormalized(end, toTarget, Math.sqrt(lengthSq(end) * lengthSq(toTarget)));
  if (arc) {
    const onto = qnormalize(arc);
    return points.map((p) => add(root, qrotate(onto, sub(p, root))));
  }
  return points;
}

function place(anchor, toward, len) {
  const d = sub(toward, anchor);
  const d2 = lengthSq(d);
  return d2 > 0 ? add(anchor, scale(d, len / Math.sqrt(d2))) : add(anchor, [len, 0, 0]);
}

function reshapeToChord(points, total, target) {
  const n = points.length;
  const root = points[0];
  const toTarget = sub(target, root);
  const d = length(toTarget);
  const ax = scale(toTarget, 1 / d);
  const along = dot(sub(points[n - 1], root), ax);
  if (!(along > 0.5 * total && along < (1 - 1e-3) * total && Number.isFinite(d))) return false;
  const stretch = d / along;
  const bend = Math.min(1.25, Math.max(1 / 1.25, Math.sqrt((total - d) / (total - along))));
  for (let i = 0; i < n; i++) {
    const offset = sub(points[i], root);
    const axial = dot(offset, ax);
    points[i] = add(root, add(scale(ax, axial * stretch), scale(sub(offset, scale(ax, axial)), bend)));
  }
  return true;
}

function fabrik(points, lengths, total, target) {
  const n = points.length;
  const root = points[0];
  const toTarget = sub(target, root);
  const end = sub(points[n - 1], root);
  const arc = arcUnnormalized(end, toTarget, Math.sqrt(lengthSq(end) * lengthSq(toTarget)));
  if (arc) {
    const turn = qnormalize(arc);
    for (let i = 0; i < n; i++) points[i] = add(root, qrotate(turn, sub(points[i], root)));
  }
  points[0] = root;
  const reshaped = reshapeToChord(points, total, target);
  const tolerance = 1e-5 * total;
  let iterations = 0;
  for (let it = 0; it < 10; it++) {
    if ((iterations > 0 || !reshaped) && distance(points[n - 1], target) <= tolerance) break;
    iterations++;
    points[n - 1] = target;
    for (let i = n - 2; i >= 0; i--) points[i] = place(points[i + 1], points[i], lengths[i]);
    points[0] = root;
    for (let i = 0; i < n - 1; i++) points[i + 1] = place(points[i], points[i + 1], lengths[i]);
  }
}

/** A locator's frame: its parent's model map, or only the parent's position (model axes). */
function locatorFrame(model, parent, modelAxes) {
  if (parent === null) return IDENTITY_AFFINE;
  const m = model[parent];
  return modelAxes ? [1, 0, 0, 0, 1, 0, 0, 0, 1, m[9], m[10], m[11]] : m;
}

function affineInverse(m) {
  const [a, b, c, d, e, f, g, h, i] = m;
  const A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
  const det = a * A + b * B + c * C;
  const r = 1 / det;
  const inv = [
    A * r, (c * h - b * i) * r, (b * f - c * e) * r,
    B * r, (a * i - c * g) * r, (c * d - a * f) * r,
    C * r, (b * g - a * h) * r, (a * e - b * d) * r,
    0, 0, 0,
  ];
  const t = linear(inv, [m[9], m[10], m[11]]);
  inv[9] = -t[0];
  inv[10] = -t[1];
  inv[11] = -t[2];
  return inv;
}

/** The shortest rotation taking unit `from` to unit `to` (glam's `from_rotation_arc`). */
function rotationArc(from, to) {
  const d = dot(from, to);
  if (d > 1 - 2 * Number.EPSILON) return IDENTITY_QUAT;
  if (d < -1 + 2 * Number.EPSILON) {
    const a = anyOrthonormal(from);
    return [a[0], a[1], a[2], 0];
  }
  const c = cross(from, to);
  return qnormalize([c[0], c[1], c[2], 1 + d]);
}

// Curve manipulators (spline IK): the chain laid along a clamped uniform B-spline of degree
// min(3, K − 1) through its control points (docs/curves.md).

function curvePoint(points, u) {
  const k = points.length;
  const p = Math.min(3, k - 1);
  const spans = k - p;
  const knot = (i) => Math.min(1, Math.max(0, (i - p) / spans));
  u = Math.min(1, Math.max(0, u));
  const span = Math.min(Math.floor(u * spans), spans - 1) + p;
  const d = [];
  for (let j = 0; j <= p; j++) d.push(points[j + span - p]);
  for (let r = 1; r <= p; r++) {
    for (let j = p; j >= r; j--) {
      const left = knot(j + span - p), right = knot(j + 1 + span - r);
      const alpha = right > left ? (u - left) / (right - left) : 0;
      d[j] = add(scale(d[j - 1], 1 - alpha), scale(d[j], alpha));
    }
  }
  return d[p];
}

const SAMPLES_PER_SPAN = 64;

/** Joint 0 at the curve's start, each next one bone length on at the first crossing, then
 *  along the end tangent; returns [positions, how many on the curve]. */
function placeOnCurve(points, tangent, lengths) {
  const spans = points.length - Math.min(3, points.length - 1);
  const step = 1 / (SAMPLES_PER_SPAN * spans);
  const end = points[points.length - 1];
  const positions = [curvePoint(points, 0)];
  let u = 0, onCurve = 1, beyond = false;
  for (let i = 1; i <= lengths.length; i++) {
    const from = positions[i - 1], l = lengths[i - 1];
    if (!beyond) {
      let low = u, high = null;
      while (low < 1) {
        const next = Math.min(low + step, 1);
        if (distance(curvePoint(points, next), from) >= l) {
          high = next;
          break;
        }
        low = next;
      }
      if (high !== null) {
        for (let it = 0; it < 64; it++) {
          const mid = 0.5 * (low + high);
          if (mid <= low || mid >= high) break;
          if (distance(curvePoint(points, mid), from) >= l) high = mid;
          else low = mid;
        }
        const a = curvePoint(points, low), b = curvePoint(points, high);
        const pickLow = Math.abs(distance(a, from) - l) < Math.abs(distance(b, from) - l);
        u = pickLow ? low : high;
        positions.push(pickLow ? a : b);
        onCurve++;
        continue;
      }
      beyond = true;
    }
    const offset = sub(end, from);
    const b = dot(tangent, offset);
    const c = lengthSq(offset) - l * l;
    const t = Math.max(0, -b + Math.sqrt(Math.max(0, b * b - c)));
    positions.push(add(end, scale(tangent, t)));
  }
  return [positions, onCurve];
}

function solveCurve(program, state, chain, points, roll, stretch) {
  const n = chain.length;
  const parentJoint = program.joints[chain[0]].parent;
  const parent = parentJoint === null ? IDENTITY_AFFINE : state.model[parentJoint];
  const bones = [];
  for (let i = 0; i + 1 < n; i++) bones.push(length(state.locals[chain[i + 1]].t));
  const chainLength = bones.reduce((a, b) => a + b, 0);
  const finite = points.every((p) => p.every(Number.isFinite)) && roll.every(Number.isFinite);
  let tangent = null;
  if (finite && points.length >= 2 && points.length <= 64 && chainLength > 0 && Number.isFinite(chainLength)) {
    const last = points[points.length - 1];
    for (let k = points.length - 2; k >= 0 && !tangent; k--) tangent = tryNormalize(sub(last, points[k]));
  }
  if (!tangent) {
    // Fallback: the chain keeps its current pose.
    for (const j of chain) program.compose(state, j);
    return;
  }
  let factor = 1;
  if (stretch) {
    const samples = SAMPLES_PER_SPAN * (points.length - Math.min(3, points.length - 1)) * 4;
    let arc = 0, previous = curvePoint(points, 0);
    for (let s = 1; s <= samples; s++) {
      const next = curvePoint(points, s / samples);
      arc += distance(previous, next);
      previous = next;
    }
    let low = 0, high = (1.000001 * arc) / chainLength;
    for (let it = 0; it < 60; it++) {
      const mid = 0.5 * (low + high);
      if (placeOnCurve(points, tangent, bones.map((l) => mid * l))[1] === n) low = mid;
      else high = mid;
    }
    factor = low > 0 ? low : 1;
  }
  const [positions] = placeOnCurve(points, tangent, bones.map((l) => factor * l));
  const parentRotation = parentJoint === null ? IDENTITY_QUAT : rotationOf(parent);
  const locals = state.locals;
  const first = locals[chain[0]];
  first.t = transformPoint(affineInverse(parent), positions[0]);
  let frame = parent;
  for (let i = 0; i + 1 < n; i++) {
    const local = locals[chain[i]], child = locals[chain[i + 1]];
    child.t = scale(child.t, factor);
    const from = tryNormalize(qrotate(local.q, [local.s[0] * child.t[0], local.s[1] * child.t[1], local.s[2] * child.t[2]]));
    const to = tryNormalize(transposeLinear(frame, sub(positions[i + 1], transformPoint(frame, local.t))));
    if (from && to) local.q = qnormalize(qmul(rotationArc(from, to), local.q));
    frame = affineMul(frame, affineTRS(local.t, local.q, local.s), new Array(12));
  }
  let total = 0;
  for (let i = 0; i + 1 < n; i++) total += distance(positions[i], positions[i + 1]);
  let untwisted = parentRotation, twisted = parentRotation, arc = 0;
  for (let i = 0; i < n; i++) {
    const local = locals[chain[i]];
    const modelRotation = qmul(untwisted, local.q);
    const bone = i + 1 < n ? sub(positions[i + 1], positions[i]) : sub(positions[i], positions[i - 1]);
    const r = roll[0] + (roll[1] - roll[0]) * (total > 0 ? arc / total : 0);
    const axis = tryNormalize(bone);
    const turned = axis ? qmul([axis[0] * Math.sin(0.5 * r), axis[1] * Math.sin(0.5 * r), axis[2] * Math.sin(0.5 * r), Math.cos(0.5 * r)], modelRotation) : modelRotation;
    local.q = qnormalize(qmul(qconj(twisted), turned));
    untwisted = modelRotation;
    twisted = turned;
    if (i + 1 < n) arc += length(bone);
  }
  for (const j of chain) program.compose(state, j);
}

// Inertialization (docs/inertialization.md): one channel's offset after a switch is
// x(t) = (x₀ + (v₀ + ω·x₀)·t)·e^(−ωt), ω from the half-life, v₀ clamped into [−ω·x₀, 0].

export const DEFAULT_HALF_LIFE_S = 0.15;
const OMEGA_HALF_LIFE = 1.6783469900166608;

function decay(x0, v0, halfLife) {
  const omega = halfLife > 0 ? OMEGA_HALF_LIFE / halfLife : Infinity;
  const toward = -omega * x0;
  if (!(Number.isFinite(toward) && Number.isFinite(v0))) return { x0, v0: 0, omega };
  const v = x0 >= 0 ? Math.min(Math.max(v0, toward), 0) : Math.min(Math.max(v0, 0), toward);
  return { x0, v0: v, omega };
}

function decayAt(d, t) {
  if (t <= 0) return d.x0;
  if (!Number.isFinite(d.omega)) return 0;
  return (d.x0 + (d.v0 + d.omega * d.x0) * t) * Math.exp(-d.omega * t);
}

/** The rotation vector of a unit quaternion. */
function quatLog(q) {
  const p = q[3] < 0 ? [-q[0], -q[1], -q[2], -q[3]] : q;
  const v = [p[0], p[1], p[2]];
  const s = length(v);
  if (s < 1e-12) return scale(v, 2);
  return scale(v, (2 * Math.atan2(s, p[3])) / s);
}

function valueOffset([old, oldBefore], [now, nowBefore], dt, halfLife) {
  const step = dt > 0 ? dt : Infinity;
  const x0 = sub(old.t, now.t), xb = sub(oldBefore.t, nowBefore.t);
  const r0 = quatLog(qmul(qconj(now.q), old.q)), rb = quatLog(qmul(qconj(nowBefore.q), oldBefore.q));
  return {
    t: [0, 1, 2].map((i) => decay(x0[i], (x0[i] - xb[i]) / step, halfLife)),
    r: [0, 1, 2].map((i) => decay(r0[i], (r0[i] - rb[i]) / step, halfLife)),
  };
}

function applyOffset(offset, t, value) {
  const at = (d) => [decayAt(d[0], t), decayAt(d[1], t), decayAt(d[2], t)];
  return { t: add(value.t, at(offset.t)), q: qmul(value.q, quatExp(at(offset.r))) };
}

/** The player's working state and results, allocated once. */
class State {
  constructor(program) {
    const nj = program.joints.length;
    this.locals = program.joints.map((j) => ({ t: [...j.rest.t], q: [...j.rest.q], s: [...j.rest.s] }));
    this.model = program.joints.map(() => [...IDENTITY_AFFINE]);
    this.values = program.manipulators.map((m) => ({ t: [...m.rest.t], q: [...m.rest.q] }));
    this.controllers = program.sets.map((s) => [...s.rest]);
    this.channels = new Float64Array(program.maxChannels);
    this.jointCount = nj;
  }
}

export class EskProgram {
  constructor(ext, nodeCount) {
    Object.assign(this, compileProgram(ext, nodeCount));
  }

  /** Working buffers for `evaluate`. */
  state() {
    return new State(this);
  }

  /** The input leaving every controller at rest (driven controllers: zero offsets). */
  restInput() {
    return this.sets.map((s) => (s.parent === null ? [...s.rest] : [0, 0, 0]));
  }

  /** Evaluates bank `bank` for `input` (one [x, y, z] per set, in its frame) into `state`. */
  evaluate(bank, input, state) {
    this.evaluateValues(bank, input, state);
    this.solveRig(state);
  }

  /** The cascade of bank `bank` alone, controllers to manipulator values (no rig solve). */
  evaluateValues(bank, input, state) {
    for (let m = 0; m < this.manipulators.length; m++) {
      const rest = this.manipulators[m].rest;
      state.values[m] = { t: rest.t, q: rest.q };
    }
    for (let i = 0; i < this.sets.length; i++) state.controllers[i] = this.sets[i].rest;
    for (const slot of this.banks[bank].order) {
      const set = this.sets[slot];
      const x = set.parent === null ? input[slot] : add(state.controllers[slot], input[slot]);
      state.controllers[slot] = x;
      if (!set.active) continue;
      if (set.rbf) evalRbf(set.rbf, x, state.channels);
      const ch = state.channels;
      if (set.controllers) {
        for (const o of set.controllers) {
          const base = this.sets[o.set].rest;
          const a = o.axes;
          state.controllers[o.set] = [read(a[0], ch, base[0]), read(a[1], ch, base[1]), read(a[2], ch, base[2])];
        }
      } else {
        for (const o of set.pose) {
          const value = state.values[o.manipulator];
          const t = o.translation;
          state.values[o.manipulator] = {
            t: [read(t[0], ch, value.t[0]), read(t[1], ch, value.t[1]), read(t[2], ch, value.t[2])],
            q: readRotationOutput(o.rotation, ch, value.q),
          };
        }
      }
    }
  }

  /** Forward kinematics of joint `j` from its parent's model map. */
  compose(state, j) {
    const local = state.locals[j];
    const parent = this.joints[j].parent;
    const m = affineTRS(local.t, local.q, local.s, state.model[j]);
    if (parent !== null) affineMul(state.model[parent], m, m);
  }

  solveRig(state) {
    for (let j = 0; j < this.joints.length; j++) {
      const rest = this.joints[j].rest, local = state.locals[j];
      local.t = rest.t;
      local.q = rest.q;
      local.s = rest.s;
    }
    for (let m = 0; m < this.manipulators.length; m++) {
      const kind = this.manipulators[m].kind;
      if (kind.type === 'joint') {
        const local = state.locals[kind.joint];
        local.t = state.values[m].t;
        local.q = state.values[m].q;
      }
    }
    for (const j of this.beforeIk) this.compose(state, j);
    for (const h of this.ik) {
      const value = state.values[h.slot];
      const model = state.model;
      if (h.type === 'curve') {
        const points = h.points.map((p) => transformPoint(locatorFrame(model, p.parent, p.modelAxes), state.values[p.manipulator].t));
        solveCurve(this, state, h.chain, points, [value.t[0], value.t[1]], h.stretch);
        for (const j of h.followers) this.compose(state, j);
        continue;
      }
      const spaceRotation = h.space !== null && !h.modelAxes ? rotationOf(model[h.space]) : IDENTITY_QUAT;
      const spaceTranslation = h.space !== null ? translationOf(model[h.space]) : [0, 0, 0];
      const space = affineTRS(spaceTranslation, spaceRotation, [1, 1, 1]);
      let pole = null;
      if (h.pole?.inSpace) pole = transformPoint(space, h.pole.inSpace);
      else if (h.pole) pole = transformPoint(locatorFrame(model, h.pole.parent, h.pole.modelAxes), state.values[h.pole.locator].t);
      const target = transformPoint(space, value.t);
      const endRotation = qmul(spaceRotation, value.q);
      const parentJoint = this.joints[h.chain[0]].parent;
      const parentModel = parentJoint === null ? IDENTITY_AFFINE : model[parentJoint];
      const parentRotation = parentJoint === null ? IDENTITY_QUAT : rotationOf(parentModel);
      const positions = h.restInParent.map((p) => transformPoint(parentModel, p));
      const points = h.chain.length === 3
        ? this.twoBone(positions, target, pole, h.softness)
        : this.chainPoints(positions, target, pole);
      if (points) this.aimChain(state, h.chain, points, parentModel, parentRotation, endRotation);
      else {
        // A zero-length bone: the chain stays as it is, composed from its locals.
        for (const j of h.chain) this.compose(state, j);
      }
      for (const j of h.followers) this.compose(state, j);
    }
  }

  twoBone([a, b, c], target, pole, softness) {
    const upper = distance(a, b), lower = distance(b, c);
    const toTarget = sub(target, a);
    const d = length(toTarget);
    if (upper <= 0 || lower <= 0) return null;
    const reach = softReach(d, Math.abs(upper - lower), upper + lower, softness);
    const aim = tryNormalize(toTarget) ?? tryNormalize(sub(c, a)) ?? [1, 0, 0];
    const hint = pole ? sub(pole, a) : sub(b, a);
    const bend = perpendicularPart(hint, aim) ?? perpendicularPart(sub(b, a), aim) ?? anyOrthonormal(aim);
    const denominator = 2 * upper * reach;
    const oneMinusCos = Math.max(0, ((lower - upper + reach) * (lower + upper - reach)) / denominator);
    const onePlusCos = Math.max(0, ((reach + upper - lower) * (reach + upper + lower)) / denominator);
    const cosUpper = Math.min(1, Math.max(-1, 1 - oneMinusCos));
    const sinUpper = Math.min(1, Math.sqrt(oneMinusCos * onePlusCos));
    const knee = add(a, scale(add(scale(aim, cosUpper), scale(bend, sinUpper)), upper));
    const end = add(a, scale(aim, reach));
    return [a, knee, end];
  }

  chainPoints(positions, target, pole) {
    const n = positions.length;
    const lengths = [];
    for (let i = 0; i < n - 1; i++) lengths.push(distance(positions[i], positions[i + 1]));
    const total = lengths.reduce((x, y) => x + y, 0);
    const root = positions[0];
    const toTarget = sub(target, root);
    if (length(toTarget) >= total) {
      const aim = tryNormalize(toTarget) ?? [1, 0, 0];
      const points = [root];
      for (let i = 0; i < n - 1; i++) points.push(add(points[i], scale(aim, lengths[i])));
      return points;
    }
    const curled = curl(positions, total, target, pole);
    if (curled) return curled;
    const points = positions.map((p) => [...p]);
    fabrik(points, lengths, total, target);
    return points;
  }

  /** Turns each chain joint so its child lands on the next point; orients the end joint. */
  aimChain(state, chain, points, parentModel, parentRotation, endRotation) {
    let parent = parentModel;
    let rotation = parentRotation;
    for (let i = 0; i + 1 < chain.length; i++) {
      const joint = chain[i], child = chain[i + 1];
      const local = state.locals[joint];
      const childLocal = state.locals[child];
      const origin = transformPoint(parent, local.t);
      const from = qrotate(local.q, [local.s[0] * childLocal.t[0], local.s[1] * childLocal.t[1], local.s[2] * childLocal.t[2]]);
      const to = transposeLinear(parent, sub(points[i + 1], origin));
      const arc = arcUnnormalized(from, to, Math.sqrt(lengthSq(from) * lengthSq(to)));
      const q = arc ? qnormalize(qmul(arc, local.q)) : local.q;
      local.q = q;
      const localMap = affineTRS([0, 0, 0], q, local.s);
      const jointModel = affineMul(parent, localMap, state.model[joint]);
      jointModel[9] = origin[0];
      jointModel[10] = origin[1];
      jointModel[11] = origin[2];
      parent = jointModel;
      rotation = qmul(rotation, q);
    }
    const end = chain[chain.length - 1];
    const endLocal = state.locals[end];
    const q = qnormalize(qmul(qconj(rotation), endRotation));
    endLocal.q = q;
    affineMul(parent, affineTRS(endLocal.t, q, endLocal.s), state.model[end]);
  }
}

// ---------------------------------------------------------------------------------------------
// The three.js side: the loader plugin and the player.

/** A GLTFLoader plugin: `loader.register((parser) => new EskRuntimePlugin(parser))`. */
export class EskRuntimePlugin {
  constructor(parser) {
    this.parser = parser;
    this.name = EXTENSION_NAME;
  }

  async afterRoot(gltf) {
    const json = this.parser.json;
    const ext = json.extensions?.[EXTENSION_NAME];
    if (!ext) return;
    try {
      const program = new EskProgram(ext, (json.nodes ?? []).length);
      const nodes = await Promise.all(program.joints.map((j) => this.parser.getDependency('node', j.node)));
      gltf.userData.esk = new EskPlayer(program, nodes);
    } catch (thrown) {
      // The file's baked clips stay usable: a page plays gltf.animations instead. A shape the
      // checks did not foresee (a TypeError inside them) is reported as the extension's.
      const error = thrown instanceof EskFormatError ? thrown : new EskFormatError(ROOT, `malformed (${thrown?.message ?? thrown})`);
      gltf.userData.eskError = error;
      console.warn(`${EXTENSION_NAME}: not used (${error.message}); the baked clips still play`);
    }
  }
}

const toVector3 = (v) => new Vector3(v[0], v[1], v[2]);

/** Poses a loaded scene's joints from the sets' controllers. */
export class EskPlayer {
  constructor(program, nodes) {
    this.program = program;
    this.nodes = nodes;
    this.bank = 0;
    this.input = program.restInput();
    this.state = program.state();
    program.evaluate(0, this.input, this.state);
    this.restState = program.state();
    program.evaluate(0, this.input, this.restState);
    // The last two evaluations shown, for a bank switch's blend.
    this.shown = [null, null];
    this.transition = null;
  }

  /** Every controller: `{ name, set, rest, top, bank }`, `rest` in the scene's space. */
  controllers() {
    return this.program.sets.map((set, slot) => ({
      name: set.controller,
      set: set.name,
      rest: this.#sceneFromFrame(slot, this.restState, set.rest),
      top: set.parent === null,
      bank: this.program.banks[set.bank].name,
    }));
  }

  /** The banks' names; `setBank` picks the one playing (a cut). */
  banks() {
    return this.program.banks.map((b) => b.name);
  }

  /** Switches to another bank. With a half-life (seconds, default 0.15; 0 cuts) the output
   *  blends by inertialization, as esk's bank lane does: the offset from the new bank to what
   *  was shown, and its velocity, decay on a critically damped spring. */
  setBank(nameOrIndex, { halfLife = DEFAULT_HALF_LIFE_S } = {}) {
    const b = typeof nameOrIndex === 'number' ? nameOrIndex : this.banks().indexOf(nameOrIndex);
    if (!(b >= 0 && b < this.program.banks.length)) throw new Error(`no bank ${nameOrIndex}`);
    if (b === this.bank) return;
    const [before, last] = this.shown;
    this.transition = null;
    if (halfLife > 0 && before && last) {
      const scratch = this.program.state();
      this.program.evaluateValues(b, last.input, scratch);
      const newLast = scratch.values.map((v) => ({ t: v.t, q: v.q }));
      this.program.evaluateValues(b, before.input, scratch);
      const newBefore = scratch.values;
      const offsets = last.values.map((old, m) =>
        valueOffset([old, before.values[m]], [newLast[m], newBefore[m]], last.dt, halfLife));
      this.transition = { offsets, t: 0, end: 20 * halfLife };
    }
    this.bank = b;
  }

  /** Moves a controller to `position` (a Vector3 in the scene's space). */
  setController(name, position) {
    const slot = this.#slot(name);
    const local = this.#frameFromScene(slot, this.state, [position.x, position.y, position.z]);
    const set = this.program.sets[slot];
    // A driven controller takes an offset from where its synchronizing set puts it.
    this.input[slot] = set.parent === null ? local : sub(local, sub(this.state.controllers[slot], this.input[slot]));
  }

  /** The controller's current position in the scene's space. */
  controllerPosition(name) {
    const slot = this.#slot(name);
    return this.#sceneFromFrame(slot, this.state, this.state.controllers[slot]);
  }

  /** Sets the raw input of a set, in its frame: absolute for a top set, an offset otherwise. */
  setInput(name, v) {
    this.input[this.#slot(name)] = [v.x ?? v[0], v.y ?? v[1], v.z ?? v[2]];
  }

  /** Evaluates the playing bank without touching the scene. */
  /** Evaluates the playing bank without touching the scene, `dt` seconds after the last
   *  evaluation (a bank switch's blend runs on it). */
  evaluate(dt = 1 / 60) {
    this.program.evaluateValues(this.bank, this.input, this.state);
    const transition = this.transition;
    if (transition) {
      transition.t += dt;
      this.state.values = this.state.values.map((v, m) => applyOffset(transition.offsets[m], transition.t, v));
      if (transition.t > transition.end) this.transition = null;
    }
    this.program.solveRig(this.state);
    this.shown = [this.shown[1], { input: this.input.map((x) => [...x]), values: this.state.values.slice(), dt }];
  }

  /** Evaluates and poses the scene's joints (their translations and rotations). */
  update(dt = 1 / 60) {
    this.evaluate(dt);
    this.nodes.forEach((node, j) => {
      const local = this.state.locals[j];
      node.position.set(local.t[0], local.t[1], local.t[2]);
      node.quaternion.set(local.q[0], local.q[1], local.q[2], local.q[3]);
    });
  }

  /** Joint `j`'s model-space position after the last evaluation (f64, model units). */
  jointModelPosition(j) {
    return translationOf(this.state.model[j]);
  }

  /** The slot of the controller `name` (or of the set of that name). */
  #slot(name) {
    let slot = this.program.sets.findIndex((s) => s.controller === name);
    if (slot < 0) slot = this.program.sets.findIndex((s) => s.name === name);
    if (slot < 0) throw new Error(`no controller named ${JSON.stringify(name)}`);
    return slot;
  }

  /** The scene's map of the skeleton's model space: its root node's parent's world matrix. */
  #sceneFromModel() {
    const parent = this.nodes[0].parent;
    if (!parent) return new Matrix4();
    parent.updateWorldMatrix(true, false);
    return parent.matrixWorld.clone();
  }

  #modelFromFrame(slot, state) {
    const frame = this.program.sets[slot].frame;
    if (frame === null) return IDENTITY_AFFINE;
    const m = state.model[frame];
    return affineTRS(translationOf(m), rotationOf(m), [1, 1, 1]);
  }

  #sceneFromFrame(slot, state, p) {
    return toVector3(transformPoint(this.#modelFromFrame(slot, state), p)).applyMatrix4(this.#sceneFromModel());
  }

  #frameFromScene(slot, state, p) {
    const model = toVector3(p).applyMatrix4(this.#sceneFromModel().invert());
    const m = this.#modelFromFrame(slot, state);
    return transposeLinear(m, sub([model.x, model.y, model.z], translationOf(m)));
  }
}
