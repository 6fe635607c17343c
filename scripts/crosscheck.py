#!/usr/bin/env python3
"""Cross-check a lumatlas bake with tools we did not write (issue 6).

Usage: "$(scripts/python_env.sh)" scripts/crosscheck.py INPUT OUTDIR [--selftest] [options]
  INPUT: the .glb/.gltf that was baked; OUTDIR: what `lumatlas bake INPUT -o OUTDIR` wrote in the
  default unlit glTF mode (scene.gltf + scene.bin, scene.wrl, atlas_NN.png, report.json).

Checks, each printed on its own line as PASS or FAIL:
1. structure: trimesh loads OUTDIR/scene.gltf; its triangle count is report.json
   `triangles_out`, every UV is inside [0, 1], Pillow opens every image at a power-of-two size.
2. input|baked: pyrender (OSMesa, offscreen) renders, from cameras inside the scene, the INPUT
   unlit with per-vertex colours (the tone-mapped quantity at each vertex) and the baked glTF as
   trimesh reads it, unlit (RenderFlags.FLAT: the atlas texels are shown as they are). Image PSNR
   per view over the pixels both cover, and the fraction of pixels only one covers.
3. texture-domain: the bake's error measured again from the INPUT and the written files alone,
   on what is written: at 1,000,000 area-uniform points of the OUTPUT triangles of scene.gltf
   (trimesh's sampler, fixed seed), a bilinear clamp-to-edge lookup of the 8-bit atlas at the
   UV interpolated on the output triangle, against the exact tone-mapped quantity at the
   matching INPUT point: the closest point of the input surface among triangles facing the same
   way. Must agree with report.json error.psnr within 0.3 dB.
4. gltf|vrml: view3dscene (scripts/render_vrml.sh, under xvfb-run) renders scene.wrl from the
   same cameras (wrappers OUTDIR/crosscheck/view_K.wrl: a Viewpoint, then an Inline of
   ../scene.wrl); image PSNR against pyrender's render of the glTF.
Side-by-side PNGs (left | right | difference heat map) go to OUTDIR/crosscheck/. The thresholds
and how they were chosen are below.

--selftest runs the checks on OUTDIR, then on corrupted copies of it in a temporary folder
(VRML t not flipped; glTF u shifted by one texel; a wrong atlas bound), each in a fresh process,
and fails unless every corrupted copy makes crosscheck exit non-zero.

Exit status: 0 every check passes, 1 a check failed, 2 bad usage or an output it cannot check.
Needs PYOPENGL_PLATFORM=osmesa (set here unless already set) and Debian's libosmesa6.
"""
import argparse
import base64
import io
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))

# --------------------------------------------------------------------------------------------
# Thresholds, from what was measured on samples/room.glb and samples/cornell.glb baked with the
# defaults (480x360 renders, the four views below; --selftest reproduces the broken numbers).
# --------------------------------------------------------------------------------------------

# Check 2, the INPUT with per-vertex colours against the baked glTF. Per-vertex colours cannot
# show texture detail (a vertex samples the base colour texture at one point and Gouraud
# shading blends in between: the Cornell floor's tiles come out as blurred blobs, the room's
# bricks as streaks) nor anything smaller than a triangle (sharp shadow edges), so the two
# images differ wherever there is texture. Good bakes: 35.4-41.6 dB on the room's views,
# 30.7-51.3 dB on the Cornell box's (the lowest is its floor seen from above). A wrong atlas
# bound: 10.2-14.9 dB. The bar sits between, 8.7 dB under the worst good view and 7 dB over the
# worst broken one. (samples/gallery.glb, run by scripts/test.sh since 2026-12-15, has more
# texture and curved detail per pixel: 24.4-35.2 dB on its views, the lowest from above; its
# margin over the bar is the smallest, 2.4 dB.)
MIN_PSNR_INPUT_VS_BAKED = 22.0
# Check 4, the same atlases through two renderers (pyrender on OSMesa, view3dscene on Xvfb's
# GLX: both Mesa, so texture filtering agrees closely). Good bakes: 75.4-84.3 dB on the room,
# 45.9-56.7 dB on the Cornell box (a few silhouette and edge pixels, where the VRML's 0.1 mm
# coordinates move an edge across a pixel centre, carry all of the difference). The VRML's t not
# flipped: 7.9-18.0 dB; a wrong atlas bound in the glTF: 7.9-14.9 dB. The bar is 16 dB under
# the worst good view and 12 dB over the worst broken one. (A glTF UV shift of one texel gives
# 47-52 dB here: check 3 is the one that catches that, by 6.6-9.9 dB.) The gallery: 54.0-61.9 dB.
MIN_PSNR_GLTF_VS_VRML = 30.0
# Checks 2 and 4: fraction of pixels that one render covers and the other does not (geometry
# missing, culled from the wrong side, or misplaced); measured at most 0.17 % (silhouettes).
MAX_COVERAGE_MISMATCH = 0.01
# Check 3: the bar for the agreement with report.json error.psnr, dB. Both numbers are estimates
# from points, and texel-scale detail and a thin tail of large errors at shadow and chart edges
# carry much of the squared error, so they scatter. Over seeds, on the default bakes: lumatlas's
# 1,000,000 stratified points by 0.023 dB (room) and 0.043 dB (Cornell box), ours (1,000,000
# independent points) by 0.065 and 0.028 dB (6 seeds; the delta-method sigma printed below says
# 0.04 and 0.08), and the means agree: room 50.800 and 50.800 dB, Cornell box 55.169 and
# 55.173 dB. At the default seeds: room +0.08 dB (+0.07 at --simplify-error 0.01), Cornell box
# +0.08 dB (+0.08). A one-texel UV shift: -6.6 and -9.9 dB. The gallery (curved charts,
# simplified, so the output lies off the input; textures finer than the atlas), 2026-12-15:
# -0.06 dB at the default seed (-0.01 and -0.03 at seeds 1 and 2), where lumatlas's former
# reference (the input point with the same chart-plane coordinates, not the nearest one) read
# 0.61 dB better than this check. With --quantity illuminance the gallery's squared error is
# a tail (its ten worst points, inside the lamp fixtures, carry 43 % of it at the default seed)
# and this figure scatters by 2 dB over seeds (51.4-53.4; 53.6 at 4,000,000 points): no bar
# holds there at 1,000,000 points.
MAX_PSNR_DISAGREEMENT_DB = 0.3
# Check 3: fraction of points on the output for which no input triangle facing the same way is
# found within the tolerance (the output mesh must lie on the input surface).
MAX_UNLOCATED = 0.001
# Check 3: points located per batch (bounds memory).
CHUNK = 100_000

