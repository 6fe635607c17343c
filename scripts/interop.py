#!/usr/bin/env python3
"""Interop: lumatlas bakes what other people's glTF tools write (npm @gltf-transform/cli, gltfpack).

Usage: "$(scripts/python_env.sh)" scripts/interop.py --lumatlas BIN --tools PREFIX [options]
  (scripts/interop.sh installs the tools at their pinned versions and runs this.)
  BIN: the lumatlas binary; PREFIX: the npm prefix holding node_modules/.bin/gltf-transform and
  node_modules/.bin/gltfpack (and the glTF Transform libraries, for the independent decoder).

For every variant in variants() below: the tool turns a committed sample (or a scene derived
from one, see INPUTS) into the variant, lumatlas bakes it (`bake V -o OUT -q --atlases 2
--atlas-size 1024 --no-html --white W`, W the reference's own auto white point: see PINNED; one
bake at a time), and the bake's display is compared with the bake of the unprocessed input (the
reference, `--white auto`) by a measure of our own, on the written files:
  - SAMPLES area-uniform points on the variant bake's triangles (scene.gltf, world space);
  - at each, what a viewer shows: the atlas texels sRGB-decoded, looked up bilinearly
    (clamp-to-edge, as the written sampler says) at the UV interpolated on the triangle, and
    encoded back to 8-bit levels (0-255, not rounded);
  - the same at the nearest point of the reference bake's triangles that face the same way
    (within TOLERANCE_M), and the PSNR over 8-bit levels (peak 255) of the difference.
The noise floor is that measure between the `--packer rect` bake of the unprocessed input and
the reference: two good bakes of the same scene that place their texels differently. Points
with no reference triangle within the tolerance count as unlocated, and the two bakes' surface
areas are compared, so that missing or extra geometry fails too (a measure from the variant's
points alone would not see a surface only the reference has).

Compressed variants (Draco, meshopt, WebP) also get a twin: the variant decoded by glTF
Transform's libraries (Google's draco3dgltf, meshoptimizer's decoder, sharp's libwebp) and
written uncompressed, baked by lumatlas. The twin's PSNR against the reference is what the
compression itself loses (the bars below come from it), and lumatlas's bake of the variant itself
must match the twin's bake as a lossless variant matches the reference (PSNR at least the floor
- 1 dB).

Some variants no tool writes are our own edits (PY below): the illuminance as COLOR_0 (16-bit and
FLOAT), morph targets and a skin whose displayed shape is the input's (lossless only if lumatlas
poses them as glTF says), the textured floor's UVs under a KHR_texture_transform. Five controls,
broken on purpose, must be rejected: the illuminance +3 %, a node missing, the morphed scene
without its weights, the skin without its inverse bind matrices, the transformed UVs without
their transform.

Prints a table and exits 1 when a result does not match its expectation (listed under the
table), 2 on bad usage, 0 otherwise. Variants marked `pending` wait on a lumatlas change
(`--allow-pending` reports their mismatches without failing).
"""
import argparse
import hashlib
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

import numpy as np  # noqa: E402

from crosscheck import CLAMP, Gltf, OutputScene, bilinear, srgb_decode, srgb_encode  # noqa: E402

# ============================================================================================
# The variants and what is expected of each: edit here.
# ============================================================================================

# Steps: GT(subcommand, args...) runs `gltf-transform SUB IN OUT args...`; PACK(args...) runs
# `gltfpack -i IN -o OUT args...`; PY(function) runs one of the scene edits below (ours).
# Expectations:
#   LOSSLESS            bakes (exit 0); PSNR against the reference >= noise floor - FLOOR_MARGIN_DB
#   LOSSY(db, twin)     bakes; PSNR >= db; with twin=True also the twin check described above
#   FAILS(code, text)   exits with `code`, the first line of stderr containing `text`
#   DETECTED            bakes, and the LOSSLESS criteria reject it (the controls)
# pending="...": the lumatlas change the expectation waits for.
FLOOR_MARGIN_DB = 1.0

# Bakes of the COLOR_0 variants: the illuminance carried as a vertex colour (what gltfpack keeps;
# it drops custom attributes such as _ILLUMINANCE), 1.0 meaning {scale} lux. See to_color0().
COLOR0_BAKE = ["--attribute", "COLOR_0", "--illuminance-scale", "{scale}"]


