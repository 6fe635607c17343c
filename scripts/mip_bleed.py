#!/usr/bin/env python3
"""Mipmap bleeding in a bake's VRML, as view3dscene shows it (issue 23).

A VRML browser builds mipmaps of every ImageTexture; where a surface is seen small or at a grazing
angle, the lookup reads a coarse level whose texels average 2^L x 2^L atlas texels, and near a
chart's edge those include the gutter and the chart next to it. Where the gutter is too narrow for
the level, the neighbour's colour shows as a thin, dotted line along the chart's edge.

Comparing the mipmapped render with one without mipmaps does not isolate that: mipmaps also blur
fine texture (the floor's grout, the wood grain) and change its aliasing, as much as the bleeding
does (on the room, 483 pixels differ by more than 16 levels at --padding 16 against 1528 at
--mip-levels 0). So the reference is the same scene with mipmaps, every chart *isolated*: each chart has
a texture of its own, where the texels that are the chart's (those of its triangles and their
bilinear neighbours, and its share of the gutter) are the atlas's and every other texel is the
chart's nearest texel (its edge extended, as if its gutter were endless). The chart keeps its texel
offset modulo ALIGN (a power of two) and its texels per texture coordinate, so up to level
log2(ALIGN) = 8 every mip level averages the same blocks and the browser looks up the same levels:
mip blur and aliasing are the same in both renders, and what differs is exactly what other charts,
the far halves of the gutters and the free atlas space bring in. A pixel is bleeding where the two
renders differ by more than LEVELS levels (largest channel difference, 8 bits).

A third render, of the scene with atlases of texel coordinates (nearest texel, no mipmaps), gives
the atlas texel under every pixel and, from its differences between pixels, the mip level looked up
there (log2 of the texels a pixel spans). Bleeding at a level no gutter can hold (a thin strip seen
edge-on reads levels of 5-8 and more) is reported but, with --max-level L, not counted: the bake
bleeds when more than MAX_PIXELS pixels bleed at lookups of level <= L.

Usage:
  mip_bleed.py reference OUTDIR REFDIR [--own-radius R]
      Writes REFDIR/scene.wrl (OUTDIR/scene.wrl with each chart a Shape of its own, the
      Coordinate shared by DEF/USE), its textures REFDIR/chart_SS_CCC.png, REFDIR/charts.json,
      and REFDIR/texels.wrl with REFDIR/texels_NN.png. Charts: the faces connected by shared
      texture coordinate indices (merged where their texels touch). A chart's share of the gutter:
      the texels nearer to its texels than to any other chart's, at most R texels from them
      (default: half the narrowest gap between two charts in that atlas, rounded up: the bake's
      padding, less the one texel of it bilinear lookups read; free atlas space beyond is nobody's).
  mip_bleed.py judge RENDER.png REFERENCE.png DIAGNOSTIC.png [--texels TEXELS.png]
                     [--max-level L] [--expect-bleeding]
      RENDER, REFERENCE, TEXELS: view3dscene's renders of OUTDIR/scene.wrl, REFDIR/scene.wrl and
      REFDIR/texels.wrl at the same size from the same viewpoint (scripts/render_vrml.sh).
      Prints the bleeding pixels (by mip level, with TEXELS) and writes DIAGNOSTIC.png: the render
      with counted bleeding pixels red, others (above L) orange. --max-level needs --texels.
      Exit 0 when no bleeding is found (with --expect-bleeding: when it is), 1 otherwise, 2 on
      errors, among them a reference that does not match the render (more than MAX_CHANGED of the
      pixels bleeding: a broken reference, not bleeding).

Thresholds: LEVELS = 6, MAX_PIXELS = 20 (at 1280x960 and at 320x240), scripts/mip_bleed.sh's
--max-level 4. Measured on samples/room.glb from its first viewpoint, pixels bleeding at levels
<= 4 / at any level, and the lowest level seen bleeding:
  bake                1280x960               320x240
  --mip-levels 0      918 / 1056, from 2.2   86 / 506, from 2.9   (padding 2: the default before)
  --padding 8         15 / 370, from 3.9     1 / 187, from 3.9
  --padding 16        0 / 65, from 4.9       0 / 163, from 4.3
  --mip-levels 3      1 / 384, from 3.8      0 / 135, from 4.5   (the default)
  --mip-levels 4      0 / 148, from 4.6      0 / 319, from 4.8
  --mip-levels 5      0 / 0 (largest difference 2 levels)   0 / 116, from 6.5
Where nothing can bleed the two renders differ by at most 2 levels (the --mip-levels 5 bake at
1280x960, and both scenes rendered without mipmaps: at most 1); bleeding lines differ by up to
50-110 levels.
"""
import json
import re
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

