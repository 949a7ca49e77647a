// lightbake's baked glTF in three.js: what a user copies into an app.
//
// A baked material carries `MOZ_lightmap` = {index: T, texCoord: 1, intensity: S}: texture T is
// an sRGB PNG of the light map divided by S, and a light-map texel is irradiance / pi (so that a
// diffuse surface's outgoing radiance is baseColor x texel + emission). three.js (r155 and on)
// treats `material.lightMap x lightMapIntensity` as irradiance and divides by pi in its
// Lambertian BRDF, so the intensity it needs is S x pi: copying S across would render every
// scene pi times too dark.
//
// Materials become `MeshLambertMaterial` (diffuse only: no specular lobe, which the light map
// does not describe), and the scene holds no lights: light maps and emission are all there is.
// Output is sRGB without tone mapping, as `lightbake render --out X.png` writes it.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { EXRLoader } from 'three/addons/loaders/EXRLoader.js';

// Directional light maps (`lightbake bake --directional sh|dominant`): a primitive's
// `extras.lightbake.directional` = {mode, planes} names float EXRs beside the page. The page
// (MOZ_lightmap) is the irradiance for the vertex normal; these re-light it for the
// normal-mapped one, as lightbake's own renderers do (crates/solver/src/directional.rs):
// E(n') = E(n_v) R(n') / R(n_v).
const RELIGHT_GLSL = `
uniform sampler2D lbPlane0;
uniform sampler2D lbPlane1;
uniform sampler2D lbPlane2;
uniform sampler2D lbPlane3;
uniform int lbMode;
float lbShResponse(float a, vec3 b, vec3 n, vec3 m) {
  if (!(a > 0.0)) return 0.0;
  float lb = length(b);
  if (lb > 2.0 * a) b *= 2.0 * a / lb;
  float q = 8.0 * a - 2.0 * dot(b, n);
  float disc = max(q * q - 12.0 * (4.0 * a * a - dot(b, b)), 0.0);
  float h = clamp((q - sqrt(disc)) / 6.0, 0.0, a);
  float u = a - h;
  vec3 dir = b - h * n;
  float sun = (u > 1e-7 * a && dot(dir, dir) > 0.0) ? 4.0 * u * max(dot(m, normalize(dir)), 0.0) : 0.0;
  return h * (1.0 + dot(m, n)) + sun;
}
vec3 lbRelight(vec3 base, vec2 uv, vec3 n, vec3 m) {
  if (lbMode == 1) {
    vec3 a = texture2D(lbPlane0, uv).rgb, bx = texture2D(lbPlane1, uv).rgb, by = texture2D(lbPlane2, uv).rgb, bz = texture2D(lbPlane3, uv).rgb;
    vec3 outv = base;
    for (int c = 0; c < 3; c++) {
      vec3 b = vec3(bx[c], by[c], bz[c]);
      float num = lbShResponse(a[c], b, n, m), den = lbShResponse(a[c], b, n, n);
      if (den > 1e-6 * max(abs(a[c]), 1e-30)) outv[c] = base[c] * num / den;
    }
    return outv;
  }
  if (lbMode == 2) {
    vec3 v = texture2D(lbPlane0, uv).rgb;
    float s = min(length(v), 1.0);
    float ambient = 0.5 * (1.0 + dot(m, n));
    if (s <= 0.0) return base * ambient;
    vec3 d = v / length(v);
    return base * ((1.0 - s) * ambient + s * max(dot(m, d), 0.0) / max(dot(n, d), 1e-3));
  }
  return base;
}
`;

/** Loads a directional plane: linear half-float RGBA, rows flipped to the glTF convention
 * (EXRLoader stores the bottom row first; glTF's v = 0 is the image's top row). */