def variants():
    return [
        # --- geometry encodings, on the Cornell box (its floor is textured, 256x256 tiles) -----
        V("quantize", "cornell", [GT("quantize")], LOSSLESS, proof=uses("KHR_mesh_quantization")),
        V("meshopt", "cornell", [GT("meshopt")], LOSSLESS, twin=True, proof=uses("EXT_meshopt_compression")),
        # Draco quantizes each primitive over its own range (_ILLUMINANCE in 12 bits: 0.17 lux
        # steps on the walls), which the display does not show: the twin measured 67.2 dB, above
        # the floor (60.2), so the bar is the lossless one.
        V("draco", "cornell", [GT("draco")], LOSSLESS, twin=True, proof=uses("KHR_draco_mesh_compression")),
        # optimize's defaults simplify the mesh (36,788 triangles to 1,443), so the per-vertex
        # illuminance is resampled much more coarsely: lossy by construction. Twin: 23.9 dB.
        V("optimize", "cornell", [GT("optimize")], LOSSY(22.5), twin=True, proof=uses("EXT_meshopt_compression")),
        V("optimize-nosimplify", "cornell", [GT("optimize", "--simplify", "false")], LOSSLESS,
          proof=uses("EXT_meshopt_compression")),
        V("weld", "cornell", [GT("weld")], LOSSLESS),
        V("reorder", "cornell", [GT("reorder")], LOSSLESS),
        # --- scene graph and data layout, on the rig (the Cornell box with a hierarchy, shared,
        # duplicated, unused and zero-filled data: see make_rig) ---------------------------------
        V("instance", "rig", [GT("instance")], LOSSLESS, proof=uses("EXT_mesh_gpu_instancing")),
        V("flatten", "rig", [GT("flatten")], LOSSLESS, proof=("no node has children", flat)),
        V("join", "rig", [GT("join")], LOSSLESS, proof=fewer("meshes")),
        V("dedup", "rig", [GT("dedup")], LOSSLESS, proof=fewer("accessors")),
        V("prune", "rig", [GT("prune")], LOSSLESS, proof=fewer("nodes")),
        V("sparse", "rig", [GT("sparse")], LOSSLESS, proof=("a sparse accessor", has_sparse)),
        # --- textures: WebP (lossy, quality 80) on the room's four base colour textures (planks,
        # bricks, door, table; 256-512 px). Its loss does not show through 2 x 1024 atlases: the
        # twin measured 53.66 dB, the floor 53.65 (the gallery: 49.0 against 45.4, the Cornell
        # box 60.4 against 60.2), so the bar is the lossless one. ("gallery" here costs ~45 s
        # more: 14 s a bake.)
        V("webp", "room", [GT("webp")], LOSSLESS, twin=True, proof=uses("EXT_texture_webp")),
        # --- gltfpack: drops _ILLUMINANCE, which lumatlas says, naming gltfpack --------------
        V("gltfpack", "cornell", [PACK()], FAILS(4, "gltfpack"), proof=uses("KHR_texture_transform")),
        V("gltfpack-c", "cornell", [PACK("-c")], FAILS(4, "gltfpack"), proof=uses("EXT_meshopt_compression")),
        V("gltfpack-noq", "cornell", [PACK("-noq")], FAILS(4, "gltfpack")),
        # --- the way through gltfpack: illuminance as COLOR_0 (see to_color0) ------------------
        V("color0-u16", "cornell", [PY(to_color0)], LOSSLESS, bake=COLOR0_BAKE),
        # 8-bit COLOR_0 (gltf-transform quantize --quantize-color 8, the default): 9 lux steps on
        # the Cornell box (to_color0's scale 2,298 lux / 255). Measured 42.6 dB (and 42.6 through
        # gltfpack below): the bar leaves 1.5 dB.
        V("color0-quantize", "cornell", [PY(to_color0), GT("quantize")], LOSSY(41.0), bake=COLOR0_BAKE),
        # gltfpack: 8-bit colour, quantized positions, normals and texture coordinates (the
        # floor's through KHR_texture_transform), meshes merged; and it drops the lamp's COLOR_0,
        # all white, since an absent COLOR_0 means white in glTF, which lumatlas reads so under
        # --attribute COLOR_0 (its bake wrote the same scene and atlases, byte for byte, as with
        # that COLOR_0 put back as normalized 255s).
        V("color0-gltfpack", "cornell", [PY(to_color0), PACK()], LOSSY(41.0), bake=COLOR0_BAKE,
          proof=uses("KHR_texture_transform")),
        V("color0-float", "cornell", [PY(to_color0_float)], LOSSLESS, bake=COLOR0_BAKE),
        # --- posed geometry (our edits): morph targets and a skin whose displayed shape is the
        # input's, so lossless; their controls show the shape before the pose -------------------
        V("morph", "cornell", [PY(morphed(weights=True))], LOSSLESS, proof=("morph targets", has_targets)),
        V("skin", "cornell", [PY(skinned(bind=True))], LOSSLESS, proof=("a skin", has_skin)),
        # --- texture coordinates under KHR_texture_transform (our edit): the floor's UVs replaced
        # by the inverse of a transform put on its base colour texture, so the texels shown are
        # the input's (see texture_transformed) -------------------------------------------------
        V("texture-transform", "cornell", [PY(texture_transformed(extension=True))], LOSSLESS,
          proof=uses("KHR_texture_transform")),
        # --- controls: broken on purpose (our edits), the measure must reject them ---------------
        V("control-E+3%", "cornell", [PY(scaled_illuminance(1.03))], DETECTED),
        V("control-no-blocks", "cornell", [PY(without_node("Blocks"))], DETECTED),
        V("control-morph-base", "cornell", [PY(morphed(weights=False))], DETECTED),
        V("control-skin-unbound", "cornell", [PY(skinned(bind=False))], DETECTED),
        V("control-texture-transform-dropped", "cornell", [PY(texture_transformed(extension=False))], DETECTED),
    ]


# Proofs that a tool did its work (on the samples as committed, instance, flatten, dedup, prune
# and sparse write the same bytes as `gltf-transform copy`): (what, predicate(variant JSON,
# input JSON)).
def uses(extension):
    return (f"{extension} used", lambda doc, src: extension in doc.get("extensionsUsed", []))


def fewer(key):
    return (f"fewer {key} than the input", lambda doc, src: len(doc.get(key, [])) < len(src.get(key, [])))


def flat(doc, src):
    return not any(n.get("children") for n in doc["nodes"])


def has_sparse(doc, src):
    return any("sparse" in a for a in doc.get("accessors", []))


def has_targets(doc, src):
    return any("targets" in p for m in doc["meshes"] for p in m["primitives"])


def has_skin(doc, src):
    return bool(doc.get("skins")) and any("skin" in n for n in doc["nodes"])


# Inputs: a committed sample, or a scene made from one by our own edit (then baked as the
# reference of its variants like a sample).
INPUTS = {
    "cornell": ("samples/cornell.glb", None),
    "room": ("samples/room.glb", None),
    "gallery": ("samples/gallery.glb", None),
    "rig": ("samples/cornell.glb", "make_rig"),
}

BAKE = ["-q", "--atlases", "2", "--atlas-size", "1024", "--no-html"]
# Every bake but the reference's takes the reference's white point. `--white auto` is the 99th
# percentile of the quantity at 100,000 area-uniform random points, and where those points fall
# depends on how the scene is cut into meshes and primitives: on the rig, `join` moved it by
# +1.1 % (514.3 against 508.5 cd/m2) and `instance` by -0.8 %, which scales the whole display and
# costs 5-8 dB here although the geometry and illuminance are the same (the --packer rect bake
# keeps the reference's charts and so its white: the floor does not see this). A misread
# illuminance, which auto would partly hide, then shows in full.
PINNED = ["--white", "{white}"]
SAMPLES = 200_000
SEED = 7
# Largest distance from a variant bake's surface to the reference bake's, m. Both lie on the
# input surface up to lumatlas's simplification (sub-millimetre on these samples).
TOLERANCE_M = 0.005
# Points of the variant with no reference triangle within the tolerance, and the relative
# difference of the two bakes' surface areas, at most. Measured on the floors: 0 unlocated, areas
# within 0.021 %; the lossless variants: 0, within 0.021 %; without the Cornell box's blocks: -21.8 %.
MAX_UNLOCATED = 0.001
MAX_AREA_CHANGE = 0.005
# The measure groups its points by cells this size for the bounds queries, m (speed only).
CELL_M = 0.1


# ============================================================================================
# Plumbing for the table above
# ============================================================================================


@dataclass
class Expect:
    kind: str  # "lossless" | "lossy" | "fails" | "detected"
    min_psnr: float = None
    code: int = None
    text: str = None


LOSSLESS = Expect("lossless")
DETECTED = Expect("detected")


def LOSSY(min_psnr):
    return Expect("lossy", min_psnr=min_psnr)


def FAILS(code, text):
    return Expect("fails", code=code, text=text)


@dataclass
class V:
    name: str
    input: str
    steps: list
    expect: Expect
    twin: bool = False
    bake: list = field(default_factory=list)
    pending: str = ""
    proof: tuple = None


def GT(sub, *args):
    return ("gltf-transform", sub, list(args))


def PACK(*args):
    return ("gltfpack", list(args))


def PY(function):
    return ("python", function)


def describe_step(step):
    if step[0] == "gltf-transform":
        return " ".join(["gltf-transform", step[1]] + step[2])
    if step[0] == "gltfpack":
        return " ".join(["gltfpack"] + step[1])
    return step[1].__name__


# ============================================================================================
# Scene edits (ours): GLB in, GLB out
# ============================================================================================