LEVELS = 6
MAX_PIXELS = 20
MAX_CHANGED = 0.05
ALIGN = 256  # the reference's mip levels match the atlas's up to log2(ALIGN) = 8
MARGIN = 256  # texels of edge extension around a chart in its own texture
MIN_COVER = 0.10

# ---------------------------------------------------------------------------------------------
# A small VRML97 reader and writer: nodes, fields, MF values in brackets, DEF (no USE, no PROTO;
# lumatlas writes neither). Tokens are kept as written, so what is not changed is copied exactly.

TOKEN = re.compile(r'\s+|#[^\n]*|,|("(?:[^"\\]|\\.)*")|([\[\]{}])|([^\s\[\]{}"#,]+)')
KEYWORDS = {"TRUE", "FALSE", "NULL"}


class Node:
    def __init__(self, kind, fields, defname=None):
        self.kind, self.fields, self.defname = kind, fields, defname

    def get(self, name, default=None):
        for f, v in self.fields:
            if f == name:
                return v
        return default


def is_ident(t):
    return t not in KEYWORDS and re.match(r"[A-Za-z_]", t) is not None


def parse(text):
    toks = [a or b or c for a, b, c in TOKEN.findall(text) if a or b or c]
    pos = 0

    def node():
        nonlocal pos
        defname = None
        if toks[pos] == "DEF":
            defname, pos = toks[pos + 1], pos + 2
        if toks[pos] in ("USE", "PROTO", "EXTERNPROTO", "ROUTE"):
            raise SystemExit(f"mip_bleed: {toks[pos]} is not supported by this reader")
        kind = toks[pos]
        if toks[pos + 1] != "{":
            raise SystemExit(f"mip_bleed: expected '{{' after {kind}")
        pos += 2
        fields = []
        while toks[pos] != "}":
            name = toks[pos]
            pos += 1
            fields.append((name, value()))
        pos += 1
        return Node(kind, fields, defname)

    def value():
        nonlocal pos
        t = toks[pos]
        if t == "[":
            pos += 1
            items = []
            while toks[pos] != "]":
                if toks[pos] == "DEF" or is_ident(toks[pos]):
                    items.append(node())
                else:
                    items.append(toks[pos])
                    pos += 1
            pos += 1
            return items
        if t == "DEF" or (is_ident(t) and toks[pos + 1] == "{"):
            return node()
        items = []
        while pos < len(toks) and not is_ident(toks[pos]) and toks[pos] not in ("}", "]"):
            items.append(toks[pos])
            pos += 1
        return tuple(items)

    top = []
    while pos < len(toks):
        top.append(node())
    return top


def write(out, v, indent=""):
    if isinstance(v, Node):
        out.append(f"DEF {v.defname} " if v.defname else "")
        out.append(v.kind + " {\n")
        for name, value in v.fields:
            out.append(indent + "  " + name + " ")
            write(out, value, indent + "  ")
            out.append("\n")
        out.append(indent + "}")
    elif isinstance(v, list):
        out.append("[\n")
        line = []
        for item in v:
            if isinstance(item, Node):
                if line:
                    out.append(indent + "  " + " ".join(line) + "\n")
                    line = []
                out.append(indent + "  ")
                write(out, item, indent + "  ")
                out.append("\n")
            else:
                line.append(item)
                if len(line) == 12:
                    out.append(indent + "  " + " ".join(line) + "\n")
                    line = []
        if line:
            out.append(indent + "  " + " ".join(line) + "\n")
        out.append(indent + "]")
    elif isinstance(v, str):
        out.append(v)
    else:
        out.append(" ".join(v))


def faces(index):
    out, cur = [], []
    for t in index:
        t = int(t)
        if t < 0:
            if len(cur) >= 3:
                out.append(cur)
            cur = []
        else:
            cur.append(t)
    if len(cur) >= 3:
        out.append(cur)
    return out


# ---------------------------------------------------------------------------------------------
# The reference scene.


