// Loading a .glb in Node through three's GLTFLoader with the plugin (no DOM needed for files
// without textures).
import { readFileSync } from 'node:fs';
import Ajv2020 from 'ajv/dist/2020.js';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { EskRuntimePlugin } from '../esk-runtime.js';

const schemaPath = new URL('../../../docs/runtime/ESK_spatial_keyframes.schema.json', import.meta.url);
/** The extension's JSON Schema (docs/runtime), compiled. */
export const validate = new Ajv2020({ allErrors: true }).compile(JSON.parse(readFileSync(schemaPath, 'utf8')));

export function loadGlb(bytes) {
  const loader = new GLTFLoader();
  loader.register((parser) => new EskRuntimePlugin(parser));
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject));
}

export const loadGlbFile = (path) => loadGlb(readFileSync(path));

/** The JSON chunk of a .glb. */
export function glbJson(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const length = view.getUint32(12, true);
  return JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + length)));
}

/** `bytes` with its JSON chunk replaced by `json` (the binary chunk kept). */
export function withJson(bytes, json) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const length = view.getUint32(12, true);
  const bin = bytes.subarray(20 + length);
  let text = new TextEncoder().encode(JSON.stringify(json));
  const padded = new Uint8Array(Math.ceil(text.length / 4) * 4).fill(0x20);
  padded.set(text);
  text = padded;
  const out = new Uint8Array(20 + text.length + bin.length);
  const o = new DataView(out.buffer);
  out.set([0x67, 0x6c, 0x54, 0x46]);
  o.setUint32(4, 2, true);
  o.setUint32(8, out.length, true);
  o.setUint32(12, text.length, true);
  o.setUint32(16, 0x4e4f534a, true);
  out.set(text, 20);
  out.set(bin, 20 + text.length);
  return out;
}