def read_glb(path):
    g = Gltf(path)
    if len(g.buffers) != 1:
        raise SystemExit(f"interop: {path}: expected one buffer")
    return g.doc, bytearray(g.buffers[0])


def write_glb(path, doc, binary):
    while len(binary) % 4:
        binary.append(0)
    doc["buffers"] = [{"byteLength": len(binary)}]
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(text) + 8 + len(binary))
    out += struct.pack("<II", len(text), 0x4E4F534A) + text
    out += struct.pack("<II", len(binary), 0x004E4942) + bytes(binary)
    with open(path, "wb") as f:
        f.write(out)


def add_view(doc, binary, data, target=None):
    while len(binary) % 4:
        binary.append(0)
    view = {"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)}
    if target is not None:
        view["target"] = target
    binary.extend(data)
    doc["bufferViews"].append(view)
    return len(doc["bufferViews"]) - 1


def add_float_accessor(doc, binary, array, kind):
    array = np.ascontiguousarray(array, dtype="<f4")
    view = add_view(doc, binary, array.tobytes(), 34962)
    accessor = {"bufferView": view, "componentType": 5126, "count": len(array), "type": kind}
    if kind == "VEC3":
        accessor["min"] = array.min(axis=0).tolist()
        accessor["max"] = array.max(axis=0).tolist()
    doc["accessors"].append(accessor)
    return len(doc["accessors"]) - 1


def copy_accessor(doc, binary, index):
    """A new accessor (and buffer view) with the same bytes as accessor `index`."""
    a = dict(doc["accessors"][index])
    v = doc["bufferViews"][a["bufferView"]]
    start = v.get("byteOffset", 0)
    a["bufferView"] = add_view(doc, binary, bytes(binary[start : start + v["byteLength"]]), v.get("target"))
    doc["accessors"].append(a)
    return len(doc["accessors"]) - 1


def read_accessor(doc, binary, index):
    g = Gltf.__new__(Gltf)
    g.doc, g.buffers = doc, [bytes(binary)]
    return g.accessor(index)


def quat_y(degrees):
    h = math.radians(degrees) / 2
    return [0.0, math.sin(h), 0.0, math.cos(h)]


def make_rig(src, dst, context):
    """The Cornell box with work for the graph tools (their output on the sample as committed is
    byte-identical to `gltf-transform copy`'s, a test of nothing):
    - a hierarchy: the box and blocks under a rotated, translated "Rig" node (flatten, join);
    - the Blocks mesh on five more nodes in a rotated, scaled group outside the box (instance,
      join);
    - "BlocksDup" in front of the box: the blocks again through byte-identical copies of their
      accessors and material, and the floor through a copy of its material, texture and image
      (dedup);
    - "BlocksDark" behind the box: the blocks' geometry, illuminance zero on every vertex not
      facing up (more than a third of them: sparse);
    - a node outside the scene with a mesh, an unused material and texture (prune; lumatlas
      must not bake the node either)."""
    doc, binary = read_glb(src)
    names = {n.get("name"): i for i, n in enumerate(doc["nodes"])}
    box, blocks = names["Box"], names["Blocks"]
    blocks_mesh = doc["nodes"][blocks]["mesh"]
    nodes, meshes, materials = doc["nodes"], doc["meshes"], doc["materials"]

    def node(**kw):
        nodes.append(kw)
        return len(nodes) - 1

    def mesh(name, primitives):
        meshes.append({"name": name, "primitives": primitives})
        return len(meshes) - 1

    prim = meshes[blocks_mesh]["primitives"][0]
    # The copies, in a group: world spacing 1.92 m along the group's x, the blocks 1.42 m wide.
    copies = [node(name=f"Copy{k}", mesh=blocks_mesh, translation=[2.4 * k, 0.0, 0.0]) for k in range(5)]
    group = node(name="Copies", translation=[3.0, 0.0, 0.0], rotation=quat_y(-20.0), scale=[0.8, 0.8, 0.8],
                 children=copies)
    # Byte-identical duplicates.
    dup_attributes = {k: copy_accessor(doc, binary, a) for k, a in prim["attributes"].items()}
    materials.append(dict(materials[prim["material"]]))
    dup_prim = {"attributes": dup_attributes, "indices": copy_accessor(doc, binary, prim["indices"]),
                "material": len(materials) - 1}
    dup = node(name="Dup", mesh=mesh("BlocksDup", [dup_prim]), translation=[0.0, 0.0, 3.0])
    floor = next(p for p in meshes[doc["nodes"][box]["mesh"]]["primitives"]
                 if "baseColorTexture" in materials[p["material"]].get("pbrMetallicRoughness", {}))
    image = doc["images"][0]
    iv = doc["bufferViews"][image["bufferView"]]
    image_bytes = bytes(binary[iv.get("byteOffset", 0) : iv.get("byteOffset", 0) + iv["byteLength"]])
    doc["images"].append({"bufferView": add_view(doc, binary, image_bytes), "mimeType": image["mimeType"]})
    doc["textures"].append(dict(doc["textures"][0], source=len(doc["images"]) - 1))
    m = json.loads(json.dumps(materials[floor["material"]]))
    m["pbrMetallicRoughness"]["baseColorTexture"]["index"] = len(doc["textures"]) - 1
    materials.append(m)
    floor["material"] = len(materials) - 1
    # Zero-filled illuminance.
    normal = read_accessor(doc, binary, prim["attributes"]["NORMAL"])
    e = read_accessor(doc, binary, prim["attributes"]["_ILLUMINANCE"]).astype(np.float64)
    e[normal[:, 1] < 0.5] = 0.0
    dark_attributes = dict(prim["attributes"], _ILLUMINANCE=add_float_accessor(doc, binary, e, "VEC3"))
    dark = node(name="Dark", mesh=mesh("BlocksDark", [dict(prim, attributes=dark_attributes)]),
                translation=[0.0, 0.0, -3.0])
    # Unused: a material, a texture, a mesh on a node that no scene holds (inside the box).
    materials.append({"name": "Unused", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.9, 1.0]}})
    doc["textures"].append({"source": 0})
    orphan = mesh("Orphan", [dict(prim, material=len(materials) - 1)])
    node(name="OrphanNode", mesh=orphan, translation=[0.0, 1.0, 0.0])
    rig = node(name="Rig", translation=[0.5, 0.0, -1.0], rotation=quat_y(30.0),
               children=[box, blocks, group, dup, dark])
    scene = doc["scenes"][doc.get("scene", 0)]
    scene["nodes"] = [rig] + [n for n in scene["nodes"] if n not in (box, blocks)]
    write_glb(dst, doc, binary)