def charts_of(tc, tfaces, width, height):
    """Chart id per face and the atlas's label image (-1: no chart's texels)."""
    parent = list(range(len(tc)))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def union(a, b):
        a, b = find(a), find(b)
        if a != b:
            parent[a] = b

    for f in tfaces:
        for k in f[1:]:
            union(f[0], k)
    groups = {}
    for i, f in enumerate(tfaces):
        groups.setdefault(find(f[0]), []).append(i)
    # Each group's texels: its polygons (PIL fills and outlines them, so a sliver still marks the
    # texels it crosses), grown by one texel: the texels a bilinear lookup on its triangles reads.
    label = np.full((height, width), -1, np.int64)
    texel = tc * [width, -height] + [0, height] - 0.5  # PIL: pixel centres at integers
    for root, members in groups.items():
        pts = texel[[k for i in members for k in tfaces[i]]]
        x0 = max(int(np.floor(pts[:, 0].min())) - 2, 0)
        y0 = max(int(np.floor(pts[:, 1].min())) - 2, 0)
        x1 = min(int(np.ceil(pts[:, 0].max())) + 3, width)
        y1 = min(int(np.ceil(pts[:, 1].max())) + 3, height)
        if x1 <= x0 or y1 <= y0:
            continue
        mask = Image.new("1", (x1 - x0, y1 - y0), 0)
        draw = ImageDraw.Draw(mask)
        for i in members:
            xy = [(float(texel[k, 0] - x0), float(texel[k, 1] - y0)) for k in tfaces[i]]
            draw.polygon(xy, fill=1, outline=1)
        m = ndimage.binary_dilation(np.asarray(mask), np.ones((3, 3), bool))
        sub = label[y0:y1, x0:x1]
        for other in np.unique(sub[m & (sub >= 0)]):
            union(int(other), root)
        sub[m] = root
    roots = np.array([find(i) for i in range(len(tc))] or [0])
    label = np.where(label >= 0, roots[np.maximum(label, 0)], -1)
    chart = [find(f[0]) for f in tfaces]
    return chart, label


def own_radius(nearest, dist):
    """Half the narrowest gap between two charts' texels (its 1st percentile along the borders
    of their shares), rounded up; None for a single chart."""
    h = nearest[:, 1:] != nearest[:, :-1]
    v = nearest[1:, :] != nearest[:-1, :]
    d = np.concatenate([np.maximum(dist[:, 1:], dist[:, :-1])[h],
                        np.maximum(dist[1:], dist[:-1])[v]])
    if d.size == 0:
        return None
    return max(1, int(np.ceil(np.percentile(d, 1))))


