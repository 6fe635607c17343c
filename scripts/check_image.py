#!/usr/bin/env python3
"""Fail unless a rendered PNG shows something: at least MIN_COVER of its pixels differ from the
background (the corner pixel's colour) and those pixels are not all black.

Usage: scripts/check_image.py IMAGE.png
Standard library only (8-bit RGB/RGBA, non-interlaced PNG, as view3dscene writes)."""
import struct
import sys
import zlib

MIN_COVER = 0.10
MIN_MEAN = 8.0  # mean of the non-background pixels, 0-255


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in (2, 6) or interlace:
        raise SystemExit(f"{path}: unsupported PNG layout")
    bpp = 3 if colour == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return width, height, bpp, rows


def main():
    path = sys.argv[1]
    width, height, bpp, rows = read_png(path)
    background = tuple(rows[0][0:3])
    cover, total = 0, 0
    for line in rows[::2]:
        for x in range(0, width * bpp, 2 * bpp):
            px = tuple(line[x:x + 3])
            if max(abs(p - q) for p, q in zip(px, background)) > 6:
                cover += 1
                total += sum(px) / 3
    share = cover / ((height + 1) // 2 * ((width + 1) // 2))
    mean = total / cover if cover else 0.0
    print(f"{path}: {share:.1%} of pixels show the scene, mean level {mean:.1f}")
    if share < MIN_COVER or mean < MIN_MEAN:
        raise SystemExit(f"{path}: blank or black render")


if __name__ == "__main__":
    main()