def color0_scale(doc, binary, white):
    """The smallest illuminance `scale` whose clipping shows nowhere under the linear tone map
    with this white point (cd/m2, luminance): a vertex of a primitive whose base colour is at
    least rho (every channel, textures included) displays white once E >= pi * white / rho, so
    scale = max over primitives of min(their largest E, pi * white / rho). (pi * white alone
    would darken the ceiling over the Cornell box's lamp: 39.4 dB with 16 bits.)"""
    g = Gltf.__new__(Gltf)
    g.doc, g.buffers = doc, [bytes(binary)]
    scale = 0.0
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            if "_ILLUMINANCE" not in prim["attributes"]:
                continue
            pbr = doc["materials"][prim["material"]].get("pbrMetallicRoughness", {}) if "material" in prim else {}
            rho = min(pbr.get("baseColorFactor", [1, 1, 1, 1])[:3])
            if "baseColorTexture" in pbr:
                image = np.asarray(g.image(doc["textures"][pbr["baseColorTexture"]["index"]]["source"]))
                rho *= float(srgb_decode(image.min() / 255.0))
            e = g.accessor(prim["attributes"]["_ILLUMINANCE"]).max()
            scale = max(scale, min(float(e), math.pi * white / max(rho, 1e-6)))
    return scale


def illuminance_as_color0(src, dst, context, accessor):
    """_ILLUMINANCE replaced by COLOR_0: E / scale clipped to [0, 1] (glTF's range for vertex
    colours), scale from color0_scale() and the reference bake's white point, so the clipping
    shows nowhere; accessor(doc, binary, values) adds the colours' accessor and returns its index.
    Baked with COLOR0_BAKE; sets context["color0_scale"]."""
    doc, binary = read_glb(src)
    scale = context["color0_scale"] = color0_scale(doc, binary, context["white"])
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            attributes = prim["attributes"]
            if "_ILLUMINANCE" not in attributes:
                continue
            e = read_accessor(doc, binary, attributes.pop("_ILLUMINANCE")).astype(np.float64)
            if e.shape[1] == 1:
                e = np.repeat(e, 3, axis=1)
            attributes["COLOR_0"] = accessor(doc, binary, np.clip(e[:, :3] / scale, 0, 1))
    write_glb(dst, doc, binary)


def to_color0(src, dst, context):
    """COLOR_0 in normalized UNSIGNED_SHORT VEC3 (16 bits step 0.035 lux on the Cornell box: a
    lossless control for the 8-bit variants); see illuminance_as_color0."""
    def unsigned_short(doc, binary, values):
        c = np.zeros((len(values), 4), dtype="<u2")  # VEC3 in 8-byte strides: glTF aligns elements to 4 bytes
        c[:, :3] = np.round(values * 65535)
        view = add_view(doc, binary, c.tobytes(), 34962)
        doc["bufferViews"][view]["byteStride"] = 8
        doc["accessors"].append(
            {"bufferView": view, "componentType": 5123, "normalized": True, "count": len(c), "type": "VEC3"}
        )
        return len(doc["accessors"]) - 1
    illuminance_as_color0(src, dst, context, unsigned_short)


def to_color0_float(src, dst, context):
    """COLOR_0 in FLOAT VEC3 (glTF bounds FLOAT colours to 0..1 too, so --illuminance-scale
    applies as to the normalized ones); see illuminance_as_color0."""
    illuminance_as_color0(
        src, dst, context, lambda doc, binary, values: add_float_accessor(doc, binary, values, "VEC3"))


def displacement(p, n):
    """A per-vertex offset, m: 5 cm along the normal plus up to 3 cm varying over the surface."""
    wave = np.stack([np.sin(5 * p[:, 1] + 1), np.cos(4 * p[:, 2]), np.sin(3 * p[:, 0] + 2)], axis=1)
    return 0.05 * n + 0.03 * wave


def morphed(weights):
    """Every primitive's POSITION moved by -d (see displacement) and a POSITION morph target put
    back: on Blocks +d at the mesh's default weight 1; on Box +2d at the node's weight 0.5 over
    the mesh's 0.25 (the node's weights win). The shape shown is the input's. weights=False: the
    targets without any weights (all 0), so the moved base shape is shown (a control)."""
    def edit(src, dst, context):
        doc, binary = read_glb(src)
        names = {n.get("name"): i for i, n in enumerate(doc["nodes"])}
        for name, factor, mesh_weights, node_weights in (("Blocks", 1.0, [1.0], None), ("Box", 2.0, [0.25], [0.5])):
            node = doc["nodes"][names[name]]
            mesh = doc["meshes"][node["mesh"]]
            for prim in mesh["primitives"]:
                attributes = prim["attributes"]
                p = read_accessor(doc, binary, attributes["POSITION"]).astype(np.float64)
                d = displacement(p, read_accessor(doc, binary, attributes["NORMAL"]).astype(np.float64))
                attributes["POSITION"] = add_float_accessor(doc, binary, p - d, "VEC3")
                prim["targets"] = [{"POSITION": add_float_accessor(doc, binary, factor * d, "VEC3")}]
            if weights:
                mesh["weights"] = mesh_weights
                if node_weights is not None:
                    node["weights"] = node_weights
        write_glb(dst, doc, binary)

    edit.__name__ = "morph targets" + ("" if weights else ", no weights")
    return edit


def quat(axis, degrees):
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(math.sin(h) * axis).tolist(), math.cos(h)]


def skinned(bind):
    """The Blocks mesh skinned to two joints under a "Skeleton" node, each joint translated,
    rotated (and the second scaled), the inverse bind matrices the inverses of the joints' world
    matrices, so the pose is the input's whatever the weights: 0.3-0.7 on the first joint, the
    rest on the second, varying per vertex. The Blocks node gets a bogus translation, which glTF
    says a skinned mesh ignores. bind=False: identity inverse bind matrices (a control)."""
    def edit(src, dst, context):
        doc, binary = read_glb(src)
        nodes = doc["nodes"]
        blocks = next(i for i, n in enumerate(nodes) if n.get("name") == "Blocks")
        second = len(nodes)
        nodes.append({"name": "Joint1", "translation": [0.6, 0.3, -0.4], "rotation": quat([1, 2, 0.5], 35.0),
                      "scale": [1.25, 1.25, 1.25]})
        nodes.append({"name": "Joint0", "translation": [-0.3, 0.5, 0.2], "rotation": quat([1, 0, 0], -20.0),
                      "children": [second]})
        nodes.append({"name": "Skeleton", "translation": [0.4, -0.2, 0.3], "rotation": quat_y(25.0),
                      "children": [second + 1]})
        joints, root = [second + 1, second], second + 2
        scene = doc["scenes"][doc.get("scene", 0)]
        scene["nodes"].append(root)
        g = Gltf.__new__(Gltf)
        g.doc, g.buffers = doc, [bytes(binary)]
        world = g.world_matrices()
        ibm = np.stack([np.linalg.inv(world[j]) if bind else np.eye(4) for j in joints])
        # Column-major, as glTF stores matrices.
        data = np.ascontiguousarray(ibm.transpose(0, 2, 1), dtype="<f4").reshape(-1, 16)
        doc["accessors"].append({"bufferView": add_view(doc, binary, data.tobytes()), "componentType": 5126,
                                 "count": len(joints), "type": "MAT4"})
        doc.setdefault("skins", []).append(
            {"name": "Rig", "joints": joints, "skeleton": root, "inverseBindMatrices": len(doc["accessors"]) - 1})
        node = nodes[blocks]
        node["skin"] = len(doc["skins"]) - 1
        node["translation"] = [0.0, 3.0, 0.0]
        for prim in doc["meshes"][node["mesh"]]["primitives"]:
            p = read_accessor(doc, binary, prim["attributes"]["POSITION"]).astype(np.float64)
            w = 0.5 + 0.2 * np.sin(7 * p[:, 0] + 3 * p[:, 1] + 5 * p[:, 2])
            weights = np.zeros((len(p), 4), dtype="<f4")
            weights[:, 0] = w
            weights[:, 1] = 1 - weights[:, 0]
            index = np.zeros((len(p), 4), dtype="u1")
            index[:, 1] = 1
            view = add_view(doc, binary, index.tobytes(), 34962)
            doc["accessors"].append({"bufferView": view, "componentType": 5121, "count": len(p), "type": "VEC4"})
            prim["attributes"]["JOINTS_0"] = len(doc["accessors"]) - 1
            prim["attributes"]["WEIGHTS_0"] = add_float_accessor(doc, binary, weights, "VEC4")
        write_glb(dst, doc, binary)

    edit.__name__ = "skin" + ("" if bind else ", identity inverse bind matrices")
    return edit


