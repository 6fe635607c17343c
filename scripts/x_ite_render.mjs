// Renders a VRML file in X_ITE (the vendored copy the report's live view uses, assets/x_ite/)
// in headless Chromium (the system's, driven by puppeteer-core), from the file's first
// Viewpoint, at WIDTHxHEIGHT CSS pixels and a device pixel ratio of 1, once the picture is
// still (textures load after the scene). The X_ITE counterpart of scripts/render_vrml.sh, for
// scripts/mip_bleed.sh --browser x_ite.
// Usage: node scripts/x_ite_render.mjs DIR FILE OUT.png WIDTHxHEIGHT
// Environment: BROWSER_PREFIX (puppeteer-core), CHROMIUM (default /usr/bin/chromium).
import { createReadStream, existsSync, statSync, writeFileSync } from "node:fs";
import { createServer } from "node:http";
import { createRequire } from "node:module";
import { dirname, extname, join, normalize, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const [dir, file, out, size] = process.argv.slice(2);
const match = /^(\d+)x(\d+)$/.exec(size || "");
if (!match) {
  console.error("usage: node scripts/x_ite_render.mjs DIR FILE OUT.png WIDTHxHEIGHT");
  process.exit(2);
}
const [width, height] = [Number(match[1]), Number(match[2])];
const here = dirname(fileURLToPath(import.meta.url));
const require = createRequire(resolve(process.env.BROWSER_PREFIX, "node_modules", "x.js"));
const puppeteer = require("puppeteer-core");

const page = `<!doctype html><html><head><meta charset="utf-8"><link rel="icon" href="data:,">
<link rel="stylesheet" href="/_x_ite/x_ite.css"><script src="/_x_ite/x_ite.min.js"></script>
</head><body style="margin:0">
<x3d-canvas splashScreen="false" notifications="false" contextMenu="false" timings="false"
  style="display:block;width:${width}px;height:${height}px"></x3d-canvas>
<script>
(async () => {
  try {
    const browser = X3D.getBrowser(document.querySelector("x3d-canvas"));
    await browser.loadURL(new X3D.MFString(${JSON.stringify("/scene/" + file)}));
    window.state = "loaded";
  } catch (e) {
    window.state = "failed: " + e;
  }
})();
</script></body></html>`;

const roots = { "/scene/": dir, "/_x_ite/": join(here, "..", "assets", "x_ite") };
const types = { ".js": "text/javascript", ".css": "text/css", ".png": "image/png",
  ".wrl": "model/vrml", ".svg": "image/svg+xml", ".woff2": "font/woff2",
  ".wasm": "application/wasm" };
const server = createServer((request, response) => {
  const path = decodeURIComponent(new URL(request.url, "http://x").pathname);
  if (path === "/") {
    response.writeHead(200, { "content-type": "text/html" });
    return response.end(page);
  }
  for (const [prefix, root] of Object.entries(roots)) {
    if (!path.startsWith(prefix)) continue;
    const f = normalize(join(root, path.slice(prefix.length)));
    if (f.startsWith(resolve(root)) && existsSync(f) && statSync(f).isFile()) {
      response.writeHead(200, { "content-type": types[extname(f)] || "application/octet-stream" });
      return createReadStream(f).pipe(response);
    }
  }
  response.writeHead(404);
  response.end();
});
await new Promise(r => server.listen(0, "127.0.0.1", r));
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  // No GPU here: WebGL runs on SwiftShader, which Chromium only allows when asked.
  args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"],
});
let status = 0;
try {
  const tab = await browser.newPage();
  const errors = [];
  tab.on("pageerror", e => errors.push(e.message));
  tab.on("response", r => r.status() >= 400 && errors.push(`HTTP ${r.status()}: ${r.url()}`));
  await tab.setViewport({ width, height, deviceScaleFactor: 1 });
  await tab.goto(`http://127.0.0.1:${server.address().port}/`, { waitUntil: "load" });
  await tab.waitForFunction(() => window.state, { timeout: 120000 });
  const state = await tab.evaluate(() => window.state);
  if (state !== "loaded" || errors.length) {
    console.error(`x_ite_render: ${file}: ${state}; ${errors.join("; ")}`);
    status = 1;
  } else {
    const canvas = await tab.$("x3d-canvas");
    let last = null;
    for (let k = 0; k < 30; k++) {
      await new Promise(r => setTimeout(r, 1000));
      const shot = Buffer.from(await canvas.screenshot());
      if (last && shot.equals(last)) break;
      last = shot;
    }
    writeFileSync(out, last);
  }
} finally {
  await browser.close();
  server.close();
}
process.exit(status);
