// A three.js GLTFLoader plugin for MOZ_lightmap, written as Mozilla Hubs' is (the texture at
// `index` as `material.lightMap`, linear, on the UV set `texCoord`, `lightMapIntensity =
// intensity`, times π on unlit materials since three.js r139 divides lightmaps by π there too),
// and reading lumatlas's shared-exponent lightmaps: a texture with LUMATLAS_texture_rgbe
// `{ "source": image }` has, at that image, an RGBA PNG of RGBE texels (t = m × 2^(E − 136),
// E = 0 black; README, "Lightmap convention"), which becomes a half-float texture of t. The PNG
// is decoded here, not by the browser, which would premultiply the exponent as alpha.
//
//   import { MozLightmapPlugin } from "./moz_lightmap.js";
//   loader.register(parser => new MozLightmapPlugin(parser, THREE));
//
// `THREE` is the three.js module the loader belongs to (passed in, so that this file needs no
// import map of its own).
export class MozLightmapPlugin {
  constructor(parser, THREE) {
    this.parser = parser;
    this.THREE = THREE;
    this.name = "MOZ_lightmap";
  }

  // loadMaterial, as Hubs does: the loader fires no extendMaterialParams for unlit materials.
  loadMaterial(materialIndex) {
    const parser = this.parser;
    const definition = parser.json.materials[materialIndex];
    const extension = definition.extensions && definition.extensions[this.name];
    if (!extension) return null;
    return Promise.all([parser.loadMaterial(materialIndex), this.lightMap(extension.index)]).then(
      ([material, lightMap]) => {
        lightMap.channel = extension.texCoord !== undefined ? extension.texCoord : 1;
        material.lightMap = lightMap;
        material.lightMapIntensity = extension.intensity !== undefined ? extension.intensity : 1;
        if (material.isMeshBasicMaterial) material.lightMapIntensity *= Math.PI;
        material.needsUpdate = true;
        return material;
      },
    );
  }

  // The texture at `textureIndex`: its RGBE twin as a half-float texture where it has one,
  // else the texture as the loader makes it (the 8-bit linear lightmap).
  async lightMap(textureIndex) {
    const { parser, THREE } = this;
    const texture = parser.json.textures[textureIndex];
    const twin = texture.extensions && texture.extensions.LUMATLAS_texture_rgbe;
    if (!twin) return parser.getDependency("texture", textureIndex);
    const image = parser.json.images[twin.source];
    let bytes;
    if (image.bufferView !== undefined) {
      bytes = new Uint8Array(await parser.getDependency("bufferView", image.bufferView));
    } else {
      const url = THREE.LoaderUtils.resolveURL(decodeURI(image.uri), parser.options.path);
      const response = await fetch(url);
      if (!response.ok) throw new Error(`LUMATLAS_texture_rgbe: ${url}: HTTP ${response.status}`);
      bytes = new Uint8Array(await response.arrayBuffer());
    }
    const { width, height, samples } = await decodeRgba8Png(bytes);
    const half = new Uint16Array(width * height * 4);
    for (let i = 0; i < width * height; i++) {
      const e = samples[4 * i + 3];
      const scale = e === 0 ? 0 : 2 ** (e - 136);
      for (let c = 0; c < 3; c++) half[4 * i + c] = THREE.DataUtils.toHalfFloat(samples[4 * i + c] * scale);
      half[4 * i + 3] = THREE.DataUtils.toHalfFloat(1);
    }
    const map = new THREE.DataTexture(half, width, height, THREE.RGBAFormat, THREE.HalfFloatType);
    // glTF's first row is the top of the image (v = 0), as the loader's own textures have it.
    map.flipY = false;
    const sampler = (parser.json.samplers || [])[texture.sampler] || {};
    const wrap = { 33071: THREE.ClampToEdgeWrapping, 33648: THREE.MirroredRepeatWrapping };
    map.wrapS = wrap[sampler.wrapS] || THREE.RepeatWrapping;
    map.wrapT = wrap[sampler.wrapT] || THREE.RepeatWrapping;
    map.magFilter = sampler.magFilter === 9728 ? THREE.NearestFilter : THREE.LinearFilter;
    // As Hubs does for its RGBE textures: no mipmaps (filtered shared exponents smear).
    map.minFilter = sampler.minFilter === 9728 ? THREE.NearestFilter : THREE.LinearFilter;
    map.generateMipmaps = false;
    map.needsUpdate = true;
    return map;
  }
}

// An 8-bit RGBA PNG (not interlaced) as { width, height, samples: Uint8Array }, its bytes as
// stored.
export async function decodeRgba8Png(bytes) {
  const signature = [137, 80, 78, 71, 13, 10, 26, 10];
  if (bytes.length < 33 || signature.some((b, i) => bytes[i] !== b)) throw new Error("not a PNG");
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const width = view.getUint32(16);
  const height = view.getUint32(20);
  const [depth, colorType, , , interlace] = bytes.subarray(24, 29);
  if (depth !== 8 || colorType !== 6 || interlace !== 0) {
    throw new Error(`PNG: depth ${depth}, colour type ${colorType}, interlace ${interlace}: not 8-bit RGBA`);
  }
  const data = [];
  for (let at = 8; at + 8 <= bytes.length; ) {
    const length = view.getUint32(at);
    const type = String.fromCharCode(...bytes.subarray(at + 4, at + 8));
    if (type === "IDAT") data.push(bytes.subarray(at + 8, at + 8 + length));
    if (type === "IEND") break;
    at += 12 + length;
  }
  // The image data is one zlib stream ("deflate" in the Compression Streams API).
  const stream = new Blob(data).stream().pipeThrough(new DecompressionStream("deflate"));
  const raw = new Uint8Array(await new Response(stream).arrayBuffer());
  const bpp = 4;
  const stride = width * bpp;
  if (raw.length < height * (stride + 1)) throw new Error("PNG: image data too short");
  const samples = new Uint8Array(height * stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = y * stride;
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? samples[row + x - bpp] : 0;
      const b = y > 0 ? samples[row - stride + x] : 0;
      const c = x >= bpp && y > 0 ? samples[row - stride + x - bpp] : 0;
      let predictor = 0;
      if (filter === 1) predictor = a;
      else if (filter === 2) predictor = b;
      else if (filter === 3) predictor = (a + b) >> 1;
      else if (filter === 4) {
        const p = a + b - c;
        const [pa, pb, pc] = [Math.abs(p - a), Math.abs(p - b), Math.abs(p - c)];
        predictor = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      } else if (filter !== 0) throw new Error(`PNG: unknown filter ${filter}`);
      samples[row + x] = (line[x] + predictor) & 255;
    }
  }
  return { width, height, samples };
}