# --------------------------------------------------------------------------------------------
# glTF reading (our own, minimal, independent of lumatlas)
# --------------------------------------------------------------------------------------------

COMPONENT = {
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
REPEAT, CLAMP, MIRROR = 10497, 33071, 33648


class CheckError(Exception):
    """A failed check with its message."""


class Gltf:
    """A .gltf or .glb file: JSON, buffers, accessors, images, node transforms."""

    def __init__(self, path):
        self.path = path
        self.dir = os.path.dirname(os.path.abspath(path))
        data = open(path, "rb").read()
        binary = None
        if data[:4] == b"glTF":
            length = struct.unpack_from("<I", data, 8)[0]
            offset = 12
            doc = None
            while offset < length:
                chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
                chunk = data[offset + 8 : offset + 8 + chunk_length]
                if chunk_type == 0x4E4F534A:
                    doc = json.loads(chunk)
                elif chunk_type == 0x004E4942:
                    binary = chunk
                offset += 8 + chunk_length
        else:
            doc = json.loads(data)
        self.doc = doc
        self.buffers = []
        for buffer in doc.get("buffers", []):
            uri = buffer.get("uri")
            if uri is None:
                self.buffers.append(binary)
            else:
                self.buffers.append(self._uri(uri))

    def _uri(self, uri):
        if uri.startswith("data:"):
            return base64.b64decode(uri.split(",", 1)[1])
        return open(os.path.join(self.dir, uri), "rb").read()

    def view(self, index):
        v = self.doc["bufferViews"][index]
        start = v.get("byteOffset", 0)
        return self.buffers[v["buffer"]][start : start + v["byteLength"]]

    def accessor(self, index):
        a = self.doc["accessors"][index]
        if "sparse" in a:
            raise CheckError(f"accessor {index}: sparse accessors are not supported here")
        dtype = np.dtype(COMPONENT[a["componentType"]]).newbyteorder("<")
        width = WIDTH[a["type"]]
        count = a["count"]
        if "bufferView" not in a:
            return np.zeros((count, width), dtype=np.float64)
        v = self.doc["bufferViews"][a["bufferView"]]
        buf = self.buffers[v["buffer"]]
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = v.get("byteStride") or dtype.itemsize * width
        out = np.ndarray(
            (count, width), dtype=dtype, buffer=buf, offset=start, strides=(stride, dtype.itemsize)
        ).copy()
        if a.get("normalized"):
            out = out.astype(np.float64) / np.iinfo(dtype).max
        return out

    def image(self, index):
        """Image `index` as a PIL RGB image."""
        image = self.doc["images"][index]
        if "bufferView" in image:
            data = io.BytesIO(self.view(image["bufferView"]))
        else:
            data = io.BytesIO(self._uri(image["uri"]))
        with Image.open(data) as im:
            return im.convert("RGB")

    def world_matrices(self):
        """{node index: 4x4 float64 world matrix} for the nodes of the default scene."""
        doc = self.doc
        scene = doc.get("scenes", [{}])[doc.get("scene", 0)]
        out = {}

        def local(node):
            if "matrix" in node:
                return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
            t = np.eye(4)
            t[:3, 3] = node.get("translation", [0, 0, 0])
            x, y, z, w = node.get("rotation", [0, 0, 0, 1])
            r = np.eye(4)
            r[:3, :3] = [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
            s = np.diag(list(node.get("scale", [1, 1, 1])) + [1.0])
            return t @ r @ s

        def visit(index, parent):
            node = doc["nodes"][index]
            m = parent @ local(node)
            out[index] = m
            for child in node.get("children", []):
                visit(child, m)

        for root in scene.get("nodes", []):
            visit(root, np.eye(4))
        return out


def srgb_decode(c):
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def srgb_encode(c):
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(np.maximum(c, 0), 1 / 2.4) - 0.055)


def wrap_index(i, n, mode):
    if mode == CLAMP:
        return np.clip(i, 0, n - 1)
    if mode == MIRROR:
        p = np.mod(i, 2 * n)
        return np.where(p < n, p, 2 * n - 1 - p)
    return np.mod(i, n)


def bilinear(image, uv, wrap_s=CLAMP, wrap_t=CLAMP):
    """Bilinear lookup of an (H, W, C) float array at glTF UVs (origin top-left, texel centres
    at (i + 0.5) / size)."""
    h, w = image.shape[:2]
    x = uv[:, 0] * w - 0.5
    y = uv[:, 1] * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    xa, xb = wrap_index(x0, w, wrap_s), wrap_index(x0 + 1, w, wrap_s)
    ya, yb = wrap_index(y0, h, wrap_t), wrap_index(y0 + 1, h, wrap_t)
    top = image[ya, xa] * (1 - fx) + image[ya, xb] * fx
    bottom = image[yb, xa] * (1 - fx) + image[yb, xb] * fx
    return top * (1 - fy) + bottom * fy


# --------------------------------------------------------------------------------------------
# The input scene and the tone map
# --------------------------------------------------------------------------------------------


class InputScene:
    """The INPUT's triangles in world coordinates, with per-vertex illuminance, UVs, materials."""

    def __init__(self, path, attribute="_ILLUMINANCE"):
        g = Gltf(path)
        self.gltf = g
        doc = g.doc
        self.materials = []
        textures = {}
        for m in doc.get("materials", []):
            pbr = m.get("pbrMetallicRoughness", {})
            material = {
                "name": m.get("name"),
                "factor": np.array(pbr.get("baseColorFactor", [1, 1, 1, 1])[:3], dtype=np.float64),
                "double_sided": bool(m.get("doubleSided", False)),
                "texture": None,
            }
            info = pbr.get("baseColorTexture")
            if info is not None:
                if info.get("texCoord", 0) != 0:
                    raise CheckError(f"input material {m.get('name')}: texCoord != 0")
                t = doc["textures"][info["index"]]
                if t["source"] not in textures:
                    textures[t["source"]] = srgb_decode(np.asarray(g.image(t["source"])) / 255.0)
                sampler = doc.get("samplers", [])[t["sampler"]] if "sampler" in t else {}
                material["texture"] = (
                    textures[t["source"]],
                    sampler.get("wrapS", REPEAT),
                    sampler.get("wrapT", REPEAT),
                )
            self.materials.append(material)
        self.default_material = len(self.materials)
        self.materials.append(
            {"name": "default", "factor": np.ones(3), "double_sided": False, "texture": None}
        )

        # One record per primitive: world positions, E, UV, triangles, material.
        self.primitives = []
        world = g.world_matrices()
        self.camera = None
        for node_index, matrix in world.items():
            node = doc["nodes"][node_index]
            if "camera" in node and self.camera is None:
                self.camera = (matrix, doc["cameras"][node["camera"]])
            if "mesh" not in node:
                continue
            for primitive in doc["meshes"][node["mesh"]]["primitives"]:
                if primitive.get("mode", 4) != 4:
                    continue
                attributes = primitive["attributes"]
                p = g.accessor(attributes["POSITION"]).astype(np.float64)
                p = p @ matrix[:3, :3].T + matrix[:3, 3]
                if attribute not in attributes:
                    raise CheckError(f"input mesh {node.get('name')}: no {attribute} attribute")
                e = g.accessor(attributes[attribute]).astype(np.float64)
                if e.shape[1] == 1:
                    e = np.repeat(e, 3, axis=1)
                e = np.nan_to_num(e, nan=0.0, posinf=0.0, neginf=0.0).clip(min=0.0)
                uv = None
                if "TEXCOORD_0" in attributes:
                    uv = g.accessor(attributes["TEXCOORD_0"]).astype(np.float64)
                if "indices" in primitive:
                    faces = g.accessor(primitive["indices"]).astype(np.int64).reshape(-1, 3)
                else:
                    faces = np.arange(len(p)).reshape(-1, 3)
                if np.linalg.det(matrix[:3, :3]) < 0:
                    faces = faces[:, ::-1]
                self.primitives.append(
                    {
                        "positions": p,
                        "illuminance": e,
                        "uv": uv,
                        "faces": faces,
                        "material": primitive.get("material", self.default_material),
                        "name": node.get("name"),
                        "node": node_index,
                    }
                )
        allp = np.concatenate([q["positions"] for q in self.primitives])
        self.lo = allp.min(axis=0)
        self.hi = allp.max(axis=0)

    def rho(self, material, uv):
        """Linear base colour at UVs (n, 2) of a material (None: factor only)."""
        m = self.materials[material]
        if m["texture"] is None or uv is None:
            return np.broadcast_to(m["factor"], (1 if uv is None else len(uv), 3))
        image, ws, wt = m["texture"]
        return m["factor"] * bilinear(image, uv, ws, wt)

    def triangles(self):
        """All triangles: corners (n,3,3), E (n,3,3), UV (n,3,2) (NaN: untextured), material."""
        corners, e, uv, material = [], [], [], []
        for q in self.primitives:
            f = q["faces"]
            corners.append(q["positions"][f])
            e.append(q["illuminance"][f])
            if q["uv"] is not None:
                uv.append(q["uv"][f])
            else:
                uv.append(np.full((len(f), 3, 2), np.nan))
            material.append(np.full(len(f), q["material"]))
        return (
            np.concatenate(corners),
            np.concatenate(e),
            np.concatenate(uv),
            np.concatenate(material),
        )


class ToneMap:
    """report.json `tonemap`: quantity (linear) to display levels 0-255 (not rounded)."""

    def __init__(self, spec):
        self.operator = spec["operator"]
        self.quantity = spec["quantity"]
        self.white = float(spec["white"])
        self.log_average = spec.get("log_average")
        if self.operator not in ("linear", "reinhard"):
            raise CheckError(f"report.json: unknown tone map operator {self.operator}")
        if self.quantity not in ("luminance", "illuminance"):
            raise CheckError(f"report.json: unknown quantity {self.quantity}")

    def quantity_of(self, e, rho):
        return e * rho / math.pi if self.quantity == "luminance" else e * np.ones_like(rho)

    def display(self, q):
        q = np.asarray(q, dtype=np.float64)
        if self.operator == "linear":
            linear = q / self.white
        else:
            lw = q @ np.array([0.2126, 0.7152, 0.0722])
            scale = 0.18 / (self.log_average or 1.0)
            l = lw * scale
            white = self.white * scale
            ld = l * (1 + l / (white * white)) / (1 + l)
            ratio = np.where(lw > 0, ld / np.where(lw > 0, lw, 1), 0.0)
            linear = q * ratio[:, None]
        return srgb_encode(np.clip(linear, 0.0, 1.0)) * 255.0


# --------------------------------------------------------------------------------------------
# The output scene, read by us (check 3) and by trimesh (checks 1, 2, 4)
# --------------------------------------------------------------------------------------------


class OutputScene:
    """OUTDIR/scene.gltf read by our reader: world triangles, their UVs and atlas."""

    def __init__(self, outdir):
        g = Gltf(os.path.join(outdir, "scene.gltf"))
        doc = g.doc
        self.atlases = []  # (name, uint8 array HxWx3)
        source_atlas = {}
        corners, uvs, atlas = [], [], []
        for node_index, matrix in g.world_matrices().items():
            node = doc["nodes"][node_index]
            if "mesh" not in node:
                continue
            for primitive in doc["meshes"][node["mesh"]]["primitives"]:
                attributes = primitive["attributes"]
                p = g.accessor(attributes["POSITION"]).astype(np.float64)
                p = p @ matrix[:3, :3].T + matrix[:3, 3]
                uv = g.accessor(attributes["TEXCOORD_0"]).astype(np.float64)
                faces = g.accessor(primitive["indices"]).astype(np.int64).reshape(-1, 3)
                material = doc["materials"][primitive["material"]]
                texture = material["pbrMetallicRoughness"]["baseColorTexture"]
                source = doc["textures"][texture["index"]]["source"]
                if source not in source_atlas:
                    source_atlas[source] = len(self.atlases)
                    name = doc["images"][source].get("uri", f"image {source}")
                    self.atlases.append((name, np.asarray(g.image(source))))
                corners.append(p[faces])
                uvs.append(uv[faces])
                atlas.append(np.full(len(faces), source_atlas[source]))
        self.corners = np.concatenate(corners)
        self.uv = np.concatenate(uvs)
        self.atlas = np.concatenate(atlas)


def load_trimesh_scene(outdir):
    import trimesh

    return trimesh.load(os.path.join(outdir, "scene.gltf"), force="scene")


def trimesh_instances(scene):
    """(geometry, 4x4 world transform) for every node of a trimesh scene that holds geometry."""
    out = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        out.append((scene.geometry[name], transform))
    return out


# --------------------------------------------------------------------------------------------
# Check 1: structure with trimesh and Pillow
# --------------------------------------------------------------------------------------------


def check_structure(outdir, report, tm_scene):
    instances = trimesh_instances(tm_scene)
    faces = sum(len(g.faces) for g, _ in instances)
    problems = []
    if faces != report["triangles_out"]:
        problems.append(f"trimesh sees {faces} triangles, report.json triangles_out is {report['triangles_out']}")
    uv_lo, uv_hi = np.inf, -np.inf
    for g, _ in instances:
        uv = getattr(g.visual, "uv", None)
        if uv is None:
            problems.append(f"geometry {g.metadata.get('name')} has no UVs")
            continue
        uv_lo, uv_hi = min(uv_lo, uv.min()), max(uv_hi, uv.max())
        if uv.min() < 0.0 or uv.max() > 1.0 or not np.isfinite(uv).all():
            problems.append(f"geometry {g.metadata.get('name')}: UVs in [{uv.min():.6f}, {uv.max():.6f}], not inside [0, 1]")
        if getattr(g.visual.material, "baseColorTexture", None) is None:
            problems.append(f"geometry {g.metadata.get('name')}: trimesh finds no base colour texture")
    doc = json.load(open(os.path.join(outdir, "scene.gltf")))
    sizes = []
    for image in doc.get("images", []):
        with Image.open(os.path.join(outdir, image["uri"])) as im:
            w, h = im.size
        sizes.append(f"{image['uri']} {w}x{h}")
        if w & (w - 1) or h & (h - 1):
            problems.append(f"{image['uri']} is {w}x{h}, not a power of two")
    if problems:
        raise CheckError("; ".join(problems))
    return f"trimesh: {len(instances)} meshes, {faces} triangles (= triangles_out), UVs in [{uv_lo:.4f}, {uv_hi:.4f}]; images {', '.join(sizes)}"


# --------------------------------------------------------------------------------------------
# Cameras
# --------------------------------------------------------------------------------------------


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """Camera-to-world pose (camera looks along -Z, +Y up), as pyrender and VRML use."""
    eye = np.asarray(eye, dtype=np.float64)
    z = eye - np.asarray(target, dtype=np.float64)
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross((0.0, 0.0, -1.0), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, y, z, eye
    return pose


def cameras(scene, yfov, depth):
    """Views inside the scene, from its bounds (glTF: +Y up): two near opposite corners at 45 %
    of the height looking at the centre, one from 85 % of the height looking down, plus the
    file's own camera. For each derived view the first candidate position whose view is not
    blocked is taken: `depth(pose, yfov)` renders the input's depth (0: nothing), and a view
    passes when it covers 60 % of the image and its nearest tenth of pixels are at least 10 % of
    the scene's diagonal away (so no camera sits against a wall or an object)."""
    lo, hi = scene.lo, scene.hi
    size = hi - lo
    centre = (lo + hi) / 2
    diagonal = float(np.linalg.norm(size))

    def at(fx, fy, fz):
        return lo + size * np.array([fx, fy, fz])

    def pick(candidates):
        best, best_score = None, -1.0
        for pose in candidates:
            d = depth(pose, yfov)
            covered = d > 0
            coverage = covered.mean()
            near = np.percentile(d[covered], 10) if covered.any() else 0.0
            if coverage >= 0.6 and near >= 0.1 * diagonal:
                return pose
            score = coverage * min(1.0, near / (0.1 * diagonal))
            if score > best_score:
                best, best_score = pose, score
        return best

    steps = (0.12, 0.2, 0.3, 0.4)
    corner_a = [look_at(at(f, 0.45, f), centre) for f in steps]
    corner_a += [look_at(at(f, 0.45, 1 - f), centre) for f in steps]
    corner_b = [look_at(at(1 - f, 0.45, 1 - f), centre) for f in steps]
    corner_b += [look_at(at(1 - f, 0.45, f), centre) for f in steps]
    down = [look_at(at(0.5, 0.85, 0.5), at(0.62, 0.0, 0.58))]
    down += [look_at(at(x, 0.85, z), at(0.5, 0.0, 0.5)) for x, z in ((0.3, 0.3), (0.7, 0.7), (0.3, 0.7), (0.7, 0.3))]
    views = [
        ("corner_a", pick(corner_a), yfov),
        ("corner_b", pick(corner_b), yfov),
        ("down", pick(down), yfov),
    ]
    if scene.camera is not None:
        matrix, camera = scene.camera
        pose = matrix.copy()
        for axis in range(3):
            pose[:3, axis] /= np.linalg.norm(pose[:3, axis])
        fov = camera.get("perspective", {}).get("yfov", yfov)
        views.append(("file_camera", pose, fov))
    return views


def axis_angle(rotation):
    """VRML orientation (axis x y z, angle) of a 3x3 rotation matrix."""
    m = rotation
    t = np.trace(m)
    if t > -0.99:
        w = math.sqrt(max(0.0, 1 + t)) / 2
        x = (m[2, 1] - m[1, 2]) / (4 * w)
        y = (m[0, 2] - m[2, 0]) / (4 * w)
        z = (m[1, 0] - m[0, 1]) / (4 * w)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(max(0.0, 1 + m[i, i] - m[j, j] - m[k, k])) * 2
        q = [0.0, 0.0, 0.0]
        q[i] = s / 4
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        w = (m[k, j] - m[j, k]) / s
        x, y, z = q
    norm = math.sqrt(x * x + y * y + z * z)
    if norm < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)
    angle = 2 * math.atan2(norm, w)
    return (x / norm, y / norm, z / norm, angle)


# --------------------------------------------------------------------------------------------
# Rendering with pyrender
# --------------------------------------------------------------------------------------------


class Renderer:
    def __init__(self, width, height, znear, zfar):
        import pyrender

        self.pyrender = pyrender
        self.width, self.height = width, height
        self.znear, self.zfar = znear, zfar
        self.renderer = pyrender.OffscreenRenderer(width, height)

    def scene(self):
        return self.pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[0.0, 0.0, 0.0])

    def render(self, scene, pose, yfov):
        pr = self.pyrender
        camera = pr.PerspectiveCamera(
            yfov=yfov, aspectRatio=self.width / self.height, znear=self.znear, zfar=self.zfar
        )
        node = scene.add(camera, pose=pose)
        try:
            color, depth = self.renderer.render(scene, flags=pr.RenderFlags.FLAT)
        finally:
            scene.remove_node(node)
        return color[:, :, :3].astype(np.float64), depth > 0

    def depth(self, scene, pose, yfov):
        pr = self.pyrender
        camera = pr.PerspectiveCamera(
            yfov=yfov, aspectRatio=self.width / self.height, znear=self.znear, zfar=self.zfar
        )
        node = scene.add(camera, pose=pose)
        try:
            return self.renderer.render(scene, flags=pr.RenderFlags.DEPTH_ONLY)
        finally:
            scene.remove_node(node)

    def close(self):
        self.renderer.delete()