# The transform texture_transformed() puts on base colour textures: every parameter away from
# its default, the scales unequal (a transposed rotation, or scale applied before rotation
# instead of after, shows).
TEXTURE_TRANSFORM = {"offset": [0.25, -0.5], "rotation": 0.7, "scale": [2.0, 0.5]}


def texture_transform_inverse(uv, t):
    """The UVs that KHR_texture_transform `t` maps to `uv`. The extension's matrix is
    T(offset) . R(rotation) . S(scale) with R = [[cos, sin], [-sin, cos]] (rows): u' = ox + cos
    sx u + sin sy v, v' = oy - sin sx u + cos sy v. That is what its example JSON says (offset
    [0, 1], rotation pi/2, scale 0.5 takes the lower left quadrant, v down) and what three.js,
    Babylon.js and the TextureTransformTest sample model do; the README's GLSL listing, read
    column-major, is the transpose (KhronosGroup/glTF issue 1563). Inverse: S^-1 R^T (uv - o)."""
    (ox, oy), r, (sx, sy) = t["offset"], t["rotation"], t["scale"]
    c, s = math.cos(r), math.sin(r)
    du, dv = uv[:, 0] - ox, uv[:, 1] - oy
    return np.stack([(c * du - s * dv) / sx, (s * du + c * dv) / sy], axis=1)


def texture_transformed(extension):
    """Every primitive whose material has a base colour texture gets, for the coordinate set that
    texture reads, the inverse of TEXTURE_TRANSFORM's UVs (FLOAT), and the material's
    baseColorTexture gets that transform as KHR_texture_transform (used and required: without
    it the file shows other texels), so the texels shown are the input's. extension=False: the
    same UVs without the extension (a control)."""
    def edit(src, dst, context):
        doc, binary = read_glb(src)
        textured = set()
        for mesh in doc["meshes"]:
            for prim in mesh["primitives"]:
                info = doc["materials"][prim["material"]].get("pbrMetallicRoughness", {}).get("baseColorTexture") \
                    if "material" in prim else None
                if info is None:
                    continue
                semantic = f"TEXCOORD_{info.get('texCoord', 0)}"
                uv = read_accessor(doc, binary, prim["attributes"][semantic]).astype(np.float64)
                prim["attributes"][semantic] = add_float_accessor(
                    doc, binary, texture_transform_inverse(uv, TEXTURE_TRANSFORM), "VEC2")
                textured.add(prim["material"])
        if not textured:
            raise SystemExit(f"interop: {src}: no primitive with a base colour texture")
        if extension:
            for m in textured:
                info = doc["materials"][m]["pbrMetallicRoughness"]["baseColorTexture"]
                info.setdefault("extensions", {})["KHR_texture_transform"] = dict(TEXTURE_TRANSFORM)
            for key in ("extensionsUsed", "extensionsRequired"):
                doc[key] = sorted(set(doc.get(key, [])) | {"KHR_texture_transform"})
        write_glb(dst, doc, binary)

    edit.__name__ = "UVs under KHR_texture_transform" + ("" if extension else ", the extension dropped")
    return edit


def scaled_illuminance(factor):
    def edit(src, dst, context):
        doc, binary = read_glb(src)
        for mesh in doc["meshes"]:
            for prim in mesh["primitives"]:
                e = read_accessor(doc, binary, prim["attributes"]["_ILLUMINANCE"]) * factor
                prim["attributes"]["_ILLUMINANCE"] = add_float_accessor(
                    doc, binary, e, {1: "SCALAR", 3: "VEC3", 4: "VEC4"}[e.shape[1]])
        write_glb(dst, doc, binary)

    edit.__name__ = f"illuminance x {factor:g}"
    return edit


def without_node(name):
    def edit(src, dst, context):
        doc, binary = read_glb(src)
        index = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)
        for scene in doc["scenes"]:
            scene["nodes"] = [n for n in scene["nodes"] if n != index]
        write_glb(dst, doc, binary)

    edit.__name__ = f"without node {name}"
    return edit


EDITS = {"make_rig": make_rig}

# The independent decoder: glTF Transform's reader with Google's Draco decoder and
# meshoptimizer's, WebP images turned into PNG by sharp (libwebp), written without the
# compression extensions.
DECODE_JS = r"""
const { NodeIO } = require('@gltf-transform/core');
const { ALL_EXTENSIONS } = require('@gltf-transform/extensions');
const draco3d = require('draco3dgltf');
const { MeshoptDecoder } = require('meshoptimizer');
const sharp = require('sharp');
(async () => {
  const [input, output] = process.argv.slice(2);
  await MeshoptDecoder.ready;
  const io = new NodeIO().registerExtensions(ALL_EXTENSIONS).registerDependencies({
    'draco3d.decoder': await draco3d.createDecoderModule(),
    'meshopt.decoder': MeshoptDecoder,
  });
  const doc = await io.read(input);
  for (const texture of doc.getRoot().listTextures()) {
    if (texture.getMimeType() === 'image/webp') {
      texture.setImage(new Uint8Array(await sharp(Buffer.from(texture.getImage())).png().toBuffer()));
      texture.setMimeType('image/png');
      if (texture.getURI()) texture.setURI(texture.getURI().replace(/\.webp$/i, '.png'));
    }
  }
  const drop = ['KHR_draco_mesh_compression', 'EXT_meshopt_compression', 'EXT_texture_webp'];
  for (const ext of doc.getRoot().listExtensionsUsed()) {
    if (drop.includes(ext.extensionName)) ext.dispose();
  }
  await io.write(output, doc);
})().catch((e) => { console.error(String(e)); process.exit(1); });
"""


# ============================================================================================
# The measure
# ============================================================================================


