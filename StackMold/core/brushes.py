"""Face selectors for brushes: which faces (B-rep) or triangles (mesh) of a
part a brush paints, written as text on the command line.

    3,5-9            face / triangle indices (0-based, ranges inclusive)
    z>40  z<10       centroid above / below a height in mm (also x>, y<, ...)
    top:15           centroid in the top 15 % of the part's height (a cap)
    bottom:15        centroid in the bottom 15 % of the part's height
    normal:+z:30     normal within 30 degrees of a direction (+x..-z or X,Y,Z)
    near:X,Y,Z:R     any point of the face within R mm of (X, Y, Z): a patch

Frame: selectors are resolved in the model's own frame (after scaling),
with heights measured from the lowest point of all parts: they paint the
same faces whatever cast direction the mold is sliced along, so a direction
can be chosen (or searched for) after the materials are painted.
A B-rep face's normal is taken at the middle of its parameter range; a
mesh triangle's from its winding.
"""

import math
import re
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

_AXES = {"x": 0, "y": 1, "z": 2}
_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_CMP = re.compile(rf"^([xyz])\s*([<>])=?\s*({_NUM})$", re.IGNORECASE)
_IDX = re.compile(r"^\d+(?:-\d+)?(?:,\d+(?:-\d+)?)*,?$")
HELP = ("FACES: indices 3,5-9 | z>40 | z<10 | top:15 | bottom:15 | normal:+z:30 | near:X,Y,Z:R "
        "(mm and degrees, in the model's own frame: its +Z up, heights from its lowest point)")


@dataclass(frozen=True)
class Selector:
    """A parsed face selector; `resolve` turns it into face indices."""
    text: str
    kind: str            # index | cmp | top | bottom | normal | near
    args: tuple

    def __iter__(self):
        # Only index lists are plain sequences of faces.
        if self.kind != "index":
            raise TypeError(f"selector '{self.text}' must be resolved against a model first")
        return iter(self.args)


def _bad(text, why):
    return ParameterError(f"face selector '{text}' {why}", HELP)


def _float(tok, text):
    try:
        v = float(tok)
    except ValueError:
        raise _bad(text, f"has '{tok}' where a number belongs") from None
    if not math.isfinite(v):
        raise _bad(text, f"has a number that is not finite ('{tok}')")
    return v


def _direction(tok, text):
    t = tok.strip().lower()
    if len(t) == 2 and t[0] in "+-" and t[1] in _AXES:
        d = np.zeros(3)
        d[_AXES[t[1]]] = 1.0 if t[0] == "+" else -1.0
        return tuple(d)
    if len(t) == 1 and t in _AXES:
        d = np.zeros(3)
        d[_AXES[t]] = 1.0
        return tuple(d)
    bits = t.split(",")
    if len(bits) != 3:
        raise _bad(text, f"has direction '{tok}'; write +z, -x or X,Y,Z")
    d = np.array([_float(b, text) for b in bits])
    n = np.linalg.norm(d)
    if n < 1e-12:
        raise _bad(text, "has a zero direction")
    return tuple(d / n)


MAX_INDICES = 1 << 25   # faces: more than the largest mesh file StackMold reads can hold


def parse_indices(text):
    if not _IDX.match(text.replace(" ", "")):
        raise _bad(text, "is not an index list like 3,5-9")
    out = []
    for tok in text.replace(" ", "").split(","):
        if not tok:
            continue
        if "-" in tok:
            a, b = (int(x) for x in tok.split("-", 1))
            if b < a:
                raise _bad(text, f"has the empty range {tok}")
            if b - a + len(out) >= MAX_INDICES:
                raise _bad(text, f"names more faces ({b - a + 1 + len(out)}) than any model StackMold "
                                 f"reads has (at most {MAX_INDICES})")
            out.extend(range(a, b + 1))
        else:
            out.append(int(tok))
    return out


def take(tokens):
    """Parse a selector from the front of ':'-split tokens ->
    (Selector, number of tokens used). Selectors with arguments use more
    than one token (top:15 two, normal:+z:30 and near:X,Y,Z:R three)."""
    if not tokens or not tokens[0].strip():
        raise ParameterError("a brush names no faces", HELP)
    head = tokens[0].strip()
    low = head.lower()
    if low in ("top", "bottom"):
        if len(tokens) < 2:
            raise _bad(head, "needs a percentage, e.g. top:15")
        pct = _float(tokens[1], f"{head}:{tokens[1]}")
        if not 0 < pct <= 100:
            raise _bad(f"{head}:{tokens[1]}", "needs a percentage in (0, 100]")
        return Selector(f"{low}:{tokens[1]}", low, (pct,)), 2
    if low in ("normal", "near"):
        if len(tokens) < 3:
            raise _bad(head, "needs two arguments: normal:+z:30 or near:X,Y,Z:R")
        text = ":".join(tokens[:3])
        if low == "normal":
            ang = _float(tokens[2], text)
            if not 0 <= ang <= 180:
                raise _bad(text, "needs an angle in [0, 180] degrees")
            return Selector(text, "normal", (_direction(tokens[1], text), ang)), 3
        bits = tokens[1].split(",")
        if len(bits) != 3:
            raise _bad(text, "needs a point X,Y,Z")
        p = tuple(_float(b, text) for b in bits)
        r = _float(tokens[2], text)
        if not r > 0:
            raise _bad(text, "needs a positive radius in mm")
        return Selector(text, "near", (p, r)), 3
    m = _CMP.match(head)
    if m:
        return Selector(head, "cmp", (_AXES[m.group(1).lower()], m.group(2), float(m.group(3)))), 1
    return Selector(head, "index", tuple(parse_indices(head))), 1