async function loadPlane(url) {
  const t = await new EXRLoader().loadAsync(url);
  const { width, height, data } = t.image;
  const row = width * 4;
  const flipped = new data.constructor(data.length);
  for (let y = 0; y < height; y++) flipped.set(data.subarray(y * row, (y + 1) * row), (height - 1 - y) * row);
  t.image.data = flipped;
  t.flipY = false;
  t.colorSpace = THREE.NoColorSpace;
  t.minFilter = THREE.LinearFilter;
  t.magFilter = THREE.LinearFilter;
  t.generateMipmaps = false;
  t.needsUpdate = true;
  return t;
}

/** GLTFLoader plugin for MOZ_lightmap: the light map on TEXCOORD_1, sRGB, intensity S x pi. */
class MozLightmapPlugin {
  constructor(parser) {
    this.parser = parser;
    this.name = 'MOZ_lightmap';
  }

  extendMaterialParams(materialIndex, params) {
    const json = this.parser.json;
    const def = json.materials[materialIndex];
    const ext = def.extensions && def.extensions[this.name];
    if (!ext) return Promise.resolve();
    // Each baked material belongs to one page: its primitives' extras name its planes.
    const prim = (json.meshes || []).flatMap((m) => m.primitives).find((p) => p.material === materialIndex && p.extras?.lightbake?.directional);
    const dir = prim?.extras.lightbake.directional;
    const planes = dir ? Promise.all(dir.planes.map((u) => loadPlane(THREE.LoaderUtils.resolveURL(u, this.parser.options.path)))) : Promise.resolve(null);
    params.lightMapIntensity = (ext.intensity ?? 1) * Math.PI;
    // `lightbake bake --png-encoding rgbm`: linear RGBA, value = rgb x a x intensity.
    const rgbm = ext.extras?.lightbake_encoding === 'rgbm';
    // assignTexture sets texture.channel from texCoord (1: the light-map UVs) and keeps the
    // glTF convention flipY = false.
    return Promise.all([
      this.parser.assignTexture(params, 'lightMap', { index: ext.index, texCoord: ext.texCoord ?? 1 }, rgbm ? THREE.NoColorSpace : THREE.SRGBColorSpace),
      planes,
    ]).then(([texture, pl]) => {
      if (texture && rgbm) texture.userData.lightbakeRgbm = true;
      if (texture && pl) texture.userData.lightbakeDirectional = { mode: dir.mode === 'sh' ? 1 : 2, planes: pl };
    });
  }
}

/** The same surface as a Lambertian material: base colour (and its texture, alpha and side),
 * light map, emission. */
function toLambert(m) {
  const out = new THREE.MeshLambertMaterial({
    name: m.name,
    color: m.color,
    map: m.map,
    lightMap: m.lightMap,
    lightMapIntensity: m.lightMapIntensity,
    emissive: m.emissive,
    emissiveMap: m.emissiveMap,
    emissiveIntensity: m.emissiveIntensity,
    transparent: m.transparent,
    opacity: m.opacity,
    alphaTest: m.alphaTest,
    side: m.side,
    depthWrite: m.depthWrite,
    vertexColors: m.vertexColors,
  });
  const rgbm = !!m.lightMap?.userData.lightbakeRgbm;
  const dir = m.lightMap?.userData.lightbakeDirectional;
  if (dir) {
    // The bumps are lit from the directional planes: the normal map is needed (GLTFLoader
    // has set its scale and glTF's green-channel convention already).
    out.normalMap = m.normalMap;
    out.normalScale = m.normalScale;
    // No mipmaps on the normal map: the re-lighting is not linear in the normal, so a
    // mipmapped (averaged, flattened) normal lights a distant bumpy wall differently from the
    // mean of its bumps' light, which is what lightbake render's supersampling shows (4% on
    // textured's wall in 8x8 blocks with mipmaps, measured by tests/browser.rs). The price is
    // shimmer where bumps are smaller than a pixel.
    if (out.normalMap) {
      out.normalMap.minFilter = THREE.LinearFilter;
      out.normalMap.generateMipmaps = false;
      out.normalMap.needsUpdate = true;
    }
  }
  if (rgbm || dir) {
    out.onBeforeCompile = (shader) => {
      let chunk = THREE.ShaderChunk.lights_fragment_maps;
      // RGBM: the light map's value is rgb x a (x lightMapIntensity): one changed line of
      // three's light-map chunk.
      if (rgbm) chunk = chunk.replace('lightMapTexel.rgb * lightMapIntensity', 'lightMapTexel.rgb * lightMapTexel.a * lightMapIntensity');
      if (dir) {
        // World-space normals: the vertex normal (before the normal map) and the mapped one.
        chunk = chunk.replace('irradiance += lightMapIrradiance;',
          'irradiance += lbRelight(lightMapIrradiance, vLightMapUv, normalize(inverseTransformDirection(nonPerturbedNormal, viewMatrix)), normalize(inverseTransformDirection(normal, viewMatrix)));');
        shader.uniforms.lbMode = { value: dir.mode };
        for (let k = 0; k < 4; k++) shader.uniforms['lbPlane' + k] = { value: dir.planes[Math.min(k, dir.planes.length - 1)] };
        shader.fragmentShader = shader.fragmentShader.replace('void main() {', RELIGHT_GLSL + 'void main() {');
      }
      shader.fragmentShader = shader.fragmentShader.replace('#include <lights_fragment_maps>', chunk);
    };
    out.customProgramCacheKey = () => `lightbake-${rgbm ? 'rgbm' : 'srgb'}-${dir ? dir.mode : 0}`;
  }
  return out;
}

