// Opens a bake's report.html through `lumatlas view` in headless Chromium (the system's, driven
// by puppeteer-core), loads each scene of the live view in X_ITE and writes what it saw:
//   OUT/page.png           the top of the report, as a user first sees it (1280×1100)
//   OUT/live_<scene>.png   the live view's canvas per scene, once the picture is still
//   OUT/result.json        { console: [errors], scenes: [{ file, state, viewpoints }] }
// It exits 0 once it has written them; judging them is scripts/check_browser.py's job, so that
// a broken bake can be shown to fail there.
// Usage: node scripts/report_browser.mjs LUMATLAS OUTDIR OUT
// Environment: BROWSER_PREFIX (where puppeteer-core is installed), CHROMIUM (default
// /usr/bin/chromium).
import { spawn } from "node:child_process";
import { mkdirSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { join, resolve } from "node:path";
import { createInterface } from "node:readline";

const [lumatlas, outdir, out] = process.argv.slice(2);
if (!out) {
  console.error("usage: node scripts/report_browser.mjs LUMATLAS OUTDIR OUT");
  process.exit(2);
}
const require = createRequire(resolve(process.env.BROWSER_PREFIX, "node_modules", "x.js"));
const puppeteer = require("puppeteer-core");
mkdirSync(out, { recursive: true });

// The server prints "OUTDIR: http://127.0.0.1:PORT/report.html (Ctrl-C to stop)".
const server = spawn(lumatlas, ["view", outdir], { stdio: ["ignore", "pipe", "inherit"] });
const url = await new Promise((resolve, reject) => {
  server.on("exit", code => reject(new Error(`lumatlas view exited with ${code}`)));
  createInterface({ input: server.stdout }).once("line", line => {
    const found = line.match(/https?:\/\/\S+/);
    found ? resolve(found[0]) : reject(new Error(`no URL in: ${line}`));
  });
});

const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  // No GPU here: WebGL runs on SwiftShader, which Chromium only allows when asked.
  args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"],
});
const result = { url, console: [], scenes: [] };
try {
  const page = await browser.newPage();
  page.on("console", m => {
    if (m.type() === "error") result.console.push(m.text());
  });
  page.on("pageerror", e => result.console.push(`page error: ${e.message}`));
  page.on("response", r => {
    if (r.status() >= 400) result.console.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  page.on("requestfailed", r => result.console.push(`request failed: ${r.url()}`));
  await page.setViewport({ width: 1280, height: 1100 });
  await page.goto(url, { waitUntil: "domcontentloaded", timeout: 60000 });
  const files = await page.$eval("#live", l => JSON.parse(l.dataset.scenes).map(s => s.file));
  for (const [i, file] of files.entries()) {
    if (i > 0) {
      await page.waitForSelector(`#live-scenes button[data-file="${file}"]`);
      await page.click(`#live-scenes button[data-file="${file}"]`);
    }
    await page.waitForFunction(
      f => {
        const live = document.getElementById("live");
        return live.dataset.scene === f && /^(loaded|failed)$/.test(live.dataset.state);
      },
      { timeout: 120000 },
      file,
    );
    const scene = await page.$eval("#live", l => ({ file: l.dataset.scene, state: l.dataset.state }));
    scene.viewpoints = await page.$$eval("#live-views option", o => o.map(x => x.textContent));
    // Textures arrive after the scene, and a new viewpoint is flown to: wait until two
    // pictures a second apart are the same.
    const canvas = await page.$("#live-canvas");
    const still = async () => {
      let last = null;
      for (let k = 0; k < 30; k++) {
        await new Promise(r => setTimeout(r, 1000));
        const shot = Buffer.from(await canvas.screenshot());
        if (last && shot.equals(last)) break;
        last = shot;
      }
      return last;
    };
    const stem = `live_${file.replace(/[^A-Za-z0-9]/g, "_")}`;
    writeFileSync(join(out, `${stem}.png`), await still());
    scene.picture = `${stem}.png`;
    // The list's last viewpoint, then back to the first (the default) for what follows.
    if (scene.viewpoints.length > 1) {
      await page.select("#live-views", String(scene.viewpoints.length - 1));
      writeFileSync(join(out, `${stem}_last.png`), await still());
      scene.last_picture = `${stem}_last.png`;
      await page.select("#live-views", "0");
      await still();
    }
    const box = await canvas.boundingBox();
    scene.size = [Math.round(box.width), Math.round(box.height)];
    result.scenes.push(scene);
    if (i === 0) {
      await page.evaluate(() => window.scrollTo(0, 0));
      await page.screenshot({ path: join(out, "page.png") });
    }
  }
} finally {
  await browser.close();
  server.kill();
}
writeFileSync(join(out, "result.json"), JSON.stringify(result, null, 2));