class Bake:
    """A bake's scene.gltf as a viewer shows it: world triangles, their UVs, the atlases."""

    def __init__(self, outdir):
        out = OutputScene(outdir)
        self.corners = out.corners
        self.uv = out.uv
        self.atlas = out.atlas
        decode = srgb_decode(np.arange(256) / 255.0)
        self.linear = [decode[image] for _, image in out.atlases]
        cross = np.cross(self.corners[:, 1] - self.corners[:, 0], self.corners[:, 2] - self.corners[:, 0])
        self.double_area = np.linalg.norm(cross, axis=1)
        self.normal = cross / np.maximum(self.double_area, 1e-30)[:, None]
        self.area = float(self.double_area.sum() / 2)
        self._tree = None

    def display(self, face, bary):
        """8-bit levels (not rounded) shown at barycentric points of triangles `face`."""
        uv = np.einsum("ni,nij->nj", bary, self.uv[face])
        linear = np.empty((len(face), 3))
        for a, image in enumerate(self.linear):
            sel = self.atlas[face] == a
            linear[sel] = bilinear(image, uv[sel], CLAMP, CLAMP)
        return srgb_encode(np.clip(linear, 0.0, 1.0)) * 255.0

    def sample(self, n, seed):
        rng = np.random.default_rng(seed)
        p = self.double_area / self.double_area.sum()
        face = rng.choice(len(p), size=n, p=p)
        r1, r2 = rng.random(n), rng.random(n)
        s = np.sqrt(r1)
        bary = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
        points = np.einsum("ni,nij->nj", bary, self.corners[face])
        return face, bary, points

    def nearest(self, other, face, points, tolerance):
        """For each of `points` (on triangles `face` of the bake `other`), the closest point of
        this bake's triangles that face the same way (normals within 60 degrees) within
        `tolerance`: (point indices found, triangle, barycentric). Candidates per triangle of
        `other`: this bake's triangles whose bounds meet its bounds grown by the tolerance
        (rtree); then per point the candidates whose plane is within the tolerance, the nearest
        of those the point projects into, else the exact closest point (trimesh)."""
        import trimesh

        if self._tree is None:
            c = self.corners
            self._tree = trimesh.util.bounds_tree(np.concatenate([c.min(axis=1), c.max(axis=1)], axis=1))
        # Group the points by their triangle and a cell of CELL_M: one bounds query per group.
        cell = np.floor(points / CELL_M).astype(np.int64)
        cell -= cell.min(axis=0)
        key = ((face.astype(np.int64) * (cell[:, 0].max() + 1) + cell[:, 0]) * (cell[:, 1].max() + 1) + cell[:, 1]) \
            * (cell[:, 2].max() + 1) + cell[:, 2]
        order = np.argsort(key, kind="stable")
        first_of = np.flatnonzero(np.r_[True, key[order][1:] != key[order][:-1]])
        group = np.empty(len(points), dtype=np.int64)
        group[order] = np.repeat(np.arange(len(first_of)), np.diff(np.r_[first_of, len(points)]))
        lo = np.minimum.reduceat(points[order], first_of)
        hi = np.maximum.reduceat(points[order], first_of)
        gface = face[order][first_of]
        tri, counts = self._tree.intersection_v(lo - tolerance, hi + tolerance)
        owner = np.repeat(np.arange(len(first_of)), counts.astype(np.int64))
        tri = tri.astype(np.int64)
        facing = np.einsum("ij,ij->i", other.normal[gface[owner]], self.normal[tri]) > 0.5
        owner, tri = owner[facing], tri[facing]  # sorted by owner already
        start = np.searchsorted(owner, np.arange(len(first_of)))
        count = np.searchsorted(owner, np.arange(len(first_of)), side="right") - start
        n = count[group]
        pidx = np.repeat(np.arange(len(points)), n)
        offset = np.arange(len(pidx)) - np.repeat(np.cumsum(n) - n, n)
        ids = tri[start[group][pidx] + offset]
        # Planes within the tolerance; inside the triangle: the projection is the closest point.
        p = points[pidx]
        d = np.einsum("ij,ij->i", p - self.corners[ids, 0], self.normal[ids])
        near = np.abs(d) <= tolerance
        pidx, ids, p, d = pidx[near], ids[near], p[near], d[near]
        projected = p - d[:, None] * self.normal[ids]
        with np.errstate(divide="ignore", invalid="ignore"):
            b = trimesh.triangles.points_to_barycentric(self.corners[ids], projected)
        inside = (b >= -1e-9).all(axis=1)
        dist = np.abs(d)
        # A point inside a candidate at plane distance |d| needs no exact distance to the others
        # whose plane distance (a lower bound of their distance) is not below it (0.1 um slack).
        best = np.full(len(points), np.inf)
        np.minimum.at(best, pidx[inside], dist[inside])
        keep = inside | (dist < best[pidx] - 1e-7)
        pidx, ids, p, dist, inside, projected = pidx[keep], ids[keep], p[keep], dist[keep], inside[keep], projected[keep]
        outside = ~inside
        closest = projected
        if outside.any():
            closest[outside] = trimesh.triangles.closest_point(self.corners[ids[outside]], p[outside])
            dist[outside] = np.linalg.norm(closest[outside] - p[outside], axis=1)
        order = np.lexsort((dist, pidx))
        pidx, ids, dist, closest = pidx[order], ids[order], dist[order], closest[order]
        first = np.ones(len(pidx), dtype=bool)
        first[1:] = pidx[1:] != pidx[:-1]
        first &= dist <= tolerance
        pidx, ids, closest = pidx[first], ids[first], closest[first]
        b = trimesh.triangles.points_to_barycentric(self.corners[ids], closest)
        b = np.clip(b, 0.0, 1.0)
        b /= b.sum(axis=1, keepdims=True)
        return pidx, ids, b


def compare(variant, reference, samples=SAMPLES, seed=SEED, tolerance=TOLERANCE_M):
    """PSNR (8-bit levels) of the variant bake's display against the reference bake's at the
    nearest point; sampling noise (1 sigma, delta method), unlocated fraction, area change."""
    face, bary, points = variant.sample(samples, seed)
    shown = variant.display(face, bary)
    found, rface, rbary = reference.nearest(variant, face, points, tolerance)
    diff = shown[found] - reference.display(rface, rbary)
    squares = (diff**2).sum(axis=1)
    mse = squares.mean() / 3 if len(squares) else float("inf")
    # No point located (the whole surface moved): 0 dB, the unlocated fraction says why.
    psnr = 99.0 if mse == 0 else 0.0 if math.isinf(mse) else min(99.0, 10 * math.log10(255.0**2 / mse))
    sigma = 10 / math.log(10) * squares.std() / max(squares.mean(), 1e-30) / math.sqrt(len(squares)) \
        if len(squares) else float("nan")
    return {
        "psnr": psnr,
        "sigma": float(sigma),
        "unlocated": 1 - len(found) / samples,
        "area_change": variant.area / reference.area - 1,
        "p999": float(np.quantile(np.abs(diff).max(axis=1), 0.999)) if len(diff) else float("nan"),
    }


# ============================================================================================
# Running it
# ============================================================================================


