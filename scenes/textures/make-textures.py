#!/usr/bin/env python3
"""Generates the fur textures in scenes/textures/ (Python standard library only).

    python3 scenes/textures/make-textures.py [OUT_DIR]     (default: the folder of this script)

- tiger-stripes.png  1024 x 512 grey: the furry sphere's hair density, 1 in the coat and 0 in
                     wavy stripes that run from pole to pole (u is the azimuth, v the polar angle)
- knot-rings.png     256 x 16 grey: the furry knot's hair length, rings along the knot (u) from
                     0.08 between the rings to 1 on them, the same all around the tube (v)

Both are 8-bit linear data (the scene reads them with `scale`), tile in u (the last column blends
into the first) and are computed from closed-form patterns; the output is deterministic.
"""

import math
import os
import struct
import sys
import zlib


def smoothstep(a, b, x):
    t = min(max((x - a) / (b - a), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def write_grey_png(path, width, height, value):
    """An 8-bit greyscale PNG of value(u, v) in [0, 1] at the texel centres."""
    rows = bytearray()
    for y in range(height):
        rows.append(0)  # filter type: none
        v = (y + 0.5) / height
        for x in range(width):
            u = (x + 0.5) / width
            rows.append(round(255 * min(max(value(u, v), 0.0), 1.0)))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(bytes(rows), 9)) + chunk(b"IEND", b"")
    with open(path + ".tmp", "wb") as f:
        f.write(png)
    os.replace(path + ".tmp", path)


def tiger(u, v):
    """Wavy stripes from pole to pole: 14 around the body, their width and phase wandering with
    the polar angle, fading out toward the poles (where u's texels crowd together)."""
    phase = 14 * u + 0.35 * math.sin(2 * math.pi * (2 * v + 3 * u)) + 0.15 * math.sin(2 * math.pi * 5 * v)
    stripe = 0.5 + 0.5 * math.cos(2 * math.pi * phase)
    # The stripes are narrow (the upper 30% of the cosine) and thin out toward the poles.
    width = 0.68 + 0.25 * (1 - math.sin(math.pi * v))
    s = smoothstep(width, width + 0.16, stripe)
    return 1.0 - s


def rings(u, v):
    """Rings along the knot: 24 bands of long hair (1) with short hair (0.08) between them."""
    c = 0.5 + 0.5 * math.cos(2 * math.pi * 24 * u)
    return 0.08 + 0.92 * smoothstep(0.3, 0.7, c)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    write_grey_png(os.path.join(out, "tiger-stripes.png"), 1024, 512, tiger)
    write_grey_png(os.path.join(out, "knot-rings.png"), 256, 16, rings)


if __name__ == "__main__":
    main()
