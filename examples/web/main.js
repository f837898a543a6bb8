// The page: `index.html?glb=URL&shader=DIR[&raw=DIR][&compare=1][&orbit=1]` draws the baked
// GLB with the export in DIR (and, given `raw`, a raw export of the same look to time, or
// with `compare=1` to show raw on the left and normalized on the right). By
// default the camera is the export's (the view `gabornorm render` used); `orbit=1` lets the
// mouse turn around the model. `window.gabornorm` is the page's API for scripts (tests).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { loadExport, loadScene, exportCamera } from './gabornorm.js';

const params = new URLSearchParams(location.search);
const canvas = document.getElementById('view');

async function main() {
  const looks = { normalized: await loadExport(params.get('shader')) };
  if (params.get('raw')) looks.raw = await loadExport(params.get('raw'));
  const cam = exportCamera(looks.normalized.manifest);
  const width = Number(params.get('width') || cam.width);
  const height = Number(params.get('height') || cam.height);
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  const compare = Boolean(params.get('compare') && looks.raw);
  renderer.setPixelRatio(1);
  renderer.setSize(compare ? 2 * width : width, height, false);
  canvas.style.width = `${compare ? 2 * width : width}px`;
  canvas.style.height = `${height}px`;
  // The stages write sRGB themselves (flags.y): no conversion of the clear colour either.
  renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  const background = looks.normalized.manifest.background;
  renderer.setClearColor(new THREE.Color().setRGB(...background, THREE.NoColorSpace), 1);
  const scenes = {};
  for (const [name, ex] of Object.entries(looks)) scenes[name] = await loadScene(params.get('glb'), ex);

  // The camera: the export's, or an orbit camera started at the export's eye.
  let view = () => ({ viewProj: cam.viewProj, eye: cam.eye, forward: cam.forward });
  if (params.get('orbit')) {
    const camera = new THREE.PerspectiveCamera(35, width / height, 0.001, 1e6);
    const eye = new THREE.Vector3(cam.eye.x, cam.eye.y, cam.eye.z);
    const centre = new THREE.Box3().setFromObject(scenes.normalized.scene).getCenter(new THREE.Vector3());
    camera.position.copy(eye);
    camera.near = eye.distanceTo(centre) / 100;
    camera.far = eye.distanceTo(centre) * 100;
    camera.updateProjectionMatrix();
    const controls = new OrbitControls(camera, canvas);
    controls.target.copy(centre);
    controls.update();
    view = () => {
      camera.updateMatrixWorld();
      const viewProj = camera.projectionMatrix.clone().multiply(camera.matrixWorldInverse);
      const forward = new THREE.Vector3();
      camera.getWorldDirection(forward);
      return { viewProj, eye: new THREE.Vector4(camera.position.x, camera.position.y, camera.position.z, 1), forward };
    };
    controls.addEventListener('change', () => show());
  }
  const dummy = new THREE.Camera();
  const gl = renderer.getContext();
  function draw(which) {
    const { viewProj, eye, forward } = view();
    for (const m of scenes[which].materials) m.gabornorm.setCamera(viewProj, eye, forward);
    renderer.render(scenes[which].scene, dummy);
  }
  // What the page shows: the normalized look, or raw | normalized side by side.
  function show() {
    if (!compare) return draw('normalized');
    renderer.setScissorTest(true);
    for (const [x, which] of [[0, 'raw'], [width, 'normalized']]) {
      renderer.setViewport(x, 0, width, height);
      renderer.setScissor(x, 0, width, height);
      draw(which);
    }
    renderer.setScissorTest(false);
  }
  window.gabornorm = {
    draw,
    // Median milliseconds of `frames` draws of each look in `which`, each finished (a
    // 1-pixel readback); the looks alternate frame by frame, so that a machine's load
    // drifting during the run weighs on them alike.
    time(which, frames) {
      const pixel = new Uint8Array(4);
      const times = Object.fromEntries(which.map((w) => [w, []]));
      const frame = (w) => {
        const t0 = performance.now();
        draw(w);
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
        return performance.now() - t0;
      };
      for (const w of which) frame(w);
      for (let i = 0; i < frames; i++) for (const w of which) times[w].push(frame(w));
      const median = (t) => t.sort((a, b) => a - b)[Math.floor(t.length / 2)];
      return Object.fromEntries(which.map((w) => [w, median(times[w])]));
    },
    png(which) {
      draw(which);
      return canvas.toDataURL('image/png');
    },
    show,
  };
  show();
  document.title = 'gabornorm ready';
}

main().catch((e) => {
  document.title = `gabornorm error: ${e.message}`;
  console.error(e);
});