def same_output(a, b):
    """Whether two bakes wrote the same scene.gltf, scene.bin and atlases, byte for byte."""
    def files(d):
        return sorted(f for f in os.listdir(d) if f.startswith("atlas_") or f in ("scene.gltf", "scene.bin"))

    if files(a) != files(b):
        return False
    return all(open(os.path.join(a, f), "rb").read() == open(os.path.join(b, f), "rb").read() for f in files(a))


class Runner:
    def __init__(self, args):
        self.args = args
        self.work = args.workdir
        self.bin = os.path.abspath(args.lumatlas)
        self.tools = os.path.abspath(args.tools)
        self.cache = {}  # (sha256 of the file, bake args) -> (rc, stderr, outdir)
        self.bakes = {}  # outdir -> Bake
        self.references = {}
        self.counter = 1
        self.bake_count = 0
        self.bake_seconds = 0.0
        self.tool_seconds = 0.0
        self.measure_seconds = 0.0
        self.decoder = os.path.join(self.work, "decode.cjs")
        with open(self.decoder, "w") as f:
            f.write(DECODE_JS)

    def run_tool(self, argv, log):
        t0 = time.time()
        env = dict(os.environ, NODE_PATH=os.path.join(self.tools, "node_modules"))
        p = subprocess.run(argv, capture_output=True, text=True, env=env)
        self.tool_seconds += time.time() - t0
        with open(log, "a") as f:
            f.write("$ " + " ".join(argv) + "\n" + p.stdout + p.stderr)
        return p.returncode, (p.stderr.strip().splitlines() or p.stdout.strip().splitlines() or [""])[-1]

    def bake(self, path, extra, tag):
        """(rc, first stderr line, outdir); identical files with identical options bake once."""
        digest = hashlib.sha256(open(path, "rb").read()).hexdigest()
        key = (digest, tuple(extra))
        if key in self.cache:
            return self.cache[key]
        outdir = os.path.join(self.work, "bake_" + tag)
        t0 = time.time()
        p = subprocess.run([self.bin, "bake", path, "-o", outdir] + BAKE + list(extra), capture_output=True, text=True)
        self.bake_seconds += time.time() - t0
        self.bake_count += 1
        first = (p.stderr.strip().splitlines() or [""])[0].replace(path, "INPUT")
        self.cache[key] = (p.returncode, first, outdir)
        return self.cache[key]

    def load(self, outdir):
        if outdir not in self.bakes:
            self.bakes[outdir] = Bake(outdir)
        return self.bakes[outdir]

    def measure(self, variant_dir, reference_dir):
        if same_output(variant_dir, reference_dir):
            return {"psnr": 99.0, "sigma": 0.0, "unlocated": 0.0, "area_change": 0.0, "p999": 0.0, "identical": True}
        t0 = time.time()
        m = compare(self.load(variant_dir), self.load(reference_dir), self.args.samples)
        self.measure_seconds += time.time() - t0
        return m

    def reference(self, name):
        """The input file, its reference bake, the floor (the --packer rect bake against it)."""
        if name in self.references:
            return self.references[name]
        sample, edit = INPUTS[name]
        path = os.path.join(ROOT, sample)
        if edit is not None:
            made = os.path.join(self.work, f"{name}.glb")
            EDITS[edit](path, made, {})
            path = made
        rc, err, ref = self.bake(path, [], f"{name}_reference")
        if rc != 0:
            raise SystemExit(f"interop: the reference bake of {name} failed (exit {rc}): {err}")
        report = json.load(open(os.path.join(ref, "report.json")))
        white = float(report["tonemap"]["white"])
        pinned = [a.format(white=f"{white:.9g}") for a in PINNED]
        rc, err, rect = self.bake(path, ["--packer", "rect"] + pinned, f"{name}_rect")
        if rc != 0:
            raise SystemExit(f"interop: the --packer rect bake of {name} failed (exit {rc}): {err}")
        floor = self.measure(rect, ref)
        self.references[name] = {
            "path": path, "dir": ref, "floor": floor, "white": white,
            "self_psnr": report["error"]["psnr"],
        }
        return self.references[name]

    def variant(self, v):
        ref = self.reference(v.input)
        result = {"name": v.name, "input": v.input, "steps": " | ".join(describe_step(s) for s in v.steps)}
        # Files are named by the variant's position, not its name: an error message quoting the
        # path must not match an expected text ("gltfpack") by accident.
        tag = f"v{self.counter:02d}"
        self.counter += 1
        log = os.path.join(self.work, f"{tag}.log")
        current = ref["path"]
        for k, step in enumerate(v.steps):
            out = os.path.join(self.work, f"{tag}.{k}.glb")
            if step[0] == "python":
                step[1](current, out, ref)
            else:
                if step[0] == "gltf-transform":
                    argv = [os.path.join(self.tools, "node_modules/.bin/gltf-transform"), step[1], current, out] + step[2]
                else:
                    argv = [os.path.join(self.tools, "node_modules/.bin/gltfpack"), "-i", current, "-o", out] + step[1]
                rc, last = self.run_tool(argv, log)
                if rc != 0 or not os.path.isfile(out):
                    result.update(rc=None, err=f"{describe_step(step)} failed (exit {rc}): {last}")
                    return result
            current = out
        scale = ref.get("color0_scale", 1.0)
        extra = [a.format(scale=f"{scale:.9g}", white=f"{ref['white']:.9g}") for a in PINNED + v.bake]
        rc, err, outdir = self.bake(current, extra, tag)
        result.update(rc=rc, err=err, size=os.path.getsize(current))
        if v.proof is not None:
            what, predicate = v.proof
            if not predicate(Gltf(current).doc, Gltf(ref["path"]).doc):
                result["proof_failed"] = f"the tool did not do its work: no {what}"
        if rc == 0:
            result["m"] = self.measure(outdir, ref["dir"])
        if v.twin:
            twin = os.path.join(self.work, f"{tag}.decoded.glb")
            trc, last = self.run_tool(["node", self.decoder, current, twin], log)
            if trc != 0:
                result["twin_err"] = f"the independent decoder failed: {last}"
                return result
            trc, terr, tdir = self.bake(twin, extra, tag + "_decoded")
            if trc != 0:
                result["twin_err"] = f"the bake of the decoded twin failed (exit {trc}): {terr}"
                return result
            result["twin"] = self.measure(tdir, ref["dir"])
            if rc == 0:
                result["vs_twin"] = self.measure(outdir, tdir)
        return result


def verdict(v, r, floor):
    """A list of what does not match the expectation (empty: it matches)."""
    if v.expect.kind == "detected":
        if r.get("rc") != 0:
            return [f"the control did not bake (exit {r.get('rc')}): {r.get('err')}"]
        r["detected"] = checks(v, r, floor)
        return [] if r["detected"] else ["the measure passed a broken bake"]
    return checks(v, r, floor)


