#!/usr/bin/env python3
"""Check a `--gltf-mode lightmap` output with other people's tools: trimesh loads the scene with
its input textures on TEXCOORD_0, and every primitive carries atlas UVs on TEXCOORD_1 (inside
[0, 1]) into a lightmap texture attached by MOZ_lightmap, whose image Pillow opens at a
power-of-two size, with its RGBE twin (LUMATLAS_texture_rgbe) an RGBA PNG of the same size. Triangle counts must match report.json.

Usage: scripts/check_lightmap.py OUTDIR   (run with the Python of scripts/python_env.sh)"""
import json
import os
import sys

import numpy as np
import trimesh
from PIL import Image

COMPONENTS = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}


def accessor(gltf, binary, index):
    a = gltf["accessors"][index]
    view = gltf["bufferViews"][a["bufferView"]]
    dtype = COMPONENTS[a["componentType"]]
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    count = a["count"] * WIDTH[a["type"]]
    return np.frombuffer(binary, dtype=dtype, count=count, offset=start).reshape(a["count"], -1)


def fail(message):
    raise SystemExit(f"check_lightmap: {message}")


def main():
    out = sys.argv[1]
    gltf = json.load(open(os.path.join(out, "scene.gltf")))
    binary = open(os.path.join(out, gltf["buffers"][0]["uri"]), "rb").read()
    report = json.load(open(os.path.join(out, "report.json")))

    # trimesh: the scene loads, with the input's base colour textures and their UVs.
    scene = trimesh.load(os.path.join(out, "scene.gltf"), force="scene")
    textured = [g for g in scene.geometry.values() if getattr(g.visual, "uv", None) is not None]
    with_images = [g for g in textured if getattr(g.visual.material, "baseColorTexture", None) is not None]
    faces = sum(len(g.faces) for g in scene.geometry.values())
    if faces != report["lightmap"]["triangles"]:
        fail(f"trimesh sees {faces} triangles, report.json says {report['lightmap']['triangles']}")
    if not with_images:
        fail("trimesh finds no base colour texture on TEXCOORD_0")

    # Both UV sets on every primitive; the lightmap behind MOZ_lightmap.
    lightmaps = set()
    for mesh in gltf["meshes"]:
        for primitive in mesh["primitives"]:
            attributes = primitive["attributes"]
            if "TEXCOORD_0" not in attributes or "TEXCOORD_1" not in attributes:
                fail(f"mesh {mesh.get('name')} lacks TEXCOORD_0 or TEXCOORD_1")
            uv1 = accessor(gltf, binary, attributes["TEXCOORD_1"])
            if uv1.min() < 0.0 or uv1.max() > 1.0:
                fail(f"mesh {mesh.get('name')}: TEXCOORD_1 outside [0, 1]")
            material = gltf["materials"][primitive["material"]]
            extension = material["extensions"]["MOZ_lightmap"]
            if extension["texCoord"] != 1 or not extension["intensity"] > 0:
                fail(f"material {material.get('name')}: MOZ_lightmap {extension}")
            texture = gltf["textures"][extension["index"]]
            twin = texture.get("extensions", {}).get("LUMATLAS_texture_rgbe", {}).get("source")
            lightmaps.add((texture["source"], twin))
    if report["lightmap"]["encoding"] == "rgbe" and any(t is None for _, t in lightmaps):
        fail("a lightmap texture lacks its LUMATLAS_texture_rgbe twin")
    for source, twin in sorted(lightmaps, key=str):
        uri = gltf["images"][source]["uri"]
        with Image.open(os.path.join(out, uri)) as image:
            w, h = image.size
            if w & (w - 1) or h & (h - 1):
                fail(f"{uri} is {w}x{h}, not a power of two")
        if twin is not None:
            twin_uri = gltf["images"][twin]["uri"]
            with Image.open(os.path.join(out, twin_uri)) as image:
                if image.size != (w, h) or image.mode != "RGBA":
                    fail(f"{twin_uri} is {image.mode} {image.size}, not RGBA {w}x{h} as {uri}")
    print(
        f"{out}: trimesh loads {len(scene.geometry)} meshes, {faces} triangles, "
        f"{len(with_images)} with base colour textures; {len(lightmaps)} lightmap(s) on TEXCOORD_1"
    )


if __name__ == "__main__":
    main()
