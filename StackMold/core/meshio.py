"""Triangle meshes: reading (STL ascii/binary, OBJ, PLY ascii/binary, 3MF),
checking (open edges, non-manifold edges, winding, self-intersections) and
an explicit, reported repair.

A mesh is a closed surface only if every edge is shared by exactly two
triangles wound in opposite directions; anything else cannot bound a mold
cavity, so it is reported with where it is and how to fix it.
"""

import io
import os
import re
import struct
import zipfile
import zlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

MESH_SUFFIXES = (".stl", ".obj", ".ply", ".3mf")

# Holes whose patch adds at most this fraction of the mesh's surface area are
# closed by repair; larger openings are not guesses a repair should make.
HOLE_MAX_FRACTION = 0.25
# More open edges than this fraction: loose triangles, nothing to repair.
SOUP_OPEN_FRACTION = 0.25
# Bound on the triangle pairs the self-intersection test looks at.
MAX_INTERSECTION_PAIRS = 2_000_000


@dataclass
class Mesh:
    """An indexed triangle mesh (float64 vertices, int64 triangles)."""
    vertices: np.ndarray
    triangles: np.ndarray
    name: str = ""

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64).reshape(-1, 3)
        self._edges = None
        self._bodies = None

    @property
    def bounds(self):
        if len(self.vertices) == 0:
            return np.zeros(3), np.zeros(3)
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def edges(self):
        """(unique undirected edges Ex2, edge index per triangle side Mx3).
        Side j of triangle i joins its vertices j and j+1."""
        if self._edges is None:
            a = self.triangles.ravel()
            b = np.roll(self.triangles, -1, axis=1).ravel()
            nv = np.int64(max(len(self.vertices), 1))
            # One integer per undirected edge: much faster than unique rows.
            key = np.minimum(a, b) * nv + np.maximum(a, b)
            uniq, inv = np.unique(key, return_inverse=True)
            self._edges = (np.stack([uniq // nv, uniq % nv], axis=1), inv.reshape(-1, 3))
        return self._edges

    def bodies(self):
        """Connected body label per triangle (triangles sharing a vertex are
        one body), labels 0..n-1 in order of first appearance."""
        if self._bodies is None:
            self._bodies = _face_components(self.triangles, len(self.vertices))
        return self._bodies

    def transformed(self, rotation, translation):
        R = np.asarray(rotation, dtype=float)
        V = self.vertices @ R.T + np.asarray(translation, dtype=float)
        m = Mesh(V, self.triangles.copy(), self.name)
        if np.linalg.det(R) < 0:   # a mirror turns the surface inside out
            m.triangles = m.triangles[:, ::-1].copy()
        return m


# ---------------------------------------------------------------- reading

def read_mesh(path, scale=1.0):
    """Read a mesh file into a welded `Mesh` (exact duplicate vertices merged,
    as STL stores every triangle's corners separately)."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    from .inputfiles import read_bytes
    data = read_bytes(path, "model")
    if not data.strip():
        raise InputError(f"{path} is empty", "export the model again from your modeller")
    readers = {".stl": _read_stl, ".obj": _read_obj, ".ply": _read_ply, ".3mf": _read_3mf}
    if ext not in readers:
        raise InputError(f"{path}: unknown model format '{ext or 'no extension'}'",
                         "give STEP, BREP, IGES, STL, OBJ, PLY or 3MF")
    real = None if ext == ".stl" and _binary_stl_size_ok(data) else sniff(data)
    if real and real != ext:
        raise InputError(f"{path} is a {_FORMAT_NAMES[real]} file, not {ext[1:].upper()}",
                         f"rename it to {os.path.splitext(os.path.basename(path))[0]}{real}")
    try:
        V, F = readers[ext](data, path)
    except InputError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, OverflowError, struct.error, UnicodeDecodeError,
            ET.ParseError, zipfile.BadZipFile, zlib.error, EOFError) as exc:
        raise InputError(f"{path} is not a readable {ext[1:].upper()} file ({exc})",
                         "the file may be truncated or damaged: export it again") from None
    V = np.asarray(V, dtype=np.float64).reshape(-1, 3) * float(scale)
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0:
        raise InputError(f"{path} contains no triangles", "export the model again as a surface mesh")
    if F.min() < 0 or F.max() >= len(V):
        raise InputError(f"{path} has triangles pointing at missing vertices",
                         "the file is damaged: export it again")
    if not np.isfinite(V).all():
        raise InputError(f"{path} has vertices that are not finite numbers (NaN or infinity)",
                         "the file is damaged: export it again")
    return weld(Mesh(V, F, os.path.splitext(os.path.basename(path))[0]))


_FORMAT_NAMES = {".stl": "STL", ".obj": "OBJ", ".ply": "PLY", ".3mf": "3MF", ".step": "STEP"}


def _binary_stl_size_ok(data):
    return len(data) >= 84 and 84 + 50 * struct.unpack_from("<I", data, 80)[0] == len(data)


def sniff(data):
    """The extension the content says it has, where it says so clearly
    (binary STL has no signature: None), so that a file behind the wrong
    extension is named for what it is instead of failing deep in a reader."""
    head = data[:4096].lstrip()
    low = head.lower()
    if head.startswith(b"PK\x03\x04"):
        return ".3mf"
    if head.startswith(b"ply") and b"end_header" in data[:65536]:
        return ".ply"
    if low.startswith(b"iso-10303-21"):
        return ".step"
    if low.startswith(b"solid") and b"facet" in data[:4096].lower():
        return ".stl"
    if re.search(rb"(?m)^\s*v\s+[-+.\d]", head) and re.search(rb"(?m)^\s*f\s+\d", data[:1 << 20]) \
            and not b"facet" in low:
        return ".obj"
    return None


def weld(mesh, tolerance=0.0):
    """Merge vertices at the same position (within `tolerance`, on a grid)."""
    V = mesh.vertices
    if len(V) == 0:
        return mesh
    key = V if tolerance <= 0 else np.round(V / tolerance)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    used = np.zeros(len(first), dtype=bool)
    used[inv[mesh.triangles].ravel()] = True
    # Renumber so that only referenced vertices stay, in a stable order.
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep = used[order]
    new_index = np.cumsum(keep) - 1
    F = new_index[rank[inv.ravel()]][mesh.triangles]
    Vn = V[first[order[keep]]]
    return Mesh(Vn, F, mesh.name)


def _read_stl(data, path):
    if len(data) >= 84:
        n = struct.unpack_from("<I", data, 80)[0]
        if 84 + 50 * n == len(data):
            return _read_stl_binary(data, n)
    head = data[:512].lstrip().lower()
    if head.startswith(b"solid") and b"facet" in data[:4096].lower():
        return _read_stl_ascii(data, path)
    if len(data) >= 84:
        n = struct.unpack_from("<I", data, 80)[0]
        expected = 84 + 50 * n
        if len(data) < expected:
            raise InputError(f"{path} is a truncated binary STL ({len(data)} bytes, the header promises "
                             f"{n} triangles = {expected} bytes)", "export the model again")
        raise InputError(f"{path} has {len(data) - expected} bytes after its {n} triangles",
                         "the file is damaged: export it again")
    raise InputError(f"{path} is too short to be an STL file ({len(data)} bytes)", "export the model again")


def _read_stl_binary(data, n):
    rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    arr = np.frombuffer(data, dtype=rec, count=n, offset=84)
    V = arr["v"].reshape(-1, 3).astype(np.float64)
    return V, np.arange(len(V)).reshape(-1, 3)


_FLOAT = rb"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf(?:inity)?))"
# STL keywords are case-insensitive in practice (some exporters write upper case)
_VERTEX_RE = re.compile(rb"vertex\s+" + _FLOAT + rb"\s+" + _FLOAT + rb"\s+" + _FLOAT, re.IGNORECASE)
_ENDLOOP_RE = re.compile(rb"endloop", re.IGNORECASE)


def _read_stl_ascii(data, path):
    nums = _VERTEX_RE.findall(data)
    if len(nums) % 3:
        raise InputError(f"{path}: an ASCII STL facet has {len(nums) % 3} vertices instead of 3",
                         "the file is truncated or damaged: export it again")
    loops = len(_ENDLOOP_RE.findall(data))
    if loops * 3 != len(nums):
        raise InputError(f"{path}: {len(nums)} vertices for {loops} facets in an ASCII STL",
                         "the file is truncated or damaged: export it again")
    V = np.array(nums, dtype=np.float64).reshape(-1, 3)
    return V, np.arange(len(V)).reshape(-1, 3)


def _read_obj(data, path):
    verts, faces = [], []
    for line in data.decode("utf-8", errors="replace").splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            idx = []
            for p in parts[1:]:
                i = int(p.split("/")[0])
                idx.append(i - 1 if i > 0 else len(verts) + i)
            for j in range(1, len(idx) - 1):   # fan: OBJ faces are planar polygons
                faces.append((idx[0], idx[j], idx[j + 1]))
    return np.array(verts, dtype=float).reshape(-1, 3), np.array(faces, dtype=np.int64).reshape(-1, 3)


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _read_ply(data, path):
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InputError(f"{path} is not a PLY file (no 'ply ... end_header' header)",
                         "export the model again as PLY, or as STL")
    nl = data.find(b"\n", end)
    header = data[:end].decode("ascii", errors="replace").splitlines()
    body = data[nl + 1:]
    fmt = None
    elements = []   # [name, count, [(name, type) or (name, 'list', count_type, item_type)]]
    for line in header:
        p = line.split()
        if not p:
            continue
        if p[0] == "format":
            fmt = p[1]
        elif p[0] == "element":
            elements.append([p[1], int(p[2]), []])
        elif p[0] == "property" and elements:
            if p[1] == "list":
                elements[-1][2].append((p[4], "list", _PLY_TYPES[p[2]], _PLY_TYPES[p[3]]))
            else:
                elements[-1][2].append((p[2], _PLY_TYPES[p[1]]))
    if fmt == "ascii":
        return _ply_ascii(body, elements, path)
    if fmt in ("binary_little_endian", "binary_big_endian"):
        return _ply_binary(body, elements, "<" if fmt == "binary_little_endian" else ">", path)
    raise InputError(f"{path}: unknown PLY format '{fmt}'", "export as ascii or binary PLY")


def _ply_ascii(body, elements, path):
    tokens = body.split()
    pos = 0
    V = F = None
    for name, count, props in elements:
        if name == "vertex":
            width = len(props)
            need = count * width
            if pos + need > len(tokens):
                raise InputError(f"{path}: PLY has fewer vertex values than its header says",
                                 "the file is truncated: export it again")
            arr = np.array(tokens[pos:pos + need], dtype=np.float64).reshape(count, width)
            pos += need
            names = [p[0] for p in props]
            V = arr[:, [names.index("x"), names.index("y"), names.index("z")]]
        elif name == "face":
            lists = [i for i, p in enumerate(props) if p[1] == "list"]
            if not lists:
                raise InputError(f"{path}: PLY faces have no vertex list", "export the model again")
            li = lists[0]
            tris = []
            # Fast path: every face a triangle and the list the only property.
            if len(props) == 1 and count:
                try:
                    arr = np.array(tokens[pos:pos + 4 * count], dtype=np.int64).reshape(count, 4)
                except ValueError:
                    arr = None
                if arr is not None and (arr[:, 0] == 3).all():
                    pos += 4 * count
                    F = arr[:, 1:]
                    continue
            for _ in range(count):
                row = []
                for i, p in enumerate(props):
                    if p[1] == "list":
                        k = int(tokens[pos])
                        vals = [int(t) for t in tokens[pos + 1:pos + 1 + k]]
                        if len(vals) < k:
                            raise InputError(f"{path}: PLY face list is cut short", "the file is truncated")
                        pos += 1 + k
                        if i == li:
                            row = vals
                    else:
                        pos += 1
                for j in range(1, len(row) - 1):
                    tris.append((row[0], row[j], row[j + 1]))
            F = np.array(tris, dtype=np.int64).reshape(-1, 3)
        else:
            for _ in range(count):   # skip unknown elements token by token
                for p in props:
                    if p[1] == "list":
                        pos += 1 + int(tokens[pos])
                    else:
                        pos += 1
    if V is None or F is None:
        raise InputError(f"{path}: PLY without vertices or faces", "export the model as a surface mesh")
    return V, F


def _ply_binary(body, elements, order, path):
    pos = 0
    V = F = None
    for name, count, props in elements:
        if all(p[1] != "list" for p in props):
            dt = np.dtype([(p[0], order + p[1]) for p in props])
            if pos + dt.itemsize * count > len(body):
                raise InputError(f"{path}: PLY {name} data is cut short", "the file is truncated: export it again")
            arr = np.frombuffer(body, dtype=dt, count=count, offset=pos)
            pos += dt.itemsize * count
            if name == "vertex":
                V = np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)
            continue
        # Elements with lists: try the common fixed layout (all lists of 3),
        # else walk the records.
        fixed = []
        for p in props:
            if p[1] == "list":
                fixed += [(p[0] + "_n", order + p[2]), (p[0], order + p[3], (3,))]
            else:
                fixed.append((p[0], order + p[1]))
        dt = np.dtype(fixed)
        arr = None
        if pos + dt.itemsize * count <= len(body):
            arr = np.frombuffer(body, dtype=dt, count=count, offset=pos)
            if not all((arr[p[0] + "_n"] == 3).all() for p in props if p[1] == "list"):
                arr = None
        lname = next(p[0] for p in props if p[1] == "list")
        if arr is not None:
            pos += dt.itemsize * count
            rows = arr[lname].astype(np.int64)
        else:
            tris = []
            for _ in range(count):
                for p in props:
                    if p[1] == "list":
                        ct = np.dtype(order + p[2])
                        it = np.dtype(order + p[3])
                        k = int(np.frombuffer(body, ct, 1, pos)[0])
                        pos += ct.itemsize
                        vals = np.frombuffer(body, it, k, pos).astype(np.int64)
                        pos += it.itemsize * k
                        if p[0] == lname:
                            tris += [(vals[0], vals[j], vals[j + 1]) for j in range(1, k - 1)]
                    else:
                        pos += np.dtype(p[1]).itemsize
            rows = np.array(tris, dtype=np.int64).reshape(-1, 3)
        if name == "face":
            F = rows
    if V is None or F is None:
        raise InputError(f"{path}: PLY without vertices or faces", "export the model as a surface mesh")
    return V, F


_3MF_UNITS = {"micron": 0.001, "millimeter": 1.0, "centimeter": 10.0, "inch": 25.4, "foot": 304.8,
              "meter": 1000.0}


def _read_3mf(data, path):
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        names = [n for n in z.namelist() if n.lower().endswith(".model")]
        if not names:
            raise InputError(f"{path}: a 3MF package without a 3D model part", "export the model again")
        main = next((n for n in names if n.lower() == "3d/3dmodel.model"), names[0])
        root = ET.fromstring(z.read(main))
    ns = root.tag[1:].split("}")[0] if root.tag.startswith("{") else ""
    q = (lambda t: f"{{{ns}}}{t}") if ns else (lambda t: t)
    unit = _3MF_UNITS.get(root.get("unit", "millimeter"), 1.0)
    objects = {}   # id -> ("mesh", V, F) or ("components", [(objectid, transform)])
    for obj in root.iter(q("object")):
        mesh = obj.find(q("mesh"))
        if mesh is not None:
            vs = [(float(v.get("x")), float(v.get("y")), float(v.get("z"))) for v in mesh.iter(q("vertex"))]
            ts = [(int(t.get("v1")), int(t.get("v2")), int(t.get("v3"))) for t in mesh.iter(q("triangle"))]
            objects[obj.get("id")] = ("mesh", np.array(vs, dtype=float).reshape(-1, 3),
                                      np.array(ts, dtype=np.int64).reshape(-1, 3))
            continue
        comps = obj.find(q("components"))
        if comps is not None:
            # an assembly: objects placed by transforms (how slicers save multi-part plates)
            objects[obj.get("id")] = ("components", [(c.get("objectid"), c.get("transform"))
                                                     for c in comps.iter(q("component"))])
    items = [(it.get("objectid"), it.get("transform")) for it in root.iter(q("item"))] or \
            [(k, None) for k in objects]
    Vs, Fs, n = [], [], 0

    def place(oid, m, depth):
        nonlocal n
        if depth > 16 or oid not in objects:
            if depth > 16:
                raise InputError(f"{path}: the 3MF components nest more than 16 deep (a cycle?)",
                                 "export the model again")
            return
        obj = objects[oid]
        if obj[0] == "mesh":
            V = obj[1] @ m[:3, :3] + m[3, :3]
            Vs.append(V)
            Fs.append(obj[2] + n)
            n += len(V)
        else:
            for cid, tr in obj[1]:
                place(cid, _3mf_matrix(tr) @ m, depth + 1)

    for oid, tr in items:
        place(oid, _3mf_matrix(tr), 0)
    if not Vs:
        raise InputError(f"{path}: the 3MF model holds no mesh objects", "export the model again")
    return np.vstack(Vs) * unit, np.vstack(Fs)


def _3mf_matrix(text):
    """A 3MF transform (12 numbers, row vectors) as a 4x4 matrix for v @ M."""
    m = np.eye(4)
    if text:
        m[:, :3] = np.array([float(x) for x in text.split()]).reshape(4, 3)
    return m


# --------------------------------------------------------------- checking

@dataclass
class MeshReport:
    triangles: int = 0
    vertices: int = 0
    bodies: int = 0
    degenerate: int = 0
    edges: int = 0
    open_edges: int = 0
    open_loops: list = field(default_factory=list)     # [(bbox_min, bbox_max, n_edges)]
    nonmanifold_edges: int = 0
    nonmanifold_where: tuple = ()
    misoriented_edges: int = 0
    intersecting_pairs: int = 0
    intersection_where: tuple = ()
    intersection_checked: str = "all"
    inverted: bool = False

    @property
    def watertight(self):
        return self.open_edges == 0 and self.nonmanifold_edges == 0

    @property
    def is_soup(self):
        return self.edges > 0 and self.open_edges > SOUP_OPEN_FRACTION * self.edges

    @property
    def closed_manifold(self):
        return self.watertight and self.misoriented_edges == 0

    def problems(self, lo=0.0, hi=1.0, name="the mesh"):
        """Short sentences, one per problem, for messages."""
        out = []
        if self.is_soup:
            out.append(f"{name} is a triangle soup, not a closed surface: {self.open_edges} of its "
                       f"{self.edges} edges are open, in {self.bodies} loose pieces")
        elif self.open_edges:
            where = "; ".join(_where(a, b, lo, hi) for a, b, _ in self.open_loops[:3])
            out.append(f"{name} is not watertight: {self.open_edges} open edges in "
                       f"{len(self.open_loops)} hole(s) ({where})")
        if self.nonmanifold_edges:
            out.append(f"{name} has {self.nonmanifold_edges} non-manifold edges (shared by more than two "
                       f"triangles), {_where(*self.nonmanifold_where, lo, hi)}")
        if self.misoriented_edges:
            out.append(f"{name} has {self.misoriented_edges} edges whose triangles are wound inconsistently")
        return out


def _where(lo, hi, mlo, mhi):
    """Where a box of problems lies, in words: flat boxes near the model's
    lowest z are 'the base'."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    mlo = np.broadcast_to(np.asarray(mlo, float), (3,))
    mhi = np.broadcast_to(np.asarray(mhi, float), (3,))
    size = np.maximum(mhi - mlo, 1e-12)
    box = f"x {lo[0]:.4g}..{hi[0]:.4g}, y {lo[1]:.4g}..{hi[1]:.4g}, z {lo[2]:.4g}..{hi[2]:.4g}"
    for ax in (2, 1, 0):
        if hi[ax] - lo[ax] < 0.05 * size[ax] or hi[ax] - lo[ax] < 0.05 * size.max():
            c = 0.5 * (lo[ax] + hi[ax])
            name = "xyz"[ax]
            if c - mlo[ax] < 0.1 * size[ax]:
                tag = " (the base)" if ax == 2 else f" (the model's lowest {name})"
            elif mhi[ax] - c < 0.1 * size[ax]:
                tag = " (the top)" if ax == 2 else f" (the model's highest {name})"
            else:
                tag = ""
            return f"around {name}={c:.4g}{tag}: {box}"
    return box


def check_mesh(mesh, intersections=True):
    """A `MeshReport` of everything that keeps `mesh` from bounding a solid."""
    V, F = mesh.vertices, mesh.triangles
    rep = MeshReport(triangles=len(F), vertices=len(V))
    if len(F) == 0:
        return rep
    rep.bodies = int(mesh.bodies().max()) + 1
    rep.degenerate = int(_degenerate(V, F).sum())
    edges, side_edge = mesh.edges()
    counts = np.bincount(side_edge.ravel(), minlength=len(edges))
    rep.edges = len(edges)
    open_e = np.flatnonzero(counts == 1)
    rep.open_edges = len(open_e)
    if len(open_e):
        lab = _edge_components(edges[open_e], len(V))
        for g in np.unique(lab):
            pts = V[edges[open_e[lab == g]].ravel()]
            rep.open_loops.append((pts.min(0), pts.max(0), int((lab == g).sum())))
        rep.open_loops.sort(key=lambda t: -t[2])
    nm = np.flatnonzero(counts > 2)
    rep.nonmanifold_edges = len(nm)
    if len(nm):
        pts = V[edges[nm].ravel()]
        rep.nonmanifold_where = (pts.min(0), pts.max(0))
    # A consistently wound surface uses each directed edge once.
    _, dcount = np.unique(F.ravel() * np.int64(len(V)) + np.roll(F, -1, axis=1).ravel(), return_counts=True)
    rep.misoriented_edges = int((dcount > 1).sum())
    if rep.closed_manifold:
        rep.inverted = signed_volume(mesh) < 0
    if intersections:
        pairs, checked = self_intersections(mesh)
        rep.intersecting_pairs = len(pairs)
        rep.intersection_checked = checked
        if len(pairs):
            pts = V[F[pairs.ravel()].ravel()]
            rep.intersection_where = (pts.min(0), pts.max(0))
    return rep


def signed_volume(mesh):
    V, F = mesh.vertices, mesh.triangles
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _degenerate(V, F):
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    size = np.ptp(V, axis=0).max() if len(V) else 1.0
    return rep | (np.linalg.norm(n, axis=1) <= (1e-12 * size) ** 2)


def _labels(pairs_a, pairs_b, n):
    """Connected-component labels of n nodes joined by (a, b) pairs: the
    smallest node of each component.

    Vectorised hooking and pointer jumping: each round hangs the larger of
    the two roots of every pair that still differ under the smaller one,
    then flattens every tree to its root. The smallest node of a component
    never hangs under anything, so it is the root left at the end. Trees
    merge along every pair at once, so meshes take a handful of rounds
    whatever their vertex order (bunny: 4, 1.1 ms; a 500k-triangle torus
    with its vertices shuffled: 6, 0.14 s)."""
    parent = np.arange(n)
    a = np.asarray(pairs_a, dtype=np.int64)
    b = np.asarray(pairs_b, dtype=np.int64)
    while len(a):
        ra, rb = parent[a], parent[b]
        lo, hi = np.minimum(ra, rb), np.maximum(ra, rb)
        split = lo != hi
        if not split.any():
            break
        np.minimum.at(parent, hi[split], lo[split])
        while True:
            up = parent[parent]
            if np.array_equal(up, parent):
                break
            parent = up
        # pairs already inside one tree stay so: keep only the others
        a, b = a[split], b[split]
    return parent


def _face_components(F, nv):
    lab = _labels(np.concatenate([F[:, 0], F[:, 1]]), np.concatenate([F[:, 1], F[:, 2]]), nv)
    fl = lab[F[:, 0]]
    if len(fl) == 0 or not fl.any():
        return np.zeros(len(fl), dtype=np.int64)     # one body (label 0 = vertex 0's)
    _, first, inv = np.unique(fl, return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first))   # number bodies in order of first triangle
    return rank[inv]


def _edge_components(E, nv):
    lab = _labels(E[:, 0], E[:, 1], nv)
    return lab[E[:, 0]]


def self_intersections(mesh, max_pairs=MAX_INTERSECTION_PAIRS):
    """Pairs of triangles (sharing no vertex) that cross each other, found on
    a uniform grid of triangle boxes and tested exactly with segment/triangle
    crossings (coplanar overlaps are not counted). Returns (pairs Kx2,
    'all' or 'N of M candidate pairs')."""
    V, F = mesh.vertices, mesh.triangles
    if len(F) < 2:
        return np.zeros((0, 2), dtype=np.int64), "all"
    T = V[F]
    lo, hi = T.min(axis=1), T.max(axis=1)
    ext = hi - lo
    cell = max(float(np.median(ext.max(axis=1))) * 2.0, 1e-9)
    origin = lo.min(axis=0)
    c0 = np.floor((lo - origin) / cell).astype(np.int64)
    c1 = np.floor((hi - origin) / cell).astype(np.int64)
    span = c1 - c0 + 1
    ncell = span.prod(axis=1)
    # Very large triangles would flood the grid; they go into their first cell
    # only (the check is then bounded, as stated in its result).
    ncell = np.where(ncell > 64, 1, ncell)
    tri = np.repeat(np.arange(len(F)), ncell)
    local = np.arange(ncell.sum()) - np.repeat(np.cumsum(ncell) - ncell, ncell)
    sp = span[tri]
    sp = np.where((ncell[tri] == 1)[:, None], 1, sp)
    ix = c0[tri, 0] + local % sp[:, 0]
    iy = c0[tri, 1] + (local // sp[:, 0]) % sp[:, 1]
    iz = c0[tri, 2] + local // (sp[:, 0] * sp[:, 1])
    dims = c1.max(axis=0) + 2
    key = (ix * dims[1] + iy) * dims[2] + iz
    order = np.argsort(key, kind="stable")
    key, tri = key[order], tri[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    sizes = np.diff(np.r_[starts, len(key)])
    npairs = sizes * (sizes - 1) // 2
    total = int(npairs.sum())
    checked = "all"
    if total == 0:
        return np.zeros((0, 2), dtype=np.int64), checked
    # All pairs within each cell, vectorised: each entry pairs with the
    # entries after it in its cell.
    grp_of = np.repeat(np.arange(len(starts)), sizes)
    cnt = sizes[grp_of] - 1 - (np.arange(len(key)) - starts[grp_of])
    first = np.repeat(np.arange(len(key)), cnt)
    step = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    if total > max_pairs:
        sel = np.linspace(0, total - 1, max_pairs).astype(np.int64)
        first, step = first[sel], step[sel]
        checked = f"{max_pairs} of {total} candidate pairs"
    # Box overlap and no shared vertex first (cheap, and most pairs go),
    # in blocks so the temporaries stay small; then one copy of each pair
    # (a pair can meet in several cells), keyed as one integer: far faster
    # than unique rows.
    nf = np.int64(len(F))
    keys = []
    block = 1 << 18
    for s0 in range(0, len(first), block):
        fi, st = first[s0:s0 + block], step[s0:s0 + block]
        a = tri[fi]
        b = tri[fi + 1 + st]
        ok = (a != b) & ((lo[a] <= hi[b]) & (lo[b] <= hi[a])).all(axis=1)
        a, b = a[ok], b[ok]
        fa, fb = F[a], F[b]
        share = (fa[:, :, None] == fb[:, None, :]).any(axis=(1, 2))
        a, b = a[~share], b[~share]
        keys.append(np.minimum(a, b) * nf + np.maximum(a, b))
    key = np.unique(np.concatenate(keys)) if keys else np.zeros(0, np.int64)
    pa = np.stack([key // nf, key % nf], axis=1)
    if len(pa) == 0:
        return pa, checked
    hit = _tri_tri_cross(T[pa[:, 0]], T[pa[:, 1]]) | _tri_tri_cross(T[pa[:, 1]], T[pa[:, 0]])
    return pa[hit], checked


def _tri_tri_cross(A, B):
    """True where an edge of triangle A passes through the interior of
    triangle B (Moller-Trumbore on segments, strict)."""
    hit = np.zeros(len(A), dtype=bool)
    e1 = B[:, 1] - B[:, 0]
    e2 = B[:, 2] - B[:, 0]
    scale = np.maximum(np.abs(e1).max(axis=1), np.abs(e2).max(axis=1))
    eps = 1e-9
    for k in range(3):
        o = A[:, k]
        d = A[:, (k + 1) % 3] - o
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        good = np.abs(det) > eps * scale ** 2 * np.maximum(np.abs(d).max(axis=1), 1e-300)
        inv = np.where(good, 1.0 / np.where(good, det, 1.0), 0.0)
        tv = o - B[:, 0]
        u = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        v = np.einsum("ij,ij->i", d, qv) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
        hit |= good & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)
    return hit


# ----------------------------------------------------------------- repair

def repair(mesh, hole_max_fraction=HOLE_MAX_FRACTION):
    """Merge near-duplicate vertices, drop degenerate and duplicate
    triangles, make the winding consistent and outward, close holes up to
    `hole_max_fraction` of the surface area. Returns (mesh, [changes])."""
    changes = []
    V, F = mesh.vertices, mesh.triangles
    size = float(np.ptp(V, axis=0).max()) if len(V) else 1.0
    nv = len(V)
    m = weld(mesh, tolerance=1e-6 * size)
    if len(m.vertices) < nv:
        changes.append(f"merged {nv - len(m.vertices)} duplicate vertices")
    V, F = m.vertices, m.triangles
    bad = _degenerate(V, F)
    if bad.any():
        changes.append(f"dropped {int(bad.sum())} degenerate triangles")
        F = F[~bad]
    F, dropped, kept = _drop_duplicates(F)
    if kept:
        changes.append(f"kept one copy of {kept} triangles stored twice, once each way round "
                       f"(a double-sided surface)")
    if dropped:
        changes.append(f"dropped {dropped} duplicate triangles")
    m = Mesh(V, F, mesh.name)
    flipped = _fix_winding(m)
    if flipped:
        changes.append(f"flipped {flipped} triangles to a consistent winding")
    ne = len(m.edges()[0])
    n_open = int((np.bincount(m.edges()[1].ravel(), minlength=ne) == 1).sum())
    if n_open > SOUP_OPEN_FRACTION * ne:
        changes.append(f"closed no holes: {n_open} of {ne} edges are open, the file holds loose "
                       f"triangles rather than a surface")
        closed = left = 0
    else:
        m, closed, edges_closed, left = _close_holes(m, hole_max_fraction)
    if closed:
        m._edges = None
        changes.append(f"closed {closed} hole(s) ({edges_closed} open edges) with fan patches")
    if left:
        changes.append(f"left {left} hole(s) open: each would add more than {hole_max_fraction:.0%} "
                       f"of the surface")
    # Outward: each closed body must enclose positive volume.
    flips = _orient_outward(m)
    if flips:
        changes.append(f"turned {flips} inside-out bodies outward")
    return m, changes


def _drop_duplicates(F):
    """Triangles on the same three vertices: copies wound the same way are
    one triangle. Copies wound both ways are either a zero-thickness fin
    inside a body (they cancel) or a surface exported double-sided (one copy
    stays): whichever leaves fewer edges that are not shared by exactly two
    triangles. -> (triangles, number dropped, number of two-way pairs kept)."""
    even = ((F[:, 0] < F[:, 1]).astype(int) + (F[:, 1] < F[:, 2]) + (F[:, 2] < F[:, 0])) == 2
    sign = np.where(even, 1, -1)
    _, first, inv = np.unique(np.sort(F, axis=1), axis=0, return_index=True, return_inverse=True)
    if len(first) == len(F):
        return F, 0, 0
    inv = inv.ravel()
    net = np.bincount(inv, weights=sign)
    both = np.bincount(inv, weights=(sign > 0)) * np.bincount(inv, weights=(sign < 0)) > 0
    cancel = np.zeros(len(F), dtype=bool)
    cancel[first] = net != 0
    # Keep a copy wound the way the majority is.
    flip = cancel & (np.sign(net[inv]) != sign)
    Fc = F.copy()
    Fc[flip] = Fc[flip][:, ::-1]
    cancelled = Fc[cancel]
    if not both[net == 0].any():
        return cancelled, int(len(F) - cancel.sum()), 0
    one = np.zeros(len(F), dtype=bool)
    one[first] = True
    single = F[one]          # first copy as stored: its winding is fixed later
    if _unpaired_edges(single) < _unpaired_edges(cancelled):
        return single, int(len(F) - one.sum()), int((both & (net == 0)).sum())
    return cancelled, int(len(F) - cancel.sum()), 0


def _unpaired_edges(F):
    """Edges not shared by exactly two triangles; an empty mesh is worst."""
    if len(F) == 0:
        return np.inf
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, counts = np.unique(E, axis=0, return_counts=True)
    return int((counts != 2).sum())


def _fix_winding(mesh):
    """Flip triangles so that neighbours across each two-triangle edge use it
    in opposite directions (breadth-first over the surface)."""
    F = mesh.triangles
    edges, side = mesh.edges()
    counts = np.bincount(side.ravel(), minlength=len(edges))
    # For each manifold edge, its two (triangle, side) uses.
    flat = side.ravel()
    order = np.argsort(flat, kind="stable")
    e_sorted = flat[order]
    starts = np.searchsorted(e_sorted, np.arange(len(edges)))
    two = np.flatnonzero(counts == 2)
    u0 = order[starts[two]]
    u1 = order[starts[two] + 1]
    t0, t1 = u0 // 3, u1 // 3
    # Same direction use -> they disagree (need a relative flip).
    a0 = F[t0, u0 % 3]
    a1 = F[t1, u1 % 3]
    differ = a0 == a1
    nbr = [[] for _ in range(len(F))]
    for x, y, d in zip(t0.tolist(), t1.tolist(), differ.tolist()):
        nbr[x].append((y, d))
        nbr[y].append((x, d))
    flip = np.zeros(len(F), dtype=bool)
    seen = np.zeros(len(F), dtype=bool)
    for s in range(len(F)):
        if seen[s]:
            continue
        seen[s] = True
        stack = [s]
        while stack:
            x = stack.pop()
            fx = flip[x]
            for y, d in nbr[x]:
                if not seen[y]:
                    seen[y] = True
                    flip[y] = fx ^ d
                    stack.append(y)
    n = int(flip.sum())
    if n * 2 > len(F):   # keep the majority as it was
        flip = ~flip
        n = len(F) - n
    if n:
        F[flip] = F[flip][:, ::-1]
        mesh._edges = None
    return n


def _orient_outward(mesh):
    F = mesh.triangles
    V = mesh.vertices
    bodies = mesh.bodies()
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    vol = np.einsum("ij,ij->i", a - V.mean(0), np.cross(b - V.mean(0), c - V.mean(0)))
    per = np.bincount(bodies, weights=vol)
    inside_out = np.flatnonzero(per < 0)
    if len(inside_out):
        sel = np.isin(bodies, inside_out)
        F[sel] = F[sel][:, ::-1]
        mesh._edges = None
    return len(inside_out)


def boundary_loops(mesh):
    """Open boundary loops as vertex index lists, each in the direction the
    adjacent triangles use it."""
    F = mesh.triangles
    edges, side = mesh.edges()
    counts = np.bincount(side.ravel(), minlength=len(edges))
    is_open = counts[side] == 1
    a = F[is_open]
    b = np.roll(F, -1, axis=1)[is_open]
    nxt = {}
    for x, y in zip(a.tolist(), b.tolist()):
        nxt.setdefault(x, []).append(y)
    loops = []
    while nxt:
        start = next(iter(nxt))
        loop = [start]
        cur = start
        while True:
            outs = nxt.get(cur)
            if not outs:
                break
            y = outs.pop()
            if not outs:
                del nxt[cur]
            if y == start:
                break
            loop.append(y)
            cur = y
        if len(loop) >= 3:
            loops.append(loop)
    return loops


def _close_holes(mesh, max_fraction):
    loops = boundary_loops(mesh)
    V = mesh.vertices
    T = V[mesh.triangles]
    surface = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum()
    newV, newF = [], []
    closed = edges = left = 0
    n = len(V)
    for loop in loops:
        pts = V[loop]
        c = pts.mean(axis=0)
        nxt = np.roll(pts, -1, axis=0)
        patch = 0.5 * np.linalg.norm(np.cross(pts - c, nxt - c), axis=1).sum()
        if patch > max_fraction * surface:
            left += 1
            continue
        idx = np.array(loop)
        # The patch uses each boundary edge a->b as b->a, so the winding agrees.
        tris = np.stack([np.roll(idx, -1), idx, np.full(len(idx), n)], axis=1)
        newV.append(c)
        newF.append(tris)
        n += 1
        closed += 1
        edges += len(loop)
    if not closed:
        return mesh, 0, 0, left
    V2 = np.vstack([V, np.array(newV)])
    F2 = np.vstack([mesh.triangles] + newF)
    return Mesh(V2, F2, mesh.name), closed, edges, left
