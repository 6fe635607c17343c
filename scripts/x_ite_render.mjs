// Renders a VRML file in X_ITE (the vendored copy the report's live view uses, assets/x_ite/)
// in headless Chromium (the system's, driven by puppeteer-core), from the file's first
// Viewpoint, at WIDTHxHEIGHT CSS pixels and a device pixel ratio of 1, once the picture is
// still (textures load after the scene). The X_ITE counterpart of scripts/render_vrml.sh, for
// scripts/mip_bleed.sh --browser x_ite.
// Usage: node scripts/x_ite_render.mjs DIR FILE OUT.png WIDTHxHEIGHT
// Environment: BROWSER_PREFIX (puppeteer-core), CHROMIUM (default /usr/bin/chromium).
import { writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { launchChromium, servePage } from "./page_server.mjs";

const [dir, file, out, size] = process.argv.slice(2);
const match = /^(\d+)x(\d+)$/.exec(size || "");
if (!match) {
  console.error("usage: node scripts/x_ite_render.mjs DIR FILE OUT.png WIDTHxHEIGHT");
  process.exit(2);
}
const [width, height] = [Number(match[1]), Number(match[2])];
const here = dirname(fileURLToPath(import.meta.url));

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
const { base, server } = await servePage(page, roots);
const browser = await launchChromium();
let status = 0;
try {
  const tab = await browser.newPage();
  const errors = [];
  tab.on("pageerror", e => errors.push(e.message));
  tab.on("response", r => r.status() >= 400 && errors.push(`HTTP ${r.status()}: ${r.url()}`));
  await tab.setViewport({ width, height, deviceScaleFactor: 1 });
  await tab.goto(`${base}/`, { waitUntil: "load" });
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