def input_render_scene(r, scene, tonemap):
    """The INPUT with per-vertex colours: the tone-mapped quantity at each vertex."""
    pr = r.pyrender
    s = r.scene()
    for q in scene.primitives:
        uv = q["uv"]
        rho = scene.rho(q["material"], uv)
        display = tonemap.display(tonemap.quantity_of(q["illuminance"], rho)) / 255.0
        colour = np.concatenate([display, np.ones((len(display), 1))], axis=1).astype(np.float32)
        material = pr.MetallicRoughnessMaterial(
            baseColorFactor=[1.0, 1.0, 1.0, 1.0],
            alphaMode="OPAQUE",
            doubleSided=scene.materials[q["material"]]["double_sided"],
        )
        primitive = pr.Primitive(
            positions=q["positions"].astype(np.float32),
            color_0=colour,
            indices=q["faces"].astype(np.uint32),
            material=material,
        )
        s.add(pr.Mesh([primitive]))
    return s


def baked_render_scene(r, tm_scene):
    """The baked glTF as trimesh read it (its UVs, its images), drawn unlit: FLAT shading shows
    base colour factor x texture, with no lighting and no sRGB conversion, i.e. the atlas's
    display values as they are."""
    pr = r.pyrender
    s = r.scene()
    for g, transform in trimesh_instances(tm_scene):
        material = g.visual.material
        if getattr(material, "baseColorTexture", None) is None:
            raise CheckError(f"trimesh finds no base colour texture on geometry {g.metadata.get('name')}")
        image = np.asarray(material.baseColorTexture.convert("RGB"))
        texture = pr.Texture(
            source=image,
            source_channels="RGB",
            sampler=pr.Sampler(
                magFilter=pr.constants.GLTF.LINEAR,
                minFilter=pr.constants.GLTF.LINEAR_MIPMAP_LINEAR,
                wrapS=pr.constants.GLTF.CLAMP_TO_EDGE,
                wrapT=pr.constants.GLTF.CLAMP_TO_EDGE,
            ),
        )
        factor = getattr(material, "baseColorFactor", None)
        factor = np.asarray([255, 255, 255, 255] if factor is None else factor, dtype=np.float64)
        if factor.max() > 1.0:  # trimesh keeps colours as uint8
            factor = factor / 255.0
        m = pr.MetallicRoughnessMaterial(
            baseColorFactor=list(factor),
            baseColorTexture=texture,
            alphaMode="OPAQUE",
            doubleSided=bool(getattr(material, "doubleSided", False)),
        )
        primitive = pr.Primitive(
            positions=g.vertices.astype(np.float32),
            texcoord_0=np.asarray(g.visual.uv, dtype=np.float32),
            indices=g.faces.astype(np.uint32),
            material=m,
        )
        s.add(pr.Mesh([primitive]), pose=transform)
    return s


