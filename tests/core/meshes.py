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


def tube(r_out, r_in, z0, z1, n=48, cx=0.0, cy=0.0):
    """(V, F) of a straight tube (annulus r_in..r_out from z0 to z1) with n
    facets around, wound outward."""
    a = 2 * np.pi * np.arange(n) / n
    c, s = np.cos(a), np.sin(a)
    V = []
    for r in (r_out, r_in):
        for z in (z0, z1):
            V += [[cx + r * ci, cy + r * si, z] for ci, si in zip(c, s)]
    V = np.array(V, float)
    ob, ot, ib, it = 0, n, 2 * n, 3 * n
    F = []
    for i in range(n):
        j = (i + 1) % n
        F += [(ob + i, ob + j, ot + j), (ob + i, ot + j, ot + i)]       # outer wall
        F += [(ib + i, it + j, ib + j), (ib + i, it + i, it + j)]       # inner wall (faces inward)
        F += [(ot + i, ot + j, it + j), (ot + i, it + j, it + i)]       # top ring
        F += [(ob + i, ib + j, ob + j), (ob + i, ib + i, ib + j)]       # bottom ring
    return V, np.array(F)
