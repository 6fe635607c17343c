// Driver for the Khronos glTF-Validator (npm package `gltf-validator`).
// Usually run via scripts/validate_gltf.sh, which installs the package into
// <repo>/.tools/node and passes its location in GLTF_VALIDATOR_PREFIX.
//
// Usage: node validate_gltf.mjs [--max-warnings K] FILE [FILE...]
// Exit status: 0 = all files clean, 1 = errors (or too many warnings),
//              2 = usage error, missing file or unreadable/undetectable asset.

import { createRequire } from 'node:module';
import { readFile, stat } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const MAX_SHOWN = 20;
const SEVERITY = ['ERROR', 'WARNING', 'INFO', 'HINT'];

const here = path.dirname(fileURLToPath(import.meta.url));
const prefix = process.env.GLTF_VALIDATOR_PREFIX || path.join(here, '..', '.tools', 'node');
let validator;
try {
  validator = createRequire(path.join(prefix, 'package.json'))('gltf-validator');
} catch (e) {
  console.error(`validate_gltf: cannot load gltf-validator from ${prefix} (run scripts/validate_gltf.sh to install it): ${e.message}`);
  process.exit(2);
}

function usage(msg) {
  if (msg) console.error(`validate_gltf: ${msg}`);
  console.error('usage: validate_gltf [--max-warnings K] FILE [FILE...]');
  process.exit(2);
}

const args = process.argv.slice(2);
let maxWarnings = null;
const files = [];
for (let i = 0; i < args.length; i++) {
  const a = args[i];
  if (files.length === 0 && (a === '--max-warnings' || a.startsWith('--max-warnings='))) {
    const v = a.includes('=') ? a.slice(a.indexOf('=') + 1) : args[++i];
    if (v === undefined || !/^\d+$/.test(v)) usage(`--max-warnings needs a non-negative integer, got '${v ?? ''}'`);
    maxWarnings = Number(v);
  } else if (files.length === 0 && a === '--') {
    files.push(...args.slice(i + 1));
    break;
  } else if (files.length === 0 && a.startsWith('-') && a !== '-') {
    usage(`unknown option '${a}'`);
  } else {
    files.push(a);
  }
}
if (files.length === 0) usage('no input files');

// Check all files up front so a typo fails fast and clearly.
let missing = false;
for (const f of files) {
  try {
    if (!(await stat(f)).isFile()) { console.error(`validate_gltf: ${f}: not a regular file`); missing = true; }
  } catch {
    console.error(`validate_gltf: ${f}: no such file`);
    missing = true;
  }
}
if (missing) process.exit(2);

// The JSON pointers ("/images/N") of the images a texture's KHR_texture_basisu names with
// mimeType image/ktx2, in a .gltf or .glb file whose extensionsUsed lists the extension.
async function ktx2ImagesOf(file) {
  const out = new Set();
  let json;
  try {
    const bytes = await readFile(file);
    if (bytes.length >= 20 && bytes.toString('latin1', 0, 4) === 'glTF') {
      const length = bytes.readUInt32LE(12);
      json = JSON.parse(bytes.toString('utf8', 20, 20 + length));
    } else {
      json = JSON.parse(bytes.toString('utf8'));
    }
  } catch {
    return out;
  }
  if (!(json.extensionsUsed || []).includes('KHR_texture_basisu')) return out;
  for (const t of json.textures || []) {
    const source = t.extensions?.KHR_texture_basisu?.source;
    if (Number.isInteger(source) && json.images?.[source]?.mimeType === 'image/ktx2') {
      out.add(`/images/${source}`);
    }
  }
  return out;
}

let status = 0;
for (const file of files) {
  const full = path.resolve(file);
  const dir = path.dirname(full);
  let report;
  try {
    const data = new Uint8Array(await readFile(full));
    report = await validator.validateBytes(data, {
      uri: path.basename(full),
      maxIssues: 0, // unlimited, so the counts are exact; we truncate the listing ourselves
      writeTimestamp: false,
      externalResourceFunction: async (uri) => {
        // Relative URIs (buffers, images) are resolved against the asset's directory.
        const p = path.resolve(dir, decodeURIComponent(uri));
        try {
          return new Uint8Array(await readFile(p));
        } catch (e) {
          throw `${uri}: ${e.code === 'ENOENT' ? 'file not found' : e.message}`;
        }
      },
    });
  } catch (e) {
    console.log(`${file}: validation failed: ${e && e.message ? e.message : e}`);
    status = Math.max(status, 2);
    continue;
  }

  const is = report.issues;
  // This validator (2.0.0-dev.3.10, the newest on npm) does not know KHR_texture_basisu: an
  // image of mimeType image/ktx2 that the extension names gets VALUE_NOT_IN_LIST on its
  // mimeType and IMAGE_UNRECOGNIZED_FORMAT. Those two, on those images only, are counted apart
  // and not as warnings; the KTX2 files themselves are checked by tests/ktx2_output.rs (and
  // by the Khronos `ktx validate` where one is installed: scripts/check_ktx2.sh).
  const ktx2Images = await ktx2ImagesOf(full);
  const unknownKtx2 = (m) =>
    (m.code === 'VALUE_NOT_IN_LIST' || m.code === 'IMAGE_UNRECOGNIZED_FORMAT') &&
    ktx2Images.has((m.pointer || '').replace(/\/mimeType$/, ''));
  const excused = is.messages.filter((m) => m.severity === 1 && unknownKtx2(m)).length;
  const warnings = is.numWarnings - excused;
  console.log(`${file}: ${is.numErrors} errors, ${warnings} warnings, ${is.numInfos} infos` +
    (excused ? ` (and ${excused} on KTX2 images, which this validator cannot read)` : ''));
  const shown = is.messages.filter((m) => m.severity === 0 || (m.severity === 1 && !unknownKtx2(m)));
  for (const m of shown.slice(0, MAX_SHOWN)) {
    const where = m.pointer ? ` ${m.pointer}` : (m.offset !== undefined ? ` @${m.offset}` : '');
    console.log(`  ${SEVERITY[m.severity]} ${m.code}${where}: ${m.message}`);
  }
  if (shown.length > MAX_SHOWN) console.log(`  ... ${shown.length - MAX_SHOWN} more errors/warnings not shown`);

  if (is.numErrors > 0) {
    status = Math.max(status, 1);
  } else if (maxWarnings !== null && warnings > maxWarnings) {
    console.log(`  too many warnings: ${warnings} > --max-warnings ${maxWarnings}`);
    status = Math.max(status, 1);
  }
}
process.exit(status);
