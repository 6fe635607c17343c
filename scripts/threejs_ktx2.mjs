// Renders a PNG bake and a KTX2 bake (--texture-format ktx2-*) of one scene in three.js, as a
// user's viewer would: headless Chromium (the system's, driven by puppeteer-core), GLTFLoader
// with three's own KTX2Loader and Basis transcoder (examples/jsm/libs/basis, shipped in the npm
// package), no lights, no tone mapping, sRGB output, 1024×768, from each camera of the scene.
// It writes into OUT:
//   png_K.png, ktx2_K.png   the two bakes from camera K (the PNG's mipmaps built by three)
//   result.json             { three, console: [errors], cameras: [names],
//                             textures: [{ compressed, format, levels, width, height }] of the
//                             KTX2 bake's atlases as three holds them }
// Judging them is scripts/check_ktx2_render.py's job.
// Usage: node scripts/threejs_ktx2.mjs PNG_OUTDIR KTX2_OUTDIR OUT
// Environment: BROWSER_PREFIX (puppeteer-core), THREE_PREFIX (three), CHROMIUM.
import { existsSync, mkdirSync, writeFileSync } from "node:fs";
import { join, resolve } from "node:path";
import { launchChromium, servePage } from "./page_server.mjs";

const [pngDir, ktx2Dir, out] = process.argv.slice(2);
if (!out) {
  console.error("usage: node scripts/threejs_ktx2.mjs PNG_OUTDIR KTX2_OUTDIR OUT");
  process.exit(2);
}
const threeDir = resolve(process.env.THREE_PREFIX, "node_modules", "three");
mkdirSync(out, { recursive: true });
const WIDTH = 1024;
const HEIGHT = 768;

const page = `<!doctype html><html><head><meta charset="utf-8"><link rel="icon" href="data:,">
<script type="importmap">{ "imports": { "three": "/three/build/three.module.js",
  "three/addons/": "/three/examples/jsm/" } }</script></head>
<body style="margin:0"><script type="module">
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { KTX2Loader } from "three/addons/loaders/KTX2Loader.js";
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(${WIDTH}, ${HEIGHT});
renderer.setClearColor(0x000000, 1);
document.body.appendChild(renderer.domElement);
const ktx2 = new KTX2Loader().setTranscoderPath("/three/examples/jsm/libs/basis/")
  .detectSupport(renderer);
const loader = new GLTFLoader().setKTX2Loader(ktx2);
const loaded = {};
const names = {};
for (const [k, v] of Object.entries(THREE)) {
  if (typeof v === "number" && /_Format$/.test(k)) names[v] ||= k;
}
window.three = THREE.REVISION;
// The PNG bake with the mipmaps three builds itself (box filters, across charts past the
// layout's safe levels), so that both pictures are filtered alike: the KTX2 bake's glTF asks
// for its own chain (LINEAR_MIPMAP_LINEAR), the PNG bake's for none.
function mipmapped(scene) {
  scene.traverse(node => {
    const map = node.isMesh && node.material.map;
    if (map && !map.isCompressedTexture && !map.generateMipmaps) {
      map.generateMipmaps = true;
      map.minFilter = THREE.LinearMipmapLinearFilter;
      map.needsUpdate = true;
    }
  });
}
window.render = async (url, camera) => {
  const gltf = await (loaded[url] ||= loader.loadAsync(url));
  const scene = gltf.scene;
  mipmapped(scene);
  const view = gltf.cameras[camera];
  view.aspect = ${WIDTH} / ${HEIGHT};
  view.updateProjectionMatrix();
  scene.updateMatrixWorld(true);
  renderer.render(scene, view);
  const textures = new Map();
  scene.traverse(node => {
    const map = node.isMesh && node.material.map;
    if (map && !textures.has(map.uuid)) {
      textures.set(map.uuid, { compressed: !!map.isCompressedTexture,
        format: names[map.format] || map.format, levels: (map.mipmaps || []).length,
        width: map.image.width, height: map.image.height });
    }
  });
  return { png: renderer.domElement.toDataURL("image/png"),
    cameras: gltf.cameras.map(c => c.name), textures: [...textures.values()] };
};
window.ready = true;
</script></body></html>`;

// Everything the page asks for, from the two bakes, three.js and the plugin's folder.
const roots = { "/png/": pngDir, "/ktx2/": ktx2Dir, "/three/": threeDir };
const { base, server } = await servePage(page, roots);
const browser = await launchChromium();
const result = { console: [], cameras: [], textures: [] };
try {
  const tab = await browser.newPage();
  tab.on("console", m => {
    if (m.type() === "error" || m.type() === "warn") result.console.push(m.text());
  });
  tab.on("pageerror", e => result.console.push(`page error: ${e.message}`));
  tab.on("response", r => {
    if (r.status() >= 400) result.console.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  await tab.setViewport({ width: WIDTH, height: HEIGHT });
  await tab.goto(`${base}/`, { waitUntil: "load", timeout: 60000 });
  await tab.waitForFunction(() => window.ready === true, { timeout: 60000 });
  result.three = await tab.evaluate(() => window.three);
  const save = (name, dataUrl) =>
    writeFileSync(join(out, name), Buffer.from(dataUrl.split(",")[1], "base64"));
  const render = (url, camera) => tab.evaluate((u, c) => window.render(u, c), url, camera);
  const scene = dir => (existsSync(join(dir, "scene.glb")) ? "scene.glb" : "scene.gltf");
  const png = `/png/${scene(pngDir)}`;
  const ktx2 = `/ktx2/${scene(ktx2Dir)}`;
  const first = await render(png, 0);
  result.cameras = first.cameras;
  for (let k = 0; k < first.cameras.length; k++) {
    save(`png_${k}.png`, (await render(png, k)).png);
    const shown = await render(ktx2, k);
    save(`ktx2_${k}.png`, shown.png);
    result.textures = shown.textures;
  }
} finally {
  writeFileSync(join(out, "result.json"), JSON.stringify(result, null, 1));
  await browser.close();
  server.close();
}
