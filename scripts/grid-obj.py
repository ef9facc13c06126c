#!/usr/bin/env python3
"""Writes a large OBJ model to standard output for issue 12's loader measurement: a height-field
grid of N x N vertices (2 (N - 1)^2 triangles, no normals, so the loader computes them).

    scripts/grid-obj.py 2237 > perf-out/grid10m.obj     (9,991,568 triangles, 386 MB)
    RUST_LOG=info /usr/bin/time -v target/release/ashlight plan perf-out/grid10m.obj

docs/PERF.md ("A 10-million-triangle OBJ") reports the time, the peak memory and the stages.
"""
import math
import sys


def main():
    if len(sys.argv) != 2 or not sys.argv[1].isdigit() or int(sys.argv[1]) < 2:
        sys.exit("usage: scripts/grid-obj.py N   (N >= 2 vertices per side)")
    n = int(sys.argv[1])
    out = sys.stdout
    out.write("# %d x %d height-field grid (scripts/grid-obj.py)\no grid\n" % (n, n))
    inv = 1.0 / (n - 1)
    for j in range(n):
        z = j * inv
        out.write("".join("v %.5f %.5f %.5f\n" % (i * inv, 0.05 * math.sin(i * 0.05) * math.cos(j * 0.05), z)
                          for i in range(n)))
    for j in range(n - 1):
        a = j * n + 1
        out.write("".join("f %d %d %d\nf %d %d %d\n" % (a + i, a + i + n, a + i + 1, a + i + 1, a + i + n, a + i + n + 1)
                          for i in range(n - 1)))


if __name__ == "__main__":
    main()