def parse(text):
    """One selector from its whole text ('top:15', 'z>40', '3,5-9'...)."""
    toks = str(text).split(":")
    sel, used = take(toks)
    if used != len(toks):
        raise _bad(text, f"has extra parts after '{sel.text}'")
    return sel


# ----------------------------------------------------------------- geometry

def _mesh_props(mesh, dz):
    V = mesh.vertices - np.array([0.0, 0.0, dz])
    T = V[mesh.triangles]
    cent = T.mean(axis=1)
    nrm = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    ln = np.linalg.norm(nrm, axis=1)
    nrm = nrm / np.where(ln > 0, ln, 1.0)[:, None]
    return cent, nrm, T


def _brep_props(shape, dz):
    from OCP.BRepGProp import BRepGProp, BRepGProp_Face
    from OCP.BRepTools import BRepTools
    from OCP.GProp import GProp_GProps
    from OCP.gp import gp_Pnt, gp_Vec
    from .occ import shapes
    faces = shapes.face_list(shape)
    cent = np.zeros((len(faces), 3))
    nrm = np.zeros((len(faces), 3))
    for i, f in enumerate(faces):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, props)
        c = props.CentreOfMass()
        cent[i] = (c.X(), c.Y(), c.Z() - dz)
        u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
        p, v = gp_Pnt(), gp_Vec()
        BRepGProp_Face(f).Normal(0.5 * (u0 + u1), 0.5 * (v0 + v1), p, v)   # follows the face orientation
        n = np.array([v.X(), v.Y(), v.Z()])
        ln = np.linalg.norm(n)
        nrm[i] = n / ln if ln > 0 else n
    return cent, nrm, faces


def _point_triangle_distance(p, T):
    """Distance from point p to each triangle of T (K,3,3)."""
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    nn = np.einsum("ij,ij->i", n, n)
    safe = np.where(nn > 0, nn, 1.0)
    # Barycentric coordinates of the projection onto each plane.
    ap = p - a
    s = np.einsum("ij,ij->i", np.cross(ap, ac), n) / safe
    t = np.einsum("ij,ij->i", np.cross(ab, ap), n) / safe
    inside = (nn > 0) & (s >= 0) & (t >= 0) & (s + t <= 1)
    plane_d = np.abs(np.einsum("ij,ij->i", ap, n)) / np.sqrt(safe)

    def seg(u, v):
        d = v - u
        dd = np.einsum("ij,ij->i", d, d)
        w = np.clip(np.einsum("ij,ij->i", p - u, d) / np.where(dd > 0, dd, 1.0), 0, 1)
        return np.linalg.norm(u + w[:, None] * d - p, axis=1)

    edge_d = np.minimum(np.minimum(seg(a, b), seg(b, c)), seg(c, a))
    return np.where(inside, np.minimum(plane_d, edge_d), edge_d)


def _brep_near(faces, point, dz, r):
    from .occ.shapes import point_distance
    p = (point[0], point[1], point[2] + dz)
    return np.array([i for i, f in enumerate(faces) if point_distance(f, p) <= r], dtype=np.int64)


def resolve(selector, model, base_z=0.0):
    """Face indices (sorted numpy int array) of `model` (layering.Model in
    the mold frame) that `selector` picks. `base_z` is the height of the
    lowest point of all parts, which selectors call z = 0."""
    if not isinstance(selector, Selector):
        return np.asarray([int(f) for f in selector], dtype=np.int64)
    if selector.kind == "index":
        return np.asarray(selector.args, dtype=np.int64)
    if model.kind == "mesh":
        cent, nrm, geo = _mesh_props(model.mesh, base_z)
    else:
        cent, nrm, geo = _brep_props(model.shape, base_z)
    n = len(cent)
    if n == 0:
        return np.zeros(0, np.int64)
    k, a = selector.kind, selector.args
    if k == "cmp":
        axis, op, v = a
        sel = cent[:, axis] > v if op == ">" else cent[:, axis] < v
    elif k in ("top", "bottom"):
        if model.kind == "mesh":
            zs = geo[:, :, 2]
        else:
            from .occ import shapes
            lo, hi = shapes.bounds(model.shape)
            zs = np.array([[lo[2] - base_z, hi[2] - base_z]])
        zlo, zhi = float(zs.min()), float(zs.max())
        frac = a[0] / 100.0
        if k == "top":
            sel = cent[:, 2] >= zhi - frac * (zhi - zlo)
        else:
            sel = cent[:, 2] <= zlo + frac * (zhi - zlo)
    elif k == "normal":
        d, ang = np.asarray(a[0]), a[1]
        sel = nrm @ d >= math.cos(math.radians(ang)) - 1e-12
    elif k == "near":
        p, r = np.asarray(a[0], dtype=float), a[1]
        if model.kind == "mesh":
            sel = _point_triangle_distance(p, geo) <= r
        else:
            return _brep_near(geo, p, base_z, r)
    else:
        raise _bad(selector.text, "is of an unknown kind")
    return np.flatnonzero(sel).astype(np.int64)
