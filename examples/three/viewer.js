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

/** GLTFLoader plugin for MOZ_lightmap: the light map on TEXCOORD_1, sRGB, intensity S x pi. */
class MozLightmapPlugin {
  constructor(parser) {
    this.parser = parser;
    this.name = 'MOZ_lightmap';
  }

  extendMaterialParams(materialIndex, params) {
    const def = this.parser.json.materials[materialIndex];
    const ext = def.extensions && def.extensions[this.name];
    if (!ext) return Promise.resolve();
    params.lightMapIntensity = (ext.intensity ?? 1) * Math.PI;
    // `lightbake bake --png-encoding rgbm`: linear RGBA, value = rgb x a x intensity.
    const rgbm = ext.extras?.lightbake_encoding === 'rgbm';
    // assignTexture sets texture.channel from texCoord (1: the light-map UVs) and keeps the
    // glTF convention flipY = false.
    return this.parser
      .assignTexture(params, 'lightMap', { index: ext.index, texCoord: ext.texCoord ?? 1 }, rgbm ? THREE.NoColorSpace : THREE.SRGBColorSpace)
      .then((texture) => {
        if (texture && rgbm) texture.userData.lightbakeRgbm = true;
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
  if (m.lightMap?.userData.lightbakeRgbm) {
    // RGBM: the light map's value is rgb x a (x lightMapIntensity): one changed line of
    // three's light-map chunk.
    out.onBeforeCompile = (shader) => {
      const chunk = THREE.ShaderChunk.lights_fragment_maps.replace(
        'lightMapTexel.rgb * lightMapIntensity', 'lightMapTexel.rgb * lightMapTexel.a * lightMapIntensity');
      shader.fragmentShader = shader.fragmentShader.replace('#include <lights_fragment_maps>', chunk);
    };
    out.customProgramCacheKey = () => 'lightbake-rgbm';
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