def compare(a, mask_a, b, mask_b):
    """PSNR over pixels both cover, and the fraction of pixels only one covers."""
    both = mask_a & mask_b
    either = mask_a | mask_b
    mismatch = (either & ~both).sum() / max(1, either.sum())
    if both.sum() == 0:
        return 0.0, 1.0
    mse = np.mean((a[both] - b[both]) ** 2)
    psnr = 99.0 if mse == 0 else min(99.0, 10 * math.log10(255.0**2 / mse))
    return psnr, mismatch


def side_by_side(path, left, mask_left, right, mask_right, labels):
    """left | right | heat map of the largest channel difference (0 black .. 64 levels white)."""
    import matplotlib

    cmap = matplotlib.colormaps["inferno"]
    both = mask_left & mask_right
    diff = np.abs(left - right).max(axis=2)
    heat = (cmap(np.clip(diff / 64.0, 0, 1))[:, :, :3] * 255).astype(np.uint8)
    heat[~(mask_left | mask_right)] = (40, 40, 40)
    heat[(mask_left | mask_right) & ~both] = (0, 255, 255)
    h, w = left.shape[:2]
    header = 16
    canvas = Image.new("RGB", (3 * w, h + header), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    for i, (image, label) in enumerate(
        [(left.astype(np.uint8), labels[0]), (right.astype(np.uint8), labels[1]), (heat, labels[2])]
    ):
        canvas.paste(Image.fromarray(image), (i * w, header))
        draw.text((i * w + 4, 2), label, fill=(0, 0, 0))
    canvas.save(path)


# --------------------------------------------------------------------------------------------
# Check 3: the texture-domain error, recomputed
# --------------------------------------------------------------------------------------------


def unit_normals(corners):
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    return cross / np.maximum(np.linalg.norm(cross, axis=1, keepdims=True), 1e-30)


def texture_domain_error(scene, out, tonemap, samples, seed, tolerance):
    """The bake's error at `samples` area-uniform points of the OUTPUT triangles (trimesh's
    sampler, numpy's generator seeded with `seed`): the baked value a bilinear clamp-to-edge
    lookup of the atlas at the UV interpolated on the output triangle, the reference the
    tone-mapped quantity at the matching INPUT point, the closest point on the input triangles
    that face the same way within `tolerance` (so the two sides of a thin object are told
    apart)."""
    import trimesh

    # Points on the output triangles, and what the written files show there.
    oc = out.corners
    faces = np.arange(3 * len(oc)).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=oc.reshape(-1, 3), faces=faces, process=False)
    points, face, bary = trimesh.sample.sample_surface(mesh, samples, seed=seed, return_barycentric=True)
    atlas_uv = np.einsum("ni,nij->nj", bary, out.uv[face])
    baked = np.empty((samples, 3))
    for a, (_, image) in enumerate(out.atlases):
        sel = out.atlas[face] == a
        baked[sel] = bilinear(image, atlas_uv[sel], CLAMP, CLAMP)
    normals = unit_normals(oc)[face]

    # The matching input point: boxes of +-tolerance around the points against the input
    # triangles' bounds (rtree), then the exact closest point on each candidate facing the same
    # way; the nearest wins.
    corners, e, uv, material = scene.triangles()
    inormal = unit_normals(corners)
    tree = trimesh.util.bounds_tree(np.concatenate([corners.min(axis=1), corners.max(axis=1)], axis=1))
    found_points, found_reference, found_distance = [], [], []
    for begin in range(0, samples, CHUNK):
        chunk = np.arange(begin, min(samples, begin + CHUNK))
        p = points[chunk]
        ids, counts = tree.intersection_v(p - tolerance, p + tolerance)
        pidx = np.repeat(np.arange(len(chunk)), counts.astype(np.int64))
        ids = ids.astype(np.int64)
        facing = np.einsum("ij,ij->i", normals[chunk][pidx], inormal[ids]) > 0.5
        pidx, ids = pidx[facing], ids[facing]
        closest = trimesh.triangles.closest_point(corners[ids], p[pidx])
        dist = np.linalg.norm(closest - p[pidx], axis=1)
        order = np.lexsort((dist, pidx))
        pidx, ids, dist, closest = pidx[order], ids[order], dist[order], closest[order]
        first = np.ones(len(pidx), dtype=bool)
        first[1:] = pidx[1:] != pidx[:-1]
        first &= dist <= tolerance
        pidx, ids, dist, closest = pidx[first], ids[first], dist[first], closest[first]
        b = trimesh.triangles.points_to_barycentric(corners[ids], closest)
        b = np.clip(b, 0.0, 1.0)
        b /= b.sum(axis=1, keepdims=True)
        e_point = np.einsum("ni,nij->nj", b, e[ids])
        rho = np.empty((len(ids), 3))
        for m in np.unique(material[ids]):
            sel = material[ids] == m
            uv_point = np.einsum("ni,nij->nj", b[sel], uv[ids[sel]])
            has_uv = not np.isnan(uv_point).any()
            rho[sel] = scene.rho(int(m), uv_point if has_uv else None)
        found_points.append(chunk[pidx])
        found_reference.append(tonemap.display(tonemap.quantity_of(e_point, rho)))
        found_distance.append(dist)
    pidx = np.concatenate(found_points)
    reference = np.concatenate(found_reference)
    dist = np.concatenate(found_distance)

    diff = baked[pidx] - reference
    if len(diff) == 0:
        return {"samples": samples, "located": 0, "max_distance": float("nan"), "rmse": float("inf"), "psnr": 0.0, "p999": float("nan"), "sigma": 0.0}
    squares = (diff**2).sum(axis=1)
    mse = squares.mean() / 3
    rmse = math.sqrt(mse)
    psnr = 99.0 if rmse == 0 else min(99.0, 20 * math.log10(255.0 / rmse))
    # Sampling noise of an n-point PSNR estimate (delta method): 10/ln 10 * sd(e^2) / (mean(e^2) sqrt(n)).
    sigma_one = 10 / math.log(10) * squares.std() / max(squares.mean(), 1e-30)
    return {
        "samples": samples,
        "located": len(pidx),
        "max_distance": float(dist.max()),
        "rmse": rmse,
        "psnr": psnr,
        "p999": float(np.quantile(np.abs(diff).max(axis=1), 0.999)),
        "sigma": sigma_one,
    }


