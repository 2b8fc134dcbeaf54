"""Small meshes for the tests: a box as vertices and triangles, and a binary
STL writer (tests/core is on sys.path, like exhaustive.py)."""

import numpy as np


def box(x0, y0, z0, x1, y1, z1):
    """(V 8x3, F 12x3) of an axis-aligned box, wound outward."""
    V = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)
    F = np.array([(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
                  (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)])
    return V, F


def write_stl(path, V, F):
    """Binary STL of the triangles F over the vertices V."""
    with open(path, "wb") as out:
        out.write(b"\0" * 80 + np.uint32(len(F)).tobytes())
        for t in F:
            a, b, c = V[list(t)]
            n = np.cross(b - a, c - a)
            out.write(np.concatenate([n / np.linalg.norm(n), a, b, c]).astype("<f4").tobytes() + b"\0\0")
