#!/usr/bin/env python3
"""Generates the tangent and rotation maps of scenes/tangent-map.toml (Python standard library only).

    python3 scripts/make-tangent-maps.py [OUT_DIR]     (default: scenes/textures)

- tangent-engine-turned.png   256 x 256 RGB tangent map: an 8 x 8 grid of cells, each brushed in
                              circles about its own centre ("engine turning", as on watch dials)
- rotation-parquet.png        128 x 128 grey rotation map: a 4 x 4 checkerboard of 0 and 255, which
                              with `scale = 90` turns the tangent by 0 or 90 degrees per tile
- rotation-rings.png          256 x 4 grey rotation map: bands along u (a disc's radius), eight rings
                              alternating 0 and 255, which with `scale = 90` alternates concentric and
                              radial brushing on a disc whose source is concentric

Tangent map encoding (docs/tangents.md): d = (2 R - 1) T0 + (2 G - 1) B0 with T0 = dp/du and
B0 = n x dp/du; blue is ignored (written as 128). Texel (x, y) has its centre at
u = (x + 1/2) / W, v = (y + 1/2) / H, with row 0 at v = 0 (the texture's default). On a quad
dp/du runs along +u and n x dp/du along +v, so a direction (a, b) in the (u, v) plane is stored as
R = (1 + a) / 2, G = (1 + b) / 2.

Everything is computed from closed-form patterns; the output is deterministic.
"""

import math
import os
import struct
import sys
import zlib


def write_png(path, width, height, channels, rows):
    """Writes an 8-bit grey (channels = 1) or RGB (channels = 3) PNG from rows of byte values."""
    colour_type = {1: 0, 3: 2}[channels]
    raw = b"".join(b"\x00" + bytes(row) for row in rows)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, colour_type, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def byte(x):
    """A value in [0, 1] as a byte, rounded to nearest."""
    return max(0, min(255, int(math.floor(x * 255.0 + 0.5))))


def engine_turned(size=256, cells=8):
    rows = []
    for y in range(size):
        v = (y + 0.5) / size
        row = []
        for x in range(size):
            u = (x + 0.5) / size
            # Offset from the centre of this texel's cell, in uv.
            du = (u * cells) % 1.0 - 0.5
            dv = (v * cells) % 1.0 - 0.5
            r = math.hypot(du, dv)
            # Circles about the cell centre: the offset turned by +90 degrees in the (u, v) plane.
            # The texel centres never fall on a cell centre (cells divide the size evenly into an
            # even number of texels), so r > 0.
            a, b = -dv / r, du / r
            row += [byte((1.0 + a) / 2.0), byte((1.0 + b) / 2.0), 128]
        rows.append(row)
    return rows


def parquet(size=128, tiles=4):
    tile = size // tiles
    return [[255 if (x // tile + y // tile) % 2 else 0 for x in range(size)] for y in range(size)]


def rings(width=256, height=4, count=8):
    band = width // count
    row = [255 if (x // band) % 2 else 0 for x in range(width)]
    return [row for _ in range(height)]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "scenes", "textures")
    os.makedirs(out, exist_ok=True)
    write_png(os.path.join(out, "tangent-engine-turned.png"), 256, 256, 3, engine_turned())
    write_png(os.path.join(out, "rotation-parquet.png"), 128, 128, 1, parquet())
    write_png(os.path.join(out, "rotation-rings.png"), 256, 4, 1, rings())


if __name__ == "__main__":
    main()
