#!/usr/bin/env python3
"""Writes assets/textures/leaf.png, the cut-out bench scene's texture: a pointed leaf (two
overlapping discs) with three round holes, green RGB, its shape in alpha (255 inside, 0
outside, so the mask's edge is where bilinear filtering crosses 0.5). Pure Python (zlib),
so it runs anywhere: `scripts/make-leaf-texture.py [OUT]`."""
import struct
import sys
import zlib

SIZE = 256


def inside(x, y):
    """Whether texel centre (x, y) in [0, 1]² is on the leaf."""
    # The leaf: the lens where two discs of radius 0.62 centred 0.42 either side of the middle
    # overlap, pointed at the top and bottom.
    r2 = 0.62 * 0.62
    lens = (x - 0.5 - 0.42) ** 2 + (y - 0.5) ** 2 < r2 and (x - 0.5 + 0.42) ** 2 + (y - 0.5) ** 2 < r2
    holes = [(0.5, 0.3, 0.07), (0.5, 0.52, 0.09), (0.5, 0.74, 0.06)]
    in_hole = any((x - hx) ** 2 + (y - hy) ** 2 < hr * hr for hx, hy, hr in holes)
    return lens and not in_hole


def pixels():
    rows = []
    for j in range(SIZE):
        row = bytearray([0])  # PNG filter type 0 (none)
        for i in range(SIZE):
            x, y = (i + 0.5) / SIZE, (j + 0.5) / SIZE
            green = int(90 + 120 * (1.0 - y))
            row += bytes([40, green, 30, 255 if inside(x, y) else 0])
        rows.append(bytes(row))
    return b"".join(rows)


def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "assets/textures/leaf.png"
    ihdr = struct.pack(">IIBBBBB", SIZE, SIZE, 8, 6, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(pixels(), 9)) + chunk(b"IEND", b"")
    with open(out, "wb") as f:
        f.write(png)


if __name__ == "__main__":
    main()