def checks(v, r, floor):
    e = v.expect
    problems = [r["proof_failed"]] if "proof_failed" in r else []
    if r.get("rc") is None:
        return [r["err"]]
    if e.kind == "fails":
        if r["rc"] != e.code:
            problems.append(f"exit {r['rc']}, expected {e.code}" + (f" ({r['err']})" if r["err"] else ""))
        elif e.text.lower() not in r["err"].lower():
            problems.append(f"message lacks '{e.text}': {r['err']}")
        return problems
    if r["rc"] != 0:
        return problems + [f"exit {r['rc']}: {r['err']}"]
    m = r["m"]
    bar = e.min_psnr if e.kind == "lossy" else floor["psnr"] - FLOOR_MARGIN_DB
    if m["psnr"] < bar:
        problems.append(f"PSNR {m['psnr']:.2f} dB < {bar:.2f} dB")
    if m["unlocated"] > MAX_UNLOCATED:
        problems.append(f"{m['unlocated']:.2%} of its points are not on the reference's surface")
    if abs(m["area_change"]) > MAX_AREA_CHANGE:
        problems.append(f"surface area {m['area_change']:+.2%} against the reference")
    if v.twin:
        if "twin_err" in r:
            problems.append(r["twin_err"])
        elif r["vs_twin"]["psnr"] < floor["psnr"] - FLOOR_MARGIN_DB:
            problems.append(
                f"against the independently decoded twin {r['vs_twin']['psnr']:.2f} dB < "
                f"{floor['psnr'] - FLOOR_MARGIN_DB:.2f} dB (floor - {FLOOR_MARGIN_DB:g})"
            )
    return problems


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lumatlas", required=True, help="the lumatlas binary")
    parser.add_argument("--tools", required=True, help="npm prefix with gltf-transform and gltfpack")
    parser.add_argument("--workdir", help="folder for the variants and bakes (default: a new temporary one)")
    parser.add_argument("--keep", action="store_true", help="keep the work folder when everything matches")
    parser.add_argument("--only", help="comma-separated variant names to run")
    parser.add_argument("--samples", type=int, default=SAMPLES, help=f"points per comparison (default {SAMPLES})")
    parser.add_argument("--allow-pending", action="store_true",
                        help="report mismatches of variants marked pending without failing")
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args()
    for tool in ("gltf-transform", "gltfpack"):
        if not os.access(os.path.join(args.tools, "node_modules/.bin", tool), os.X_OK):
            parser.error(f"--tools {args.tools}: no node_modules/.bin/{tool} (scripts/interop.sh installs it)")
    if not os.access(args.lumatlas, os.X_OK):
        parser.error(f"--lumatlas {args.lumatlas}: not an executable")
    chosen = variants()
    if args.only:
        names = args.only.split(",")
        unknown = set(names) - {v.name for v in chosen}
        if unknown:
            parser.error(f"--only: unknown variants {', '.join(sorted(unknown))}")
        chosen = [v for v in chosen if v.name in names]
    temporary = args.workdir is None
    args.workdir = args.workdir or tempfile.mkdtemp(prefix="lumatlas-interop-")
    os.makedirs(args.workdir, exist_ok=True)
    t0 = time.time()
    runner = Runner(args)
    results = []
    for v in chosen:
        t = time.time()
        r = runner.variant(v)
        r["seconds"] = time.time() - t
        r["problems"] = verdict(v, r, runner.references[v.input]["floor"])
        results.append(r)
        print(f"interop: {v.name}: {'ok' if not r['problems'] else 'MISMATCH'} ({r['seconds']:.1f} s)", file=sys.stderr)
    total = time.time() - t0

    print("Noise floors (the --packer rect bake against the reference, same measure; 1 sigma of sampling):")
    for name, ref in runner.references.items():
        f = ref["floor"]
        print(f"  {name:8s} {f['psnr']:6.2f} dB +-{f['sigma']:.2f} (unlocated {f['unlocated']:.3%}, area "
              f"{f['area_change']:+.3%}); white {ref['white']:.6g}; the reference's own report.json error "
              f"{ref['self_psnr']:.2f} dB")
    width = max([22] + [len(v.name) for v in chosen])
    header = (f"{'variant':{width}s} {'input':8s} {'exit':>4s} {'PSNR':>6s} {'twin':>6s} {'vs twin':>7s}  "
              f"{'expected':32s} verdict")
    print(header)
    print("-" * len(header))
    failures = 0
    for v, r in zip(chosen, results):
        floor = runner.references[v.input]["floor"]["psnr"]
        m, tw, vt = r.get("m"), r.get("twin"), r.get("vs_twin")
        cell = lambda x: f"{x['psnr']:6.2f}" if x else f"{'-':>6s}"  # noqa: E731
        e = v.expect
        if e.kind == "lossless":
            expected = f"bakes, >= {floor - FLOOR_MARGIN_DB:.2f} (floor-{FLOOR_MARGIN_DB:g})"
        elif e.kind == "lossy":
            expected = f"bakes, lossy, >= {e.min_psnr:.2f}"
        elif e.kind == "detected":
            expected = f"rejected (< {floor - FLOOR_MARGIN_DB:.2f} or coverage)"
        else:
            expected = f"exit {e.code}, \"{e.text}\""
        if v.twin:
            expected += " +twin"
        if not r["problems"]:
            word = "ok" + (" (drop its pending note)" if v.pending else "")
        elif v.pending and args.allow_pending:
            word = "PENDING"
        else:
            word = "MISMATCH" + (" (pending)" if v.pending else "")
            failures += 1
        rc = "-" if r.get("rc") is None else str(r["rc"])
        print(f"{v.name:{width}s} {v.input:8s} {rc:>4s} {cell(m)} {cell(tw)} {cell(vt):>7s}  {expected:32s} {word}")
        if r.get("err") and r.get("rc") != 0:
            print(f"{'':{width + 2}s}stderr: {r['err'][:140]}")
    print(f"PSNR: the variant's bake against the reference bake (dB, {args.samples} points); twin: the variant "
          "decoded by glTF Transform, written uncompressed and baked, against the reference; vs twin: the "
          "variant's bake against the twin's (bar: the floor's). 99: the same files.")
    for v, r in zip(chosen, results):
        if r.get("detected"):
            print(f"Control {v.name} rejected: {'; '.join(r['detected'])}")
    mismatched = [(v, r) for v, r in zip(chosen, results) if r["problems"]]
    if mismatched:
        print("Mismatches:")
        for v, r in mismatched:
            print(f"  {v.name}: {'; '.join(r['problems'])}" + (f" [pending: {v.pending}]" if v.pending else ""))
    print(f"Runtime {total:.1f} s: {runner.bake_count} bakes {runner.bake_seconds:.1f} s, tools "
          f"{runner.tool_seconds:.1f} s, measures {runner.measure_seconds:.1f} s. Work folder: {args.workdir}"
          + (" (removed)" if failures == 0 and temporary and not args.keep else ""))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"floors": {k: r["floor"] for k, r in runner.references.items()}, "results": results,
                       "seconds": total}, f, indent=1, default=str)
    if failures == 0 and temporary and not args.keep:
        shutil.rmtree(args.workdir, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
