// What the suite's Chromium scripts share (threejs_lightmap.mjs, threejs_ktx2.mjs,
// x_ite_render.mjs): a local HTTP server for one page and some folders, and the system's
// Chromium, headless, through puppeteer-core.
import { createReadStream, existsSync, statSync } from "node:fs";
import { createServer } from "node:http";
import { createRequire } from "node:module";
import { extname, join, normalize, resolve } from "node:path";

const TYPES = { ".js": "text/javascript", ".css": "text/css", ".png": "image/png",
  ".gltf": "model/gltf+json", ".bin": "application/octet-stream", ".glb": "model/gltf-binary",
  ".ktx2": "image/ktx2", ".wasm": "application/wasm", ".wrl": "model/vrml",
  ".svg": "image/svg+xml", ".woff2": "font/woff2" };

// Serves `page` (HTML) at "/" and, under each prefix of `roots` ("/three/": a folder), the
// folder's files (nothing outside it) on 127.0.0.1, any free port. Resolves to { base, server }.
export async function servePage(page, roots) {
  const server = createServer((request, response) => {
    const path = decodeURIComponent(new URL(request.url, "http://x").pathname);
    if (path === "/") {
      response.writeHead(200, { "content-type": "text/html" });
      return response.end(page);
    }
    for (const [prefix, root] of Object.entries(roots)) {
      if (!path.startsWith(prefix)) continue;
      const file = normalize(join(root, path.slice(prefix.length)));
      if (file.startsWith(resolve(root)) && existsSync(file) && statSync(file).isFile()) {
        response.writeHead(200, { "content-type": TYPES[extname(file)] || "application/octet-stream" });
        return createReadStream(file).pipe(response);
      }
    }
    response.writeHead(404);
    response.end();
  });
  await new Promise(r => server.listen(0, "127.0.0.1", r));
  return { base: `http://127.0.0.1:${server.address().port}`, server };
}

// The system's Chromium (CHROMIUM, default /usr/bin/chromium), headless, through the
// puppeteer-core installed in BROWSER_PREFIX.
export async function launchChromium() {
  const require = createRequire(resolve(process.env.BROWSER_PREFIX, "node_modules", "x.js"));
  const puppeteer = require("puppeteer-core");
  return puppeteer.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    headless: true,
    // No GPU here: WebGL runs on SwiftShader, which Chromium only allows when asked.
    args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"],
  });
}