async function main() {
  const q = new URLSearchParams(location.search);
  const url = q.get('gltf') || 'baked.gltf';
  const width = parseInt(q.get('width') || '512', 10);
  const height = parseInt(q.get('height') || '512', 10);
  // `aa=0` turns multisampling off (one point sample per pixel), which the browser test
  // compares with `lightbake render --clamp-samples`.
  const antialias = q.get('aa') !== '0';

  // A logarithmic depth buffer: scenes put emitters a fraction of a millimetre under the
  // ceiling they hang from (the Cornell box's lamp: 0.1 mm), which a standard depth buffer
  // with the glTF camera's near plane cannot tell apart.
  const renderer = new THREE.WebGLRenderer({ antialias, preserveDrawingBuffer: true, logarithmicDepthBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width, height);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  renderer.toneMapping = THREE.NoToneMapping;
  document.body.appendChild(renderer.domElement);

  const loader = new GLTFLoader();
  loader.register((parser) => new MozLightmapPlugin(parser));
  const gltf = await loader.loadAsync(url);
  const scene = new THREE.Scene(); // gltf.scene is a Group: only a Scene draws a background
  scene.add(gltf.scene);
  // The light maps hold all the light: the glTF's own punctual lights (KHR_lights_punctual,
  // which GLTFLoader adds) would light the scene a second time.
  const lights = [];
  scene.traverse((o) => {
    if (o.isMesh) o.material = Array.isArray(o.material) ? o.material.map(toLambert) : toLambert(o.material);
    if (o.isLight) lights.push(o);
  });
  lights.forEach((l) => l.removeFromParent());
  // The constant sky the bake used (lightbake records it in the scene's extras), as the
  // background, in linear radiance like everything else.
  const sky = gltf.parser.json.scenes?.[gltf.parser.json.scene ?? 0]?.extras?.sky_radiance;
  if (sky) scene.background = new THREE.Color().setRGB(sky[0], sky[1], sky[2], THREE.LinearSRGBColorSpace);

  const camera = gltf.cameras[0];
  if (!camera) throw new Error('the glTF has no camera');
  camera.aspect = width / height;
  camera.updateProjectionMatrix();
  scene.updateMatrixWorld(true);

  renderer.render(scene, camera);
  // One more frame after the GPU has every texture, then say so.
  await new Promise((r) => requestAnimationFrame(r));
  renderer.render(scene, camera);
  await new Promise((r) => requestAnimationFrame(r));
  document.title = 'ready';
}

main().catch((e) => {
  console.error(e);
  document.title = 'error: ' + (e && e.message ? e.message : String(e));
});
