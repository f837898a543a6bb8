// gabornorm in three.js: a baked GLB (`gabornorm bake ... --shader glsl-es`) drawn with the
// exported GLSL ES 3.00 stages, which evaluate gabornorm's procedural surface noise per
// fragment and divide it by the interpolated `_CONTRAST` (the normalization), then apply the
// LUT. Everything the stages need is named in the export's gabornorm.json: the attributes by
// location, the uniform blocks, the data texture and the LUT.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const text = async (url) => {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.text();
};
const bytes = async (url) => {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.arrayBuffer();
};

/** The export in folder `dir`: its manifest, stages, data texture and LUT. */
export async function loadExport(dir) {
  const manifest = JSON.parse(await text(`${dir}/gabornorm.json`));
  if (manifest.target !== 'glsl-es') throw new Error(`${dir}: a ${manifest.target} export; three.js needs --shader glsl-es`);
  const stage = (name) => manifest.stages.find((s) => s.stage === name).file;
  // three.js writes its own `#version 300 es` (glslVersion: GLSL3).
  const strip = (src) => src.replace(/^#version 300 es\s*/, '');
  const [vertex, fragment] = (await Promise.all([text(`${dir}/${stage('vertex')}`), text(`${dir}/${stage('fragment')}`)])).map(strip);
  const resource = (wgsl) => manifest.resources.find((r) => r.wgsl === wgsl);

  const dataInfo = resource('gabor_data');
  const data = new THREE.DataTexture(new Uint32Array(await bytes(`${dir}/${dataInfo.file}`)),
    dataInfo.width, dataInfo.height, THREE.RGBAIntegerFormat, THREE.UnsignedIntType);
  data.internalFormat = 'RGBA32UI';
  data.minFilter = data.magFilter = THREE.NearestFilter;
  data.generateMipmaps = false;
  data.flipY = false;
  data.needsUpdate = true;

  const lutInfo = resource('lut_texture');
  const lut = await new THREE.TextureLoader().loadAsync(`${dir}/${lutInfo.file}`);
  // The texels are sRGB-encoded colours the shader decodes after filtering: no decoding here.
  lut.colorSpace = THREE.NoColorSpace;
  lut.flipY = false;
  lut.minFilter = lut.magFilter = THREE.LinearFilter;
  lut.wrapS = lut.wrapT = THREE.ClampToEdgeWrapping;
  lut.generateMipmaps = false;
  lut.needsUpdate = true;
  return { manifest, vertex, fragment, data, lut, dataInfo, lutInfo };
}

/** The ExportFrame members, in the manifest's (std140 = WGSL) order, as three.js values. */
function frameUniforms(manifest) {
  return manifest.resources.find((r) => r.wgsl === 'export_frame').members
    .slice().sort((a, b) => a.offset - b.offset)
    .map((m) => [m.name, new THREE.Uniform(m.type.startsWith('mat4') ? new THREE.Matrix4() : new THREE.Vector4())]);
}

/**
 * A material for `mesh` (its geometry's attributes are bound by the export's names) drawing
 * the export `ex`. Each frame, `material.gabornorm.setCamera(viewProj, eye, forward)`:
 * `viewProj` (Matrix4, world to clip, OpenGL depth), `eye` (Vector4: xyz, w 1 perspective,
 * 0 orthographic), `forward` (Vector3, the viewing direction).
 */
export function gabornormMaterial(ex, mesh) {
  const m = ex.manifest;
  const blocks = m.resources.find((r) => r.wgsl === 'export_frame').glsl_blocks;
  const groups = blocks.map((b) => {
    const group = new THREE.UniformsGroup();
    group.setName(b.block);
    const members = frameUniforms(m);
    for (const [, u] of members) group.add(u);
    group.members = Object.fromEntries(members);
    return group;
  });
  const uniforms = {};
  uniforms[ex.dataInfo.glsl] = { value: ex.data };
  uniforms[ex.lutInfo.glsl] = { value: ex.lut };
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: ex.vertex,
    fragmentShader: ex.fragment,
    uniforms,
    side: THREE.DoubleSide,
  });
  material.uniformsGroups = groups;
  // Attributes: the file's, under the stage's names; a constant where the file has none.
  const geometry = mesh.geometry;
  material.defaultAttributeValues = {};
  for (const a of m.attributes) {
    const source = geometry.getAttribute(a.three);
    if (source) geometry.setAttribute(a.glsl, source);
    else material.defaultAttributeValues[a.glsl] = a.default;
  }
  const set = (name, value) => { for (const g of groups) g.members[name].value.copy(value); };
  const f = m.frame;
  set('noise_frame', new THREE.Vector4(...f.noise_frame));
  set('light', new THREE.Vector4(...f.light));
  // flags.y = 1: the canvas does not encode sRGB, the stage does.
  set('flags', new THREE.Vector4(f.flags[0], 1, 0, 0));
  const normalMatrix = new THREE.Matrix4();
  material.gabornorm = {
    // Per frame: the camera, and the mesh's current world matrix (it may have moved).
    setCamera(viewProj, eye, forward) {
      mesh.updateWorldMatrix(true, false);
      set('model', mesh.matrixWorld);
      set('normal_matrix', normalMatrix.copy(mesh.matrixWorld).invert().transpose());
      set('view_proj', viewProj);
      set('eye', eye);
      set('forward', new THREE.Vector4(forward.x, forward.y, forward.z, f.forward_w));
      for (const g of groups) g.needsUpdate = true;
    },
  };
  return material;
}

/** Loads `glbUrl` and gives every mesh the export's material. */
export async function loadScene(glbUrl, ex) {
  const gltf = await new GLTFLoader().loadAsync(glbUrl);
  const scene = gltf.scene;
  scene.updateMatrixWorld(true);
  const materials = [];
  scene.traverse((o) => {
    if (o.isMesh) {
      o.material = gabornormMaterial(ex, o);
      o.frustumCulled = false;
      materials.push(o.material);
    }
  });
  return { scene, materials };
}

/** The export's camera (the one `gabornorm render` uses): view-projection, eye, forward. */
export function exportCamera(manifest) {
  const c = manifest.camera;
  return {
    width: c.width,
    height: c.height,
    viewProj: new THREE.Matrix4().fromArray(c.view_proj_minus_one_to_one),
    eye: new THREE.Vector4(...c.eye),
    forward: new THREE.Vector3(...c.forward),
  };
}