# --------------------------------------------------------------------------------------------
# VRML through view3dscene
# --------------------------------------------------------------------------------------------


def vrml_wrapper(path, pose, yfov):
    """A .wrl that shows ../scene.wrl from one camera. EXAMINE navigation, so that no gravity or
    collision moves the camera before the screenshot; a small avatarSize, so that view3dscene's
    near plane (derived from it) clips nothing that pyrender draws."""
    x, y, z, angle = axis_angle(pose[:3, :3])
    px, py, pz = pose[:3, 3]
    with open(path, "w") as f:
        f.write(
            "#VRML V2.0 utf8\n"
            "# written by scripts/crosscheck.py: one of its cameras, then the bake\n"
            'NavigationInfo { headlight FALSE type [ "EXAMINE" "ANY" ] avatarSize [ 0.02 1.6 0.75 ] }\n'
            f"Viewpoint {{ position {px:.6f} {py:.6f} {pz:.6f} "
            f"orientation {x:.6f} {y:.6f} {z:.6f} {angle:.6f} fieldOfView {yfov:.6f} }}\n"
            'Inline { url "../scene.wrl" }\n'
        )


def render_vrml(outdir, wrl, png, width, height):
    env = dict(os.environ, RENDER_VRML_GEOMETRY=f"{width}x{height}", RENDER_VRML_TRANSPARENT="1")
    result = subprocess.run(
        [os.path.join(HERE, "render_vrml.sh"), outdir, png, wrl],
        env=env,
        capture_output=True,
        text=True,
    )
    if result.returncode != 0:
        raise CheckError(f"render_vrml.sh failed ({result.returncode}): {result.stderr.strip()}")
    with Image.open(png) as im:
        im = im.convert("RGBA")
        if im.size != (width, height):
            raise CheckError(f"view3dscene wrote {im.size[0]}x{im.size[1]}, asked {width}x{height}")
        rgba = np.asarray(im).astype(np.float64)
    return rgba[:, :, :3], rgba[:, :, 3] > 127


