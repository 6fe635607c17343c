// Renders a room's unlit bake and its lightmap bake in three.js, as a user's viewer would:
// headless Chromium (the system's, driven by puppeteer-core), GLTFLoader with our MOZ_lightmap
// plugin (scripts/threejs/moz_lightmap.js), no lights, no tone mapping, sRGB output, 1024×768,
// from each camera of the scene. It writes what it saw into OUT:
//   unlit_K.png              the unlit bake from camera K (KHR_materials_unlit, as loaded)
//   lightmap_K_lambert.png   the lightmap bake, its materials made MeshLambertMaterial
//   lightmap_K_standard.png  the lightmap bake as loaded (MeshStandardMaterial)
//   mask_K.png               the lightmap bake's surfaces: white where a material has no base
//                            colour texture, red where it has one, black where nothing is
//   result.json              { three, console: [errors], cameras: [names] }
// Judging them is scripts/check_three.py's job, so that a banding bake can be shown to fail.
// Usage: node scripts/threejs_lightmap.mjs UNLIT_OUTDIR LIGHTMAP_OUTDIR OUT
// Environment: BROWSER_PREFIX (puppeteer-core), THREE_PREFIX (three), CHROMIUM.
import { existsSync, mkdirSync, writeFileSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { launchChromium, servePage } from "./page_server.mjs";

const [unlitDir, lightmapDir, out] = process.argv.slice(2);
if (!out) {
  console.error("usage: node scripts/threejs_lightmap.mjs UNLIT_OUTDIR LIGHTMAP_OUTDIR OUT");
  process.exit(2);
}
const here = dirname(fileURLToPath(import.meta.url));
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
import { MozLightmapPlugin } from "/plugin/moz_lightmap.js";
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(${WIDTH}, ${HEIGHT});
renderer.setClearColor(0x000000, 1);
document.body.appendChild(renderer.domElement);
const loader = new GLTFLoader();
loader.register(parser => new MozLightmapPlugin(parser, THREE));
const loaded = {};
// Each material of the scene, replaced by what make(material) returns.
function remake(scene, make) {
  scene.traverse(node => {
    if (node.isMesh) node.material = make(node.material);
  });
}
window.three = THREE.REVISION;
window.render = async (url, look, camera) => {
  const gltf = await (loaded[url] ||= loader.loadAsync(url));
  const scene = gltf.scene;
  const originals = new Map();
  scene.traverse(node => node.isMesh && originals.set(node, node.material));
  if (look === "lambert") {
    remake(scene, m => new THREE.MeshLambertMaterial({ color: m.color, map: m.map,
      lightMap: m.lightMap, lightMapIntensity: m.lightMapIntensity, side: m.side }));
  } else if (look === "mask") {
    remake(scene, m => new THREE.MeshBasicMaterial({ color: m.map ? 0xff0000 : 0xffffff,
      side: m.side }));
  }
  const view = gltf.cameras[camera];
  view.aspect = ${WIDTH} / ${HEIGHT};
  view.updateProjectionMatrix();
  scene.updateMatrixWorld(true);
  renderer.render(scene, view);
  const png = renderer.domElement.toDataURL("image/png");
  for (const [node, material] of originals) node.material = material;
  return { png, cameras: gltf.cameras.map(c => c.name) };
};
window.ready = true;
</script></body></html>`;

// Everything the page asks for, from the two bakes, three.js and the plugin's folder.
const roots = { "/unlit/": unlitDir, "/lightmap/": lightmapDir, "/three/": threeDir,
  "/plugin/": join(here, "threejs") };
const { base, server } = await servePage(page, roots);
const browser = await launchChromium();
const result = { console: [], cameras: [] };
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
  const render = (url, look, camera) =>
    tab.evaluate((u, l, c) => window.render(u, l, c), url, look, camera);
  const scene = dir => (existsSync(join(dir, "scene.glb")) ? "scene.glb" : "scene.gltf");
  const unlit = `/unlit/${scene(unlitDir)}`;
  const lightmap = `/lightmap/${scene(lightmapDir)}`;
  const first = await render(unlit, "as loaded", 0);
  result.cameras = first.cameras;
  for (let k = 0; k < first.cameras.length; k++) {
    save(`unlit_${k}.png`, (await render(unlit, "as loaded", k)).png);
    save(`lightmap_${k}_lambert.png`, (await render(lightmap, "lambert", k)).png);
    save(`lightmap_${k}_standard.png`, (await render(lightmap, "as loaded", k)).png);
    save(`mask_${k}.png`, (await render(lightmap, "mask", k)).png);
  }
} finally {
  writeFileSync(join(out, "result.json"), JSON.stringify(result, null, 1));
  await browser.close();
  server.close();
}