def reference(outdir, refdir, radius_override=None):
    outdir, refdir = Path(outdir), Path(refdir)
    refdir.mkdir(parents=True, exist_ok=True)
    for old in refdir.glob("chart_*.png"):
        old.unlink()
    source = (outdir / "scene.wrl").read_text(encoding="utf-8")
    header = source.split("\n", 1)[0]
    top = parse(source)
    summary, serial = [], [0]

    def split_shape(shape):
        """The shape as one Shape per chart (a list), or None to keep it as it is."""
        app, geo = shape.get("appearance"), shape.get("geometry")
        tex = app.get("texture") if isinstance(app, Node) else None
        if not isinstance(tex, Node) or tex.kind != "ImageTexture" or not isinstance(geo, Node):
            return None
        if geo.kind != "IndexedFaceSet" or not isinstance(geo.get("texCoord"), Node):
            raise SystemExit(f"mip_bleed: an ImageTexture on a {geo.kind} without a "
                             "TextureCoordinate is not supported")
        for unsupported in ("color", "normal", "colorIndex", "normalIndex"):
            if geo.get(unsupported) is not None:
                raise SystemExit(f"mip_bleed: IndexedFaceSet {unsupported} is not supported")
        url = tex.get("url")
        url = (url[0] if isinstance(url, list) else url[0]).strip('"')
        atlas = np.asarray(Image.open(outdir / url).convert("RGB"))
        height, width = atlas.shape[:2]
        tc = np.array(geo.get("texCoord").get("point"), float).reshape(-1, 2)
        cfaces = faces(geo.get("coordIndex"))
        tfaces = faces(geo.get("texCoordIndex") or geo.get("coordIndex"))
        if len(cfaces) != len(tfaces) or any(len(a) != len(b) for a, b in zip(cfaces, tfaces)):
            raise SystemExit(f"mip_bleed: {url}: coordIndex and texCoordIndex disagree")
        chart, label = charts_of(tc, tfaces, width, height)
        covered = label >= 0
        dist, (iy, ix) = ndimage.distance_transform_edt(~covered, return_indices=True)
        nearest = label[iy, ix]
        radius = radius_override or own_radius(nearest, dist) or MARGIN
        coord = geo.get("coord")
        if coord.defname is None:
            coord.defname = f"BLEED_COORD_{serial[0]}"
        serial[0] += 1
        shapes = []
        ids = sorted(set(chart))
        # Each chart's texels: its own and its share of the gutter.
        owner = np.where(dist <= radius, nearest, -1)
        index = {c: n for n, c in enumerate(ids)}
        lookup = np.full(int(max(ids)) + 2, 0, np.int64)
        for c, n in index.items():
            lookup[c + 1] = n + 1
        owner = lookup[owner + 1]  # 0: nobody's, n + 1: chart ids[n]
        boxes = ndimage.find_objects(owner, len(ids))
        for n, c in enumerate(ids):
            # A chart with no texels in the atlas (all its faces outside it) keeps the atlas.
            by, bx = boxes[n] or (slice(0, height), slice(0, width))
            x0 = max(0, (bx.start - MARGIN) // ALIGN * ALIGN)
            y0 = max(0, (by.start - MARGIN) // ALIGN * ALIGN)
            w = 1 << int(np.ceil(np.log2(max(min(width, bx.stop + MARGIN) - x0, ALIGN))))
            h = 1 << int(np.ceil(np.log2(max(min(height, by.stop + MARGIN) - y0, ALIGN))))
            # The window [x0, x0 + w) x [y0, y0 + h) of the atlas (a power of two on each side,
            # at a multiple of ALIGN); beyond the atlas, nobody's. Every texel not the chart's
            # takes the value of the chart's nearest (chessboard distance) texel.
            hh, ww = min(h, height - y0), min(w, width - x0)
            win_own = np.zeros((h, w), bool)
            win_own[:hh, :ww] = owner[y0:y0 + hh, x0:x0 + ww] == n + 1 if boxes[n] else True
            win = np.zeros((h, w, 3), np.uint8)
            win[:hh, :ww] = atlas[y0:y0 + hh, x0:x0 + ww]
            jy, jx = ndimage.distance_transform_cdt(~win_own, return_distances=False,
                                                    return_indices=True)
            win = win[jy, jx]
            own_texels = int(win_own.sum())
            name = f"chart_{serial[0] - 1:02d}_{n:03d}.png"
            Image.fromarray(win).save(refdir / name, compress_level=1)
            members = [i for i, ch in enumerate(chart) if ch == c]
            used = sorted({k for i in members for k in tfaces[i]})
            compact = {k: j for j, k in enumerate(used)}
            # Texel space is kept: x' = x - x0, y' = y - y0 in texels, w x h texels per unit.
            pts = []
            for k in used:
                u = (tc[k, 0] * width - x0) / w
                v = 1 - ((1 - tc[k, 1]) * height - y0) / h
                pts += [f"{u:.9f}", f"{v:.9f}"]
            ci, ti = [], []
            for i in members:
                ci += [str(k) for k in cfaces[i]] + ["-1"]
                ti += [str(compact[k]) for k in tfaces[i]] + ["-1"]
            new_tex = Node("ImageTexture", [("url", (f'"{name}"',))] +
                           [(f, v) for f, v in tex.fields if f != "url"])
            new_app = Node("Appearance", [("texture", new_tex)] +
                           [(f, v) for f, v in app.fields if f != "texture"])
            geo_fields = []
            for f, v in geo.fields:
                if f == "coord":
                    v = coord if n == 0 else ("USE", coord.defname)
                elif f == "texCoord":
                    v = Node("TextureCoordinate", [("point", pts)])
                elif f == "coordIndex":
                    v = ci
                elif f == "texCoordIndex":
                    continue
                geo_fields.append((f, v))
            geo_fields.append(("texCoordIndex", ti))
            shapes.append(Node("Shape", [("appearance", new_app),
                                         ("geometry", Node("IndexedFaceSet", geo_fields))] +
                               [(f, v) for f, v in shape.fields
                                if f not in ("appearance", "geometry")]))
            summary.append({"texture": url, "chart": n, "faces": len(members),
                            "own_texels": own_texels, "window": [x0, y0, w, h]})
        print(f"{url}: {len(ids)} charts, a chart's share of the gutter at most {radius} texels")
        return shapes

    def walk(nodes):
        out = []
        for node in nodes:
            split = split_shape(node) if isinstance(node, Node) and node.kind == "Shape" else None
            if split is not None:
                out += split
                continue
            if isinstance(node, Node):
                for i, (f, v) in enumerate(node.fields):
                    if isinstance(v, list):
                        node.fields[i] = (f, walk(v))
                    elif isinstance(v, Node):
                        parts = walk([v])
                        node.fields[i] = (f, parts[0] if len(parts) == 1 else
                                          Node("Group", [("children", parts)]))
            out.append(node)
        return out

    original = parse((outdir / "scene.wrl").read_text(encoding="utf-8"))
    top = walk(top)
    write_scene(refdir / "scene.wrl", header, "the reference of " + str(outdir / "scene.wrl") +
                ", every chart in a texture of its own", top)
    (refdir / "charts.json").write_text(json.dumps(summary, indent=1) + "\n")
    texels_scene(outdir, refdir, original, header)
    return 0


def texels_scene(outdir, refdir, top, header):
    """REFDIR/texels.wrl: the bake's scene as it is, each atlas replaced by one whose texel (x, y)
    holds x and y modulo 4096 (R: x >> 4, G: y >> 4, B: (x & 15) << 4 | y & 15), looked up
    without mipmaps, nearest texel: a render of it gives the atlas texel under every pixel, and
    from its differences between pixels the mip level a browser looks up there."""
    made = {}

    def visit(node):
        if not isinstance(node, Node):
            return
        if node.kind == "ImageTexture":
            url = node.get("url")
            url = (url[0] if isinstance(url, list) else url[0]).strip('"')
            if url not in made:
                with Image.open(outdir / url) as im:
                    w, h = im.size
                y, x = np.mgrid[0:h, 0:w]
                code = np.stack([(x >> 4) & 255, (y >> 4) & 255, ((x & 15) << 4) | (y & 15)], -1)
                made[url] = f"texels_{len(made):02d}.png"
                Image.fromarray(code.astype(np.uint8)).save(refdir / made[url], compress_level=1)
            node.fields = [("url", (f'"{made[url]}"',))] + [
                (f, v) for f, v in node.fields if f not in ("url", "textureProperties")] + [
                ("textureProperties", Node("TextureProperties", [
                    ("generateMipMaps", ("FALSE",)),
                    ("minificationFilter", ('"NEAREST_PIXEL"',)),
                    ("magnificationFilter", ('"NEAREST_PIXEL"',))]))]
        for _, v in node.fields:
            for item in v if isinstance(v, list) else [v]:
                visit(item)

    for node in top:
        visit(node)
    write_scene(refdir / "texels.wrl", header,
                str(outdir / "scene.wrl") + " with atlases of texel coordinates", top)


def write_scene(path, header, comment, top):
    """Writes the nodes `top` as a VRML file at `path`: `header`, then a comment line saying
    what the file is."""
    text = [header + "\n# mip_bleed.py: " + comment + "\n"]
    for node in top:
        write(text, node)
        text.append("\n")
    path.write_text("".join(text), encoding="utf-8")


def mip_level(texels):
    """The mip level (log2 of the texels a pixel spans, as OpenGL's LOD) under every pixel of a
    render of texels.wrl; NaN on the background. Differences over 2 pixels, on the side of
    each axis where they are smaller (so not across an edge to another surface)."""
    t = texels.astype(np.int64)
    x = (t[..., 0] << 4) | (t[..., 2] >> 4)
    y = (t[..., 1] << 4) | (t[..., 2] & 15)
    coords = np.stack([x, y], -1).astype(np.float64)

    def axis_derivative(axis):
        best = np.full(coords.shape, np.inf)
        for step in (2, -2):
            moved = np.roll(coords, -step, axis=axis)
            d = (moved - coords) / abs(step)
            d = (d + 2048) % 4096 - 2048  # coordinates are modulo 4096
            n = np.hypot(d[..., 0], d[..., 1])
            edge = np.zeros(n.shape, bool)
            if step > 0:
                (edge[:, -step:] if axis == 1 else edge[-step:, :])[...] = True
            else:
                (edge[:, :-step] if axis == 1 else edge[:-step, :])[...] = True
            n[edge] = np.inf
            take = n < np.hypot(best[..., 0], best[..., 1])
            best[take] = d[take]
        return np.hypot(best[..., 0], best[..., 1])

    rho = np.maximum(axis_derivative(1), axis_derivative(0))
    return np.log2(np.maximum(rho, 1.0))  # 0: magnified (or the background)


# ---------------------------------------------------------------------------------------------
# The judgement.


def load(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(np.int16)


def judge(render_path, reference_path, diagnostic_path, texels_path, max_level, expect_bleeding):
    render, ref = load(render_path), load(reference_path)
    if render.shape != ref.shape:
        print(f"mip_bleed: {render_path} {render.shape[:2]} against {reference_path} "
              f"{ref.shape[:2]}", file=sys.stderr)
        return 2
    background = render[0, 0]
    cover = float((np.abs(render - background).max(axis=2) > 8).mean())
    d = np.abs(render - ref).max(axis=2)
    bleeding = d > LEVELS
    changed = float(bleeding.mean())
    level = None
    if texels_path:
        texels = load(texels_path)
        if texels.shape != render.shape:
            print(f"mip_bleed: {texels_path} is not the render's size", file=sys.stderr)
            return 2
        level = mip_level(texels)
    counted = bleeding if max_level is None else bleeding & (level <= max_level)
    count = int(counted.sum())
    labels, groups = ndimage.label(counted, np.ones((3, 3), bool))
    largest = int(np.bincount(labels.ravel())[1:].max()) if groups else 0
    diag = np.asarray(Image.open(render_path).convert("RGB")).copy()
    diag[bleeding] = (255, 160, 0)  # bleeding above --max-level: orange
    diag[counted] = (255, 0, 0)
    Image.fromarray(diag).save(diagnostic_path)
    h, w = d.shape
    where = "" if max_level is None else f" at mip levels up to {max_level:g}"
    print(f"{render_path} ({w}x{h}): {count} pixels{where} off the isolated-chart reference by "
          f"more than {LEVELS} levels (bleeding when more than {MAX_PIXELS}), {groups} groups "
          f"(largest {largest}); {int(bleeding.sum())} at any level, largest difference "
          f"{int(d.max())}; "
          f"{100 * float((d > 2).mean()):.2f} % of pixels differ by more than 2")
    if level is not None and bleeding.any():
        bins = [0, 1, 2, 3, 4, 5, 6, 7, 8, 99]
        hist = np.histogram(level[bleeding], bins)[0]
        print("  bleeding pixels by mip level looked up: " + ", ".join(
            f"{a}-{b if b < 99 else ''}: {n}" for a, b, n in zip(bins, bins[1:], hist) if n) +
              f" (lowest {float(level[bleeding].min()):.1f})")
    print(f"  diagnostic: {diagnostic_path} (red: counted bleeding pixels" +
          ("" if max_level is None else ", orange: above the level") + ")")
    if cover < MIN_COVER:
        print(f"mip_bleed: {render_path}: only {100 * cover:.1f} % of the picture shows the scene",
              file=sys.stderr)
        return 2
    if changed > MAX_CHANGED:
        print(f"mip_bleed: the reference differs from the render on {100 * changed:.1f} % of the "
              f"pixels (at most {100 * MAX_CHANGED:.0f} %): a broken reference, not bleeding",
              file=sys.stderr)
        return 2
    found = count > MAX_PIXELS
    print(("  bleeding" if found else "  no bleeding") +
          (" (as expected)" if found == expect_bleeding else ""))
    return 0 if found == expect_bleeding else 1


def main(argv):
    args = list(argv)
    options = {}
    for name, arity in (("--expect-bleeding", 0), ("--own-radius", 1), ("--texels", 1),
                        ("--max-level", 1)):
        if name in args:
            i = args.index(name)
            if i + arity >= len(args) + (arity == 0):
                print(__doc__, file=sys.stderr)
                return 2
            options[name] = args[i + 1] if arity else True
            del args[i:i + 1 + arity]
    if len(args) == 3 and args[0] == "reference":
        radius = options.get("--own-radius")
        return reference(args[1], args[2], int(radius) if radius else None)
    if len(args) == 4 and args[0] == "judge":
        max_level = options.get("--max-level")
        if max_level is not None and "--texels" not in options:
            print("mip_bleed: --max-level needs --texels", file=sys.stderr)
            return 2
        return judge(args[1], args[2], args[3], options.get("--texels"),
                     float(max_level) if max_level is not None else None,
                     "--expect-bleeding" in options)
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