# --------------------------------------------------------------------------------------------
# The run
# --------------------------------------------------------------------------------------------


class Results:
    def __init__(self):
        self.failures = []

    def record(self, check, ok, message):
        print(f"{'PASS' if ok else 'FAIL'} [{check}] {message}", flush=True)
        if not ok:
            self.failures.append(check)

    def run(self, check, function, *args):
        try:
            value = function(*args)
        except CheckError as error:
            self.record(check, False, str(error))
            return None
        except Exception as error:  # a tool choking on the file is a failed check too
            self.record(check, False, f"{type(error).__name__}: {error}")
            return None
        return value


def compare_views(results, check, k, path, left, right, min_psnr, note):
    """One render comparison: PSNR and coverage mismatch of two (image, mask, label) renders
    against their bars, a side-by-side PNG at `path`, and the result recorded."""
    (a, mask_a, label_a), (b, mask_b, label_b) = left, right
    psnr, mismatch = compare(a, mask_a, b, mask_b)
    side_by_side(path, a, mask_a, b, mask_b, [label_a, label_b, f"|diff| 0-64 levels, PSNR {psnr:.1f} dB"])
    ok = psnr >= min_psnr and mismatch <= MAX_COVERAGE_MISMATCH
    results.record(
        check,
        ok,
        f"view {k}: PSNR {psnr:.2f} dB (bar {min_psnr}), coverage mismatch "
        f"{mismatch:.2%} (bar {MAX_COVERAGE_MISMATCH:.0%}){note}; {path}",
    )


