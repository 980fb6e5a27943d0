// The example page: a character baked by esk with its live sets (`esk demo iguana --out
// iguana.glb --runtime`), its top controllers as handles to drag with the mouse, and a button
// that switches between the live sets and the baked clip. `?file=URL` picks the file.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { EskRuntimePlugin } from '../esk-runtime.js';

const file = new URLSearchParams(location.search).get('file') ?? 'iguana.glb';
const status = document.getElementById('status');
const modeButton = document.getElementById('mode');

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(innerWidth, innerHeight);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1d2126);
scene.add(new THREE.HemisphereLight(0xe8eef5, 0x3a3228, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(2, 4, 3);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(40, innerWidth / innerHeight, 0.01, 100);

const loader = new GLTFLoader();
loader.register((parser) => new EskRuntimePlugin(parser));
const gltf = await loader.loadAsync(file);
scene.add(gltf.scene);
const esk = gltf.userData.esk;
const mixer = new THREE.AnimationMixer(gltf.scene);
const clip = gltf.animations[0];
const action = clip ? mixer.clipAction(clip) : null;

const size = new THREE.Box3().setFromObject(gltf.scene).getSize(new THREE.Vector3()).length();
const grid = new THREE.GridHelper(size * 3, 30, 0x4a535c, 0x30373e);
scene.add(grid);

// Handles for the top controllers of the playing bank.
const handles = [];
if (esk) {
  const colours = [0xf2a33a, 0x4fb3e8, 0x8ed16f, 0xe86fa8, 0xc3a6ff, 0xffe066];
  esk.controllers().filter((c) => c.top && c.bank === esk.banks()[esk.bank]).forEach((c, i) => {
    const mesh = new THREE.Mesh(
      new THREE.SphereGeometry(0.022 * size, 20, 14),
      new THREE.MeshBasicMaterial({ color: colours[i % colours.length], depthTest: false, transparent: true, opacity: 0.9 }),
    );
    mesh.renderOrder = 10;
    mesh.userData.controller = c.name;
    scene.add(mesh);
    handles.push(mesh);
  });
}

// Frame the character and its handles.
function frame() {
  const box = new THREE.Box3().setFromObject(gltf.scene);
  for (const h of handles) box.expandByPoint(h.position);
  const extent = box.getSize(new THREE.Vector3()).length();
  const centre = box.getCenter(new THREE.Vector3());
  camera.position.copy(centre).add(new THREE.Vector3(0.5, 0.5, 0.8).multiplyScalar(1.1 * extent));
  camera.lookAt(centre);
  grid.position.y = box.min.y;
}
let live = Boolean(esk);
function setMode(toLive) {
  live = toLive && Boolean(esk);
  modeButton.textContent = live ? 'Live sets' : 'Baked clip';
  handles.forEach((h) => { h.visible = live; });
  if (action) {
    if (live) action.stop();
    else action.reset().play();
  }
}
modeButton.addEventListener('click', () => setMode(!live));
status.textContent = esk
  ? `${file}: ${handles.length} controllers to drag, ${esk.banks().length} bank(s)`
  : `${file}: no live sets (${gltf.userData.eskError?.message ?? 'no extension'}); playing the baked clip`;
setMode(live);
if (esk) {
  esk.update();
  for (const h of handles) h.position.copy(esk.controllerPosition(h.userData.controller));
}
frame();

// Dragging: a handle moves in the plane through it facing the camera.
const raycaster = new THREE.Raycaster();
const pointer = new THREE.Vector2();
const plane = new THREE.Plane();
let dragged = null;
function ray(event) {
  pointer.set((event.clientX / innerWidth) * 2 - 1, -(event.clientY / innerHeight) * 2 + 1);
  raycaster.setFromCamera(pointer, camera);
}
renderer.domElement.addEventListener('pointerdown', (event) => {
  if (!live) return;
  ray(event);
  const hit = raycaster.intersectObjects(handles, false)[0];
  if (!hit) return;
  dragged = hit.object;
  plane.setFromNormalAndCoplanarPoint(camera.getWorldDirection(new THREE.Vector3()), dragged.position);
  renderer.domElement.setPointerCapture(event.pointerId);
});
renderer.domElement.addEventListener('pointermove', (event) => {
  if (!dragged) return;
  ray(event);
  const point = raycaster.ray.intersectPlane(plane, new THREE.Vector3());
  if (point) esk.setController(dragged.userData.controller, point);
});
renderer.domElement.addEventListener('pointerup', () => { dragged = null; });
addEventListener('resize', () => {
  camera.aspect = innerWidth / innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(innerWidth, innerHeight);
});

const clock = new THREE.Clock();
function render() {
  const dt = clock.getDelta();
  if (live) {
    esk.update();
    for (const h of handles) h.position.copy(esk.controllerPosition(h.userData.controller));
  } else mixer.update(dt);
  renderer.render(scene, camera);
}
renderer.setAnimationLoop(render);

// For the browser test: where a handle is on screen, and the character's pixels alone.
function characterPixels() {
  const shown = handles.map((h) => h.visible);
  handles.forEach((h) => { h.visible = false; });
  renderer.render(scene, camera);
  const gl = renderer.getContext();
  const pixels = new Uint8Array(gl.drawingBufferWidth * gl.drawingBufferHeight * 4);
  gl.readPixels(0, 0, gl.drawingBufferWidth, gl.drawingBufferHeight, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  handles.forEach((h, i) => { h.visible = shown[i]; });
  return pixels;
}
window.eskExample = {
  live: () => live,
  handles: () => handles.map((h) => h.userData.controller),
  screenPosition(name) {
    const h = handles.find((x) => x.userData.controller === name);
    const p = h.position.clone().project(camera);
    return { x: ((p.x + 1) / 2) * innerWidth, y: ((1 - p.y) / 2) * innerHeight };
  },
  /** Remembers the character's pixels (handles hidden). */
  snapshot() {
    this.before = characterPixels();
  },
  /** How many pixels of the character differ from the snapshot. */
  changedPixels() {
    const now = characterPixels();
    let changed = 0;
    for (let i = 0; i < now.length; i += 4) {
      if (now[i] !== this.before[i] || now[i + 1] !== this.before[i + 1] || now[i + 2] !== this.before[i + 2]) changed++;
    }
    return changed;
  },
};
window.eskReady = true;