def render_checks(renderer, results, scene, tonemap, tm_scene, outdir, folder, args):
    """Checks 2 and 4, view by view."""
    width, height = args.size
    input_scene = input_render_scene(renderer, scene, tonemap)
    baked_scene = baked_render_scene(renderer, tm_scene) if tm_scene is not None else None
    views = cameras(scene, args.yfov, lambda pose, fov: renderer.depth(input_scene, pose, fov))
    for k, (name, pose, yfov) in enumerate(views):
        eye = pose[:3, 3]
        print(
            f"view {k} {name}: eye ({eye[0]:.2f}, {eye[1]:.2f}, {eye[2]:.2f}) looking along "
            f"({-pose[0, 2]:.2f}, {-pose[1, 2]:.2f}, {-pose[2, 2]:.2f}), yfov {yfov:.2f} rad"
        )
        reference, ref_mask = renderer.render(input_scene, pose, yfov)
        if baked_scene is None:
            results.record(f"input|baked {name}", False, "no baked render (trimesh could not load scene.gltf)")
            continue
        baked, baked_mask = renderer.render(baked_scene, pose, yfov)
        compare_views(
            results, f"input|baked {name}", k, os.path.join(folder, f"view_{k}_input_vs_baked.png"),
            (reference, ref_mask, f"input, per-vertex ({name})"), (baked, baked_mask, "baked glTF (pyrender)"),
            MIN_PSNR_INPUT_VS_BAKED, f", {ref_mask.mean():.0%} covered",
        )

        if args.no_vrml:
            continue
        wrl = os.path.join(folder, f"view_{k}.wrl")
        vrml_wrapper(wrl, pose, yfov)
        png = os.path.join(folder, f"view_{k}_vrml.png")
        rendered = results.run(f"gltf|vrml {name}", render_vrml, outdir, os.path.relpath(wrl, outdir), png, width, height)
        if rendered is None:
            continue
        vrml, vrml_mask = rendered
        compare_views(
            results, f"gltf|vrml {name}", k, os.path.join(folder, f"view_{k}_gltf_vs_vrml.png"),
            (baked, baked_mask, f"baked glTF, pyrender ({name})"), (vrml, vrml_mask, "scene.wrl, view3dscene"),
            MIN_PSNR_GLTF_VS_VRML, "",
        )


def crosscheck(args):
    t0 = time.time()
    outdir = args.outdir
    results = Results()
    report = json.load(open(os.path.join(outdir, "report.json")))
    if "lightmap" in report:
        raise CheckError(
            f"{outdir} is a --gltf-mode lightmap bake; crosscheck takes the default unlit mode "
            "(scripts/check_lightmap.py checks lightmap outputs)"
        )
    tonemap = ToneMap(report["tonemap"])
    scene = InputScene(args.input, args.attribute)
    folder = os.path.join(outdir, "crosscheck")
    os.makedirs(folder, exist_ok=True)
    width, height = args.size

    # 1. structure
    tm_scene = results.run("structure", load_trimesh_scene, outdir)
    if tm_scene is not None:
        message = results.run("structure", check_structure, outdir, report, tm_scene)
        if message is not None:
            results.record("structure", True, message)

    # 3. texture domain
    def texture_domain():
        out = OutputScene(outdir)
        m = texture_domain_error(scene, out, tonemap, args.samples, args.seed, args.tolerance)
        reported = report["error"]["psnr"]
        unlocated = 1 - m["located"] / m["samples"]
        # Both estimates are noisy (a few points near shadow and chart edges carry much of the
        # squared error): the 1-sigma noise of their difference, as if lumatlas's points were
        # independent too (its stratified points scatter less, so this is an upper bound).
        n_report = max(1, report["error"].get("samples", 1_000_000))
        sigma = m["sigma"] * math.sqrt(1 / max(1, m["located"]) + 1 / n_report)
        message = (
            f"independent PSNR {m['psnr']:.2f} dB (RMSE {m['rmse']:.3f} levels, p99.9 {m['p999']:.2f}) "
            f"at {m['located']}/{m['samples']} points of the output (largest distance to the input surface "
            f"{m['max_distance'] * 1000:.2f} mm); report.json {reported:.2f} dB "
            f"(RMSE {report['error']['rmse']:.3f}, {report['error']['samples']} points); difference "
            f"{m['psnr'] - reported:+.2f} dB (bar {MAX_PSNR_DISAGREEMENT_DB} dB; sampling noise of the "
            f"difference, 1 sigma: {sigma:.2f} dB)"
        )
        if unlocated > MAX_UNLOCATED:
            raise CheckError(
                f"{unlocated:.2%} of the points have no input triangle within {args.tolerance * 1000:.1f} mm "
                f"facing the same way (a bake with a larger --simplify-error needs a larger --tolerance); " + message
            )
        if abs(m["psnr"] - reported) > MAX_PSNR_DISAGREEMENT_DB:
            raise CheckError(message)
        return message

    message = results.run("texture-domain", texture_domain)
    if message is not None:
        results.record("texture-domain", True, message)

    # 2 and 4. renders
    def renders():
        diagonal = float(np.linalg.norm(scene.hi - scene.lo))
        renderer = Renderer(width, height, args.znear, 4 * diagonal)
        try:
            render_checks(renderer, results, scene, tonemap, tm_scene, outdir, folder, args)
        finally:
            renderer.close()

    results.run("render", renders)

    elapsed = time.time() - t0
    if results.failures:
        print(f"crosscheck: {outdir}: FAILED {len(results.failures)} check(s): {', '.join(results.failures)} ({elapsed:.0f} s)")
        return 1
    print(f"crosscheck: {outdir}: all checks pass ({elapsed:.0f} s)")
    return 0


# --------------------------------------------------------------------------------------------
# Self-test: corrupted copies must fail
# --------------------------------------------------------------------------------------------


def corrupt_vrml_t(folder):
    """VRML texture coordinates not flipped: t -> 1 - t in every TextureCoordinate."""
    path = os.path.join(folder, "scene.wrl")
    text = open(path).read()

    def flip_block(match):
        body = re.sub(
            r"(-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)\s+(-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)",
            lambda m: f"{m.group(1)} {1.0 - float(m.group(2)):.6f}",
            match.group(2),
        )
        return match.group(1) + body + match.group(3)

    text, n = re.subn(r"(TextureCoordinate\s*\{\s*point\s*\[)([^\]]*)(\])", flip_block, text)
    if n == 0:
        raise SystemExit("selftest: no TextureCoordinate in scene.wrl")
    open(path, "w").write(text)
    return f"{n} TextureCoordinate blocks with t -> 1 - t"


def corrupt_gltf_u(folder):
    """glTF UVs shifted by one texel: u += 1 / atlas width in scene.bin."""
    path = os.path.join(folder, "scene.gltf")
    doc = json.load(open(path))
    binary = bytearray(open(os.path.join(folder, doc["buffers"][0]["uri"]), "rb").read())
    done = set()
    for mesh in doc["meshes"]:
        for primitive in mesh["primitives"]:
            index = primitive["attributes"]["TEXCOORD_0"]
            if index in done:
                continue
            done.add(index)
            material = doc["materials"][primitive["material"]]
            source = doc["textures"][material["pbrMetallicRoughness"]["baseColorTexture"]["index"]]["source"]
            with Image.open(os.path.join(folder, doc["images"][source]["uri"])) as im:
                width = im.size[0]
            a = doc["accessors"][index]
            view = doc["bufferViews"][a["bufferView"]]
            start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
            stride = view.get("byteStride") or 8
            for i in range(a["count"]):
                offset = start + i * stride
                (u,) = struct.unpack_from("<f", binary, offset)
                struct.pack_into("<f", binary, offset, u + 1.0 / width)
    open(os.path.join(folder, doc["buffers"][0]["uri"]), "wb").write(binary)
    return f"u += 1/width on {len(done)} TEXCOORD_0 accessors"


def corrupt_atlas_binding(folder):
    """A wrong atlas bound: atlas_00 and atlas_01 swap image URIs (one atlas only: the image
    bound is a vertically mirrored copy)."""
    path = os.path.join(folder, "scene.gltf")
    doc = json.load(open(path))
    images = doc["images"]
    if len(images) >= 2:
        images[0]["uri"], images[1]["uri"] = images[1]["uri"], images[0]["uri"]
        what = f"image URIs {images[1]['uri']} and {images[0]['uri']} swapped"
    else:
        with Image.open(os.path.join(folder, images[0]["uri"])) as im:
            im.transpose(Image.FLIP_TOP_BOTTOM).save(os.path.join(folder, "atlas_wrong.png"))
        images[0]["uri"] = "atlas_wrong.png"
        what = "the only atlas replaced by a mirrored copy (atlas_wrong.png)"
    json.dump(doc, open(path, "w"), indent=1)
    return what


CORRUPTIONS = [
    ("vrml-t-not-flipped", corrupt_vrml_t),
    ("gltf-u-shifted-one-texel", corrupt_gltf_u),
    ("wrong-atlas-bound", corrupt_atlas_binding),
]


def selftest(args, forwarded):
    status = crosscheck(args)
    if status != 0:
        print("selftest: the uncorrupted output already fails; the self-test means nothing")
        return 1
    caught_all = True
    with tempfile.TemporaryDirectory(prefix="crosscheck_selftest_") as tmp:
        for name, corrupt in CORRUPTIONS:
            folder = os.path.join(tmp, name)
            os.makedirs(folder)
            for entry in os.listdir(args.outdir):
                source = os.path.join(args.outdir, entry)
                if os.path.isfile(source):
                    shutil.copy2(source, folder)
            what = corrupt(folder)
            print(f"\nselftest {name}: {what}", flush=True)
            result = subprocess.run(
                [sys.executable, os.path.abspath(__file__), args.input, folder] + forwarded,
                capture_output=True,
                text=True,
            )
            failed = [line for line in result.stdout.splitlines() if line.startswith("FAIL")]
            for line in failed:
                print(f"  {line}")
            if result.returncode == 0:
                caught_all = False
                print(f"selftest {name}: NOT CAUGHT (crosscheck exited 0)")
            else:
                checks = sorted({re.match(r"FAIL \[([^\]]+)\]", line).group(1).split(" ")[0] for line in failed})
                print(f"selftest {name}: caught, exit {result.returncode}, by: {', '.join(checks) or result.stderr.strip()[-300:]}")
            if args.keep_selftest:
                keep = os.path.join(args.outdir, "crosscheck", "selftest", name)
                shutil.rmtree(keep, ignore_errors=True)
                shutil.copytree(folder, keep)
    print()
    if caught_all:
        print(f"selftest: every corrupted copy fails the crosscheck ({len(CORRUPTIONS)} of {len(CORRUPTIONS)})")
        return 0
    print("selftest: FAILED: a corrupted copy passed")
    return 1


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input", help="the input .glb/.gltf the bake was made from")
    parser.add_argument("outdir", help="the folder `lumatlas bake INPUT -o OUTDIR` wrote")
    parser.add_argument("--selftest", action="store_true", help="also show that corrupted copies fail")
    parser.add_argument("--keep-selftest", action="store_true", help="keep the corrupted copies in OUTDIR/crosscheck/selftest")
    parser.add_argument("--samples", type=int, default=1_000_000, help="texture-domain points (default 1000000)")
    parser.add_argument("--seed", type=int, default=6, help="texture-domain sampling seed (default 6)")
    parser.add_argument("--tolerance", type=float, default=0.005, help="largest input-to-output surface distance, m (default 0.005)")
    parser.add_argument("--size", default="480x360", help="render size WxH (default 480x360)")
    parser.add_argument("--yfov", type=float, default=1.2, help="vertical field of view, rad (default 1.2)")
    parser.add_argument("--znear", type=float, default=0.02, help="near plane, m (default 0.02)")
    parser.add_argument("--attribute", default="_ILLUMINANCE", help="the input's illuminance attribute")
    parser.add_argument("--no-vrml", action="store_true", help="skip check 4 (view3dscene)")
    args = parser.parse_args()
    try:
        args.size = tuple(int(v) for v in args.size.lower().split("x"))
        assert len(args.size) == 2 and min(args.size) > 0
    except (ValueError, AssertionError):
        parser.error(f"--size {args.size}: expected WxH")
    for path in (args.input, os.path.join(args.outdir, "scene.gltf"), os.path.join(args.outdir, "report.json")):
        if not os.path.isfile(path):
            print(f"crosscheck: {path}: no such file", file=sys.stderr)
            return 2
    if args.samples < 50_000:
        parser.error("--samples: at least 50000")
    if args.selftest:
        forwarded = [
            "--samples", str(args.samples), "--seed", str(args.seed), "--tolerance", str(args.tolerance),
            "--size", f"{args.size[0]}x{args.size[1]}", "--yfov", str(args.yfov), "--znear", str(args.znear),
            "--attribute", args.attribute,
        ] + (["--no-vrml"] if args.no_vrml else [])
        return selftest(args, forwarded)
    try:
        return crosscheck(args)
    except CheckError as error:
        print(f"crosscheck: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
