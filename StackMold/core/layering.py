"""From parts to a layered instance: loading the parts, placing them in the
mold frame, cutting each layer at its mid-plane, and splitting the cavity
into elements (one connected region of one material in one layer),
with face-brush regions and dissolvable fills.

Layer grid: the model is rotated so that the cast direction is +Z and moved
up so that its lowest point sits at z = layer_offset; layer k then spans
[k t, (k+1) t] and is cut at its mid-plane (k + 1/2) t. A layer offset thus
shifts the grid relative to the model by that amount.

Overlapping parts: a later part overrides earlier ones; in every layer the
region of part i is its section minus the sections of all parts j > i.
All polygon operations run on a 1e-6 mm grid, so the elements of a layer
share exact edges and partition the cavity.

Brushes name faces (B-rep) or triangles (mesh) by index, or by a selector
(brushes.Selector: heights, caps, normals, patches) that is resolved here,
after the model is turned to the cast direction, with the lowest point of
all parts at z = 0.

n = ceil((height + offset) / t) layers are cut; a first or last layer whose
mid-plane misses the model (a tip thinner than half a sheet) is dropped,
with a warning, and the grid moves with it.
"""

import math
import os
from dataclasses import dataclass, field, replace

import numpy as np
import shapely
import shapely.errors
from shapely.geometry import MultiPolygon, Polygon, box

from . import components as component_library
from . import brushes as selectors
from . import batches, castability, meshio, slicer
from .errors import InputError, MeshError, ParameterError
from .materials import MaterialLibrary
from .model import Component, Element, Instance, Layer, Layered, polygons
from .progress import NULL, Cancelled

GRID = castability.SNAP_GRID   # mm: the polygon grid of all set operations (declared once, in castability)
PIN_WIDTH = 4.0        # mm: the narrowest sheet piece a dowel pin goes through (2 mm pin, 1 mm each side)
MAX_LAYERS = 2000      # more layers than this needs force=True (a typo in the thickness, mostly)
DEFAULT_DISSOLVABLE = "beeswax"


@dataclass
class Model:
    """One loaded part: an exact B-rep (`shape`, a TopoDS_Shape) or a mesh
    (`mesh`, a meshio.Mesh), with its material. In the model frame after
    load_parts, in the mold frame in Layered.models."""
    kind: str                   # 'brep' | 'mesh'
    material: str
    name: str
    shape: object = None
    mesh: object = None
    notes: list = field(default_factory=list)    # what loading found or repaired

    @property
    def vertices(self):
        return None if self.mesh is None else self.mesh.vertices

    @property
    def triangles(self):
        return None if self.mesh is None else self.mesh.triangles


# ------------------------------------------------------------------ loading

def _library(options):
    lib = MaterialLibrary()
    if getattr(options, "materials_file", None):
        lib.load_file(options.materials_file)
    return lib


def load_parts(specs, options, progress=NULL):
    """[PartSpec] -> [Model] in the model frame. Every part is scaled by
    options.scale; meshes are checked, and repaired when options.repair is set."""
    specs = list(specs)
    if not specs:
        raise InputError("no parts given", "give at least one model file with its material")
    lib = _library(options)
    progress.stage("loading", total=len(specs))
    models = []
    for i, spec in enumerate(specs):
        lib[spec.material]   # unknown material: InputError listing the names
        models.append(_load_one(spec, i, options))
        if progress.report(i + 1, models[-1].name) is False:
            raise Cancelled()
    return models


def _load_one(spec, index, options):
    from .options import BrepText
    src = spec.source
    name = spec.name
    if isinstance(src, (str, os.PathLike)):
        path = os.fspath(src)
        name = name or os.path.splitext(os.path.basename(path))[0]
        ext = os.path.splitext(path)[1].lower()
        if ext in meshio.MESH_SUFFIXES:
            return _mesh_model(meshio.read_mesh(path, options.scale), spec.material, name, options)
        from .occ import shapes
        if ext in shapes.BREP_SUFFIXES:
            return _brep_model(shapes.scaled(shapes.read_shape(path), options.scale), spec.material, name, path)
        if not os.path.exists(path):
            raise InputError(f"cannot read {path}: no such file", "check the path")
        raise InputError(f"{path}: unknown model format '{ext or 'no extension'}'",
                         "give STEP, BREP, IGES, STL, OBJ, PLY or 3MF")
    name = name or f"part{index + 1}"
    if isinstance(src, BrepText):
        from .occ import shapes
        return _brep_model(shapes.scaled(shapes.from_brep_text(src.text), options.scale), spec.material, name, name)
    if isinstance(src, meshio.Mesh):
        m = meshio.Mesh(src.vertices * options.scale, src.triangles, name)
        return _mesh_model(meshio.weld(m), spec.material, name, options)
    if isinstance(src, (tuple, list)) and len(src) == 2:
        try:
            V = np.asarray(src[0], dtype=float).reshape(-1, 3) * options.scale
            F = np.asarray(src[1], dtype=np.int64).reshape(-1, 3)
        except (TypeError, ValueError):
            raise InputError(f"part '{name}': a mesh must be (vertices Nx3, triangles Mx3)",
                             "pass numpy arrays of vertex coordinates and vertex indices") from None
        if len(F) == 0 or F.min() < 0 or F.max() >= len(V):
            raise InputError(f"part '{name}': triangles point at missing vertices (or there are none)",
                             "indices must be 0..N-1 into the vertex array")
        return _mesh_model(meshio.weld(meshio.Mesh(V, F, name)), spec.material, name, options)
    try:
        from .occ import shapes
        if shapes.is_shape(src):
            return _brep_model(shapes.scaled(src, options.scale), spec.material, name, name)
    except ImportError:
        pass
    raise InputError(f"part '{name}': cannot use a {type(src).__name__} as a model",
                     "give a file path, BrepText, an OCP shape or (vertices, triangles)")


def _brep_model(shape, material, name, where):
    from .occ import shapes
    if shape is None or shape.IsNull():
        raise InputError(f"{where} holds no shape", "export the solid again")
    solids = shapes.solid_list(shape)
    if not solids:
        raise InputError(f"{where} holds no closed solid (only faces or shells)",
                         "close the shape into a solid in your modeller before molding it")
    notes = []
    if shapes.volume(shape) <= 0:
        raise InputError(f"{where} encloses no volume (an inside-out or empty solid)",
                         "fix the solid in your modeller (reverse it or rebuild it)")
    if len(solids) > 1:
        notes.append(f"part '{name}' holds {len(solids)} solids; they are cast as one material")
    return Model("brep", material, name, shape=shape, notes=notes)


def _mesh_model(mesh, material, name, options):
    report = meshio.check_mesh(mesh)
    lo, hi = mesh.bounds
    notes = []
    problems = report.problems(lo, hi, name)
    if report.is_soup:
        raise MeshError(problems[0], "export the model as one closed solid (the file holds loose triangles)")
    if problems:
        if not options.repair:
            raise MeshError("; ".join(problems),
                            "turn on mesh repair (--repair / the mold's Repair property) to merge vertices, fix the winding and "
                            "close small holes, or close the mesh in your modeller")
        mesh, changes = meshio.repair(mesh)
        if changes:
            # Repair does not move surfaces: the crossing test of the first
            # check still stands.
            after = meshio.check_mesh(mesh, intersections=False)
            after.intersecting_pairs = report.intersecting_pairs
            after.intersection_where = report.intersection_where
        else:
            after = report       # the same triangles: the same findings
        notes.append(f"repaired '{name}': " + "; ".join(changes or ["nothing to change"]))
        left = after.problems(lo, hi, name)
        if after.open_edges and not after.nonmanifold_edges and after.open_edges == report.open_edges:
            raise MeshError("; ".join(left), "the holes are too large to close automatically: "
                                             "close them in your modeller")
        if left:
            notes.append("after repair " + "; ".join(left)
                         + ": the sections there are rebuilt with the even-odd rule, check them")
        report = after
    elif report.inverted:
        mesh = meshio.Mesh(mesh.vertices, mesh.triangles[:, ::-1], name)
        notes.append(f"'{name}' was inside out (inward normals); turned it outward")
    if report.intersecting_pairs:
        lo_i, hi_i = report.intersection_where
        notes.append(f"'{name}' intersects itself ({report.intersecting_pairs} triangle pairs, "
                     f"x {lo_i[0]:.4g}..{hi_i[0]:.4g}, y {lo_i[1]:.4g}..{hi_i[1]:.4g}, "
                     f"z {lo_i[2]:.4g}..{hi_i[2]:.4g}); sections use the even-odd rule there")
    return Model("mesh", material, name, mesh=mesh, notes=notes)


# -------------------------------------------------------------- orientation

def rotation_to_z(direction):
    """The rotation that maps `direction` to +Z: the smallest turn about the
    axis direction x Z (identity if already +Z; a half turn about X if -Z)."""
    d = np.asarray(direction, dtype=float).ravel()
    if d.shape != (3,) or not np.isfinite(d).all() or not np.abs(d).max() > 0:
        raise ParameterError(f"cast direction {tuple(direction)} is not a 3D direction",
                             "give three numbers, not all zero, e.g. 0,0,1")
    d = d / np.abs(d).max()   # a tiny vector still has a direction
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(d @ z)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(d, z)
    s = np.linalg.norm(axis)
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def mold_rotation(options):
    if options.rotation is not None:
        R = np.asarray(options.rotation, dtype=float)
        if R.size != 9:
            raise ParameterError("rotation is not a 3x3 matrix", "give 9 numbers, row by row")
        R = R.reshape(3, 3)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ParameterError("rotation is not a proper rotation (orthonormal, determinant +1)",
                                 "give a rotation matrix, or a cast direction instead")
        return R
    return rotation_to_z(options.direction)


def _place(models, R):
    placed = []
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for m in models:
        if m.kind == "brep":
            from .occ import shapes
            s = shapes.transformed(m.shape, R)
            a, b = shapes.bounds(s)
            placed.append(replace(m, shape=s))
        else:
            mm = m.mesh.transformed(R, np.zeros(3))
            a, b = mm.bounds
            placed.append(replace(m, mesh=mm))
        lo = np.minimum(lo, a)
        hi = np.maximum(hi, b)
    return placed, lo, hi


def _move(models, t):
    out = []
    for m in models:
        if m.kind == "brep":
            from .occ import shapes
            out.append(replace(m, shape=shapes.translated(m.shape, *t)))
        else:
            mm = meshio.Mesh(m.mesh.vertices + t, m.mesh.triangles, m.mesh.name)
            out.append(replace(m, mesh=mm))
    return out


# ---------------------------------------------------------------- polygons

def _clean(geom):
    """Snap to the grid and keep polygons only (MultiPolygon)."""
    if geom is None or geom.is_empty:
        return MultiPolygon()
    if not geom.is_valid:
        geom = shapely.make_valid(geom)
    g = shapely.set_precision(geom, GRID)
    return slicer.as_multipolygon(g)


def _union(geoms):
    geoms = [g for g in geoms if g is not None and not g.is_empty]
    if not geoms:
        return MultiPolygon()
    return slicer.as_multipolygon(shapely.union_all(geoms, grid_size=GRID))


def _diff(a, b):
    if a.is_empty or b.is_empty:
        return a
    return slicer.as_multipolygon(shapely.difference(a, b, grid_size=GRID))


def _inter(a, b):
    if a.is_empty or b.is_empty:
        return MultiPolygon()
    return slicer.as_multipolygon(shapely.intersection(a, b, grid_size=GRID))


def _thin(poly, width):
    """True where a polygon is narrower than `width` everywhere."""
    return width > 0 and poly.buffer(-0.5 * width, join_style="mitre").is_empty


# ---------------------------------------------------------------- sections

def _section_part(m, zmids, options, want_faces, tick=None):
    """Per layer: (MultiPolygon, [faces] or None); plus the mesh sections."""
    if m.kind == "mesh":
        secs = slicer.slice_mesh(m.mesh, zmids)
        # A mesh section has a vertex at every triangle edge it crosses: far
        # more than a laser can tell apart. Thin them to the chordal
        # tolerance (topology kept) before anything is built from them.
        tol = options.chordal_tolerance
        return [(_clean(shapely.simplify(p, tol, preserve_topology=True) if tol > 0 else p), None)
                for p in secs.polygons], secs
    from .occ import section, shapes
    lo, hi = shapes.bounds(m.shape)
    out = []
    for z in zmids:
        if z < lo[2] - 1e-9 or z > hi[2] + 1e-9:
            out.append((MultiPolygon(), [] if want_faces else None))
            continue
        sec = section.section(m.shape, z, options.chordal_tolerance)
        out.append((_clean(sec.multipolygon), sec.faces))
        if tick is not None:
            tick(len(out) - 1)
    return out, None


def _brush_region(m, brush, k, z, part_poly, mesh_secs, options):
    """The part of the part's section that brush paints in layer k."""
    if part_poly.is_empty:
        return MultiPolygon()
    if m.kind == "mesh":
        segs = mesh_secs.segments(k, brush.faces)
        if len(segs) == 0:
            return MultiPolygon()
        lines = shapely.line_merge(shapely.union_all(shapely.linestrings(segs)))
    else:
        from .occ import section, shapes
        faces = shapes.face_list(m.shape)
        chosen = [faces[i] for i in brush.faces]
        lines = section.cut_curves(chosen, z, options.chordal_tolerance)
        if lines.is_empty:
            return MultiPolygon()
        lines = shapely.line_merge(lines)
    if brush.mode == "chord":
        pieces = []
        for ln in shapely.get_parts(lines):
            if len(ln.coords) >= 3:
                pieces.append(shapely.make_valid(Polygon(ln.coords)))
        region = _union(pieces)
    else:
        region = _clean(lines.buffer(brush.depth))
    return _inter(region, part_poly)


def _check_brushes(models, brushes, lib):
    for b in brushes:
        if not 0 <= b.part < len(models):
            raise ParameterError(f"brush on part {b.part}, but there are {len(models)} parts",
                                 f"number parts from 0 to {len(models) - 1}")
        lib[b.material]
        if b.mode not in ("depth", "chord"):
            raise ParameterError(f"brush mode '{b.mode}' is unknown", "use 'depth' or 'chord'")
        if b.mode == "depth" and not b.depth > 0:
            raise ParameterError(f"brush depth {b.depth} mm is not positive", "give a depth like 2 (mm)")
        m = models[b.part]
        if m.kind == "mesh":
            n = len(m.mesh.triangles)
        else:
            from .occ import shapes
            n = len(shapes.face_list(m.shape))
        bad = [f for f in b.faces if not 0 <= int(f) < n]
        if bad:
            what = "triangles" if m.kind == "mesh" else "faces"
            raise ParameterError(f"brush on part '{m.name}' names {what} {bad[:5]} it does not have",
                                 f"it has {n} {what}, numbered from 0")


def _lowest_z(models):
    """The lowest z of all parts, in their own frame."""
    lo = np.inf
    for m in models:
        if m.kind == "mesh":
            lo = min(lo, float(m.mesh.vertices[:, 2].min()))
        else:
            from .occ import shapes
            lo = min(lo, float(shapes.bounds(m.shape)[0][2]))
    return lo


def _resolve_brushes(placed, brushes, base_z):
    """Brushes whose faces are selectors (brushes.Selector: heights, caps,
    normals, patches) -> brushes with face index lists, resolved on the
    parts as given (the model's own frame) with heights from `base_z`.
    Face indices are the same in every frame, so the result holds for the
    placed parts too."""
    out, notes = [], []
    for b in brushes:
        if not isinstance(b.faces, selectors.Selector) or b.faces.kind == "index":
            out.append(b if not isinstance(b.faces, selectors.Selector) else replace(b, faces=list(b.faces)))
            continue
        m = placed[b.part]
        faces = selectors.resolve(b.faces, m, base_z)
        what = "triangles" if m.kind == "mesh" else "faces"
        if len(faces) == 0:
            raise ParameterError(f"brush '{b.faces.text}' picks no {what} of part '{m.name}'",
                                 "widen it (a larger percentage, angle or radius, another height); "
                                 "heights are in mm above the model's lowest point, in the model's own frame")
        notes.append(f"brush '{b.faces.text}' ({b.material}) paints {len(faces)} {what} of part '{m.name}'")
        out.append(replace(b, faces=faces.tolist()))
    return out, notes


# ------------------------------------------------------------------ instance

def make_instance(models, brushes=(), components=(), options=None, progress=NULL,
                  dissolvable=None, force=False):
    """[Model] (+ brushes, components) -> model.Layered in the mold frame."""
    from .options import Options
    options = (options or Options()).checked()
    models = list(models)
    brushes = list(brushes)
    if not models:
        raise InputError("no parts to slice", "give at least one model with its material")
    lib = _library(options)
    for m in models:
        lib[m.material]
    for b in brushes:
        if not 0 <= b.part < len(models):
            raise ParameterError(f"brush on part {b.part}, but there are {len(models)} parts",
                                 f"number parts from 0 to {len(models) - 1}")
    wax = dissolvable or getattr(options, "dissolvable", None) or DEFAULT_DISSOLVABLE
    if not lib[wax].dissolvable:
        raise ParameterError(f"material '{wax}' is not dissolvable",
                             "name a dissolvable material (e.g. beeswax) for trapped fills")
    t = float(options.sheet_thickness)
    R = mold_rotation(options)
    placed, lo, hi = _place(models, R)
    # selectors in the model's own frame: the same faces whatever the cast direction
    brushes, brush_notes = _resolve_brushes(models, brushes, _lowest_z(models))
    _check_brushes(models, brushes, lib)
    height = float(hi[2] - lo[2])
    if not height > 0:
        raise InputError("the model is flat (no height along the cast direction)",
                         "check the cast direction, or give a solid model")
    if t > height + 1e-9:
        fix = f"use at most {height:.4g} mm (e.g. {max(height / 10, 0.1):.3g} mm)"
        if height < 10.0:
            # Mesh files carry no units: a model this small is mostly in metres or inches.
            k = 100.0 / height
            k = float(f"{k:.2g}")
            fix = (f"the model is probably not in millimetres: scale it by {k:g} (--scale {k:g} / the mold's Scale "
                   f"property) for about {height * k:.0f} mm, or " + fix)
        raise ParameterError(f"sheet thickness {t:g} mm is larger than the model ({height:.4g} mm tall)", fix)
    offset = float(options.layer_offset)
    n = int(math.ceil((height + offset) / t - 1e-9))
    if n > MAX_LAYERS and not force:
        raise ParameterError(f"{n} layers of {t:g} mm for a model {height:.4g} mm tall (more than {MAX_LAYERS})",
                             "check the thickness and the model's units (--scale / Scale), or confirm with --force / AllowManySheets")
    from . import budget
    budget.check_layers(n, t, height)    # even with force: never past the memory there is
    translation = np.array([0.0, 0.0, offset - lo[2]])
    placed = _move(placed, translation)
    zmids = (np.arange(n) + 0.5) * t

    warnings = []
    for m in placed:
        warnings += m.notes
    warnings += brush_notes
    progress.stage("slicing", total=len(placed) * n)
    want_faces = any(m.kind == "brep" for m in placed)
    sections, mesh_secs = [], []
    for i, m in enumerate(placed):
        def tick(k, i=i, m=m):      # a solid is cut layer by layer: say so after each layer
            if progress.report(i * n + k + 1, m.name) is False:
                raise Cancelled()
        s, ms = _section_part(m, zmids, options, want_faces, tick)
        sections.append(s)
        mesh_secs.append(ms)
        if progress.report((i + 1) * n, m.name) is False:
            raise Cancelled()

    used = set()
    _, all_regions, exact = _regions(placed, sections, brushes, mesh_secs, zmids, options, used)
    for i, b in enumerate(brushes):
        if i not in used:
            warnings.append(f"a brush of {b.material} on part '{placed[b.part].name}' paints nothing: no layer's "
                            f"mid-plane crosses its faces (flat faces lie between the planes, or the faces are "
                            f"covered by a later part or brush); pick faces that run across layers")
    # rule 1 (castability.md): regularise every layer at min_feature before
    # elements are formed, and report the largest change
    before_reg = all_regions
    all_regions, change, changed = _regularise(all_regions, options)
    warnings += _vanished_parts(placed, sections, before_reg, all_regions, options)
    all_regions = _align(all_regions, options, changed)
    all_regions, absorbed = _small_regions(all_regions, placed, sections, t, options, changed)
    objects = [_union([g for _, g in regs]) for regs in all_regions]
    if change is not None and all(o.is_empty for o in objects):
        raise ParameterError(f"every section of the model is narrower than min_feature {options.min_feature:g} mm: "
                             f"nothing of it can be cut or cast",
                             f"thicken the model, or give a smaller feature size (e.g. --min-feature "
                             f"{options.min_feature / 2:g}) if your laser and material allow it")
    # A tip that ends below its layer's mid-plane leaves that layer empty:
    # such end layers are dropped (the grid moves with them).
    full = [k for k in range(n) if not objects[k].is_empty]
    if not full:
        raise InputError("the sections of the model are empty (it is thinner than half a sheet)",
                         "check the model's units (--scale / Scale) or use thinner sheets")
    k0, k1 = full[0], full[-1]
    if k0 > 0 or k1 < n - 1:
        if k0 > 0:
            warnings.append(f"the lowest {k0 * t - offset:.3g} mm of the model end below the first "
                            f"mid-plane and are not in any layer; a layer offset moves the grid")
        if k1 < n - 1:
            top = height + offset - (k1 + 1) * t
            warnings.append(f"the top {top:.3g} mm of the model end above the last mid-plane and are not in "
                            f"any layer; a layer offset moves the grid")
        all_regions, exact, objects = all_regions[k0:k1 + 1], exact[k0:k1 + 1], objects[k0:k1 + 1]
        changed = {k - k0: g for k, g in changed.items() if k0 <= k <= k1}
        sections = [s[k0:k1 + 1] for s in sections]
        shift = np.array([0.0, 0.0, -k0 * t])
        if k0:
            placed = _move(placed, shift)
            translation = translation + shift
        n = k1 - k0 + 1
    warnings += _stack_height_warning(n, t, height)
    fills, lips = _dissolvable(objects, options)
    if lips:
        # object overhanging an island by less than min_feature would lock
        # the island piece in: the lip becomes object below it
        all_regions, lip_change = _cut_lips(all_regions, lips)
        for k, lip in lips:
            changed[k] = _union([changed.get(k, MultiPolygon()), lip])
        objects = [_union([g for _, g in regs]) for regs in all_regions]
        if lip_change is not None and (change is None or lip_change[0] > change[0]):
            change = (lip_change[0], lip_change[1] + k0, lip_change[2])   # layers counted before trimming
    if change is not None:
        # fills and the regularised object partition each layer on the grid
        fills = [_diff(f, o) if not f.is_empty else f for f, o in zip(fills, objects)]
    warnings += _part_warnings(placed, sections, objects, n, t, options)

    # Elements: layer order, then a stable geometric order.
    progress.stage("elements", total=n)
    inst_layers = []
    count = 0
    slivers = {}
    for k in range(n):
        pieces = []
        for mat, geom in all_regions[k]:
            pieces += [(mat, p) for p in geom.geoms]
        if not fills[k].is_empty:
            pieces += [(wax, p) for p in fills[k].geoms]
        pieces, moved = _absorb_slivers(pieces, options.min_feature)
        if moved is not None:
            changed[k] = _union([changed.get(k, MultiPolygon()), moved])
        pieces.sort(key=lambda mp: (round(mp[1].bounds[0], 4), round(mp[1].bounds[1], 4), mp[0],
                                    round(mp[1].area, 4)))
        els = []
        for mat, p in pieces:
            if p.area <= options.eps_area:
                continue
            p = shapely.orient_polygons(p)
            els.append(Element(f"e{count}", k, mat, p))
            count += 1
            if _thin(p, options.min_feature):
                slivers.setdefault(k, []).append(els[-1].id)
        layer = Layer(k, k * t, (k + 1) * t, els)
        inst_layers.append(layer)
        if progress.report(k + 1) is False:
            raise Cancelled()
    if want_faces:
        _attach_breps(inst_layers, exact, fills, options, changed)
    if slivers:
        ks = sorted(slivers)
        ids = [e for k in ks for e in slivers[k]]
        warnings.append(f"slivers narrower than {options.min_feature:g} mm in layers "
                        f"{_ranges(ks)} (elements {', '.join(ids[:8])}{'...' if len(ids) > 8 else ''}): "
                        f"they cannot be cut or cast cleanly; use thinner sheets "
                        f"(e.g. {t / 2:g} mm) or thicken the model there")

    cav = [e.polygon for l in inst_layers for e in l.elements]
    if not cav:
        raise InputError("the sections of the model are empty",
                         "check that the parts are closed solids in millimetres (--scale / Scale)")
    x0, y0, x1, y1 = shapely.total_bounds(np.array(cav, dtype=object))
    mg = options.margin
    outline = box(x0 - mg, y0 - mg, x1 + mg, y1 + mg)
    used = sorted({e.material for l in inst_layers for e in l.elements})
    mats = {name: lib[name] for name in used}
    inst = Instance(t, outline, mats, inst_layers, eps_len=options.eps_len, eps_area=options.eps_area)

    comp_specs = []
    for c in components:
        spec, comp = _component(c, R, translation, t, n)
        _check_on_surface(spec, placed)
        spec = _snap_to_surface(spec, placed)
        comp.extra["point"] = [round(x, 6) for x in spec.point]
        # the fixture is an occupant of the plan: its layers are what it occupies
        from . import occupants
        from .fabrication.labels import fixture_id
        occ = occupants.fixture_occupant(spec, inst, fixture_id(spec.id),
                                         getattr(options, "min_inlet", None), getattr(options, "print_clearance", None))
        comp.layers = occ.layers
        inst.occupants.append(occ)
        comp_specs.append(spec)
        inst.components.append(comp)
    reg = None
    if change is not None and change[0] > 0:
        mm, k, xy = change
        k = k - k0 if k >= k0 else k
        reg = {"max_mm": round(mm, 4), "layer": int(k), "at": tuple(round(v, 4) for v in xy) if xy else None}
        where = f" at ({xy[0]:.1f}, {xy[1]:.1f})" if xy else ""
        # changes within the slicing's own chordal tolerance are not news
        if mm > max(options.chordal_tolerance, 0.05 * options.min_feature):
            warnings.append(f"parts narrower than min_feature {options.min_feature:g} mm were removed or merged "
                            f"(regularisation): the object changes by up to {mm:.2f} mm (layer {k}{where}); "
                            f"thicken the model there, or use a smaller --min-feature if your laser cuts finer")
    if absorbed:
        # rule 1's minimum batch: what changed material, in the trimmed layers
        inst.extra["small_regions"] = [dict(a, layers=[a["layers"][0] - k0, a["layers"][1] - k0]) for a in absorbed]
        warnings.append(batches.absorbed_warning(inst.extra["small_regions"], options.min_batch_ml))
    if reg is not None:
        inst.extra["regularisation"] = dict(reg, at=list(reg["at"]) if reg["at"] else None,
                                            min_feature=float(options.min_feature))
    return Layered(inst, placed, tuple(map(tuple, R.tolist())), tuple(translation.tolist()),
                   comp_specs, warnings, reg)


def _regularise(all_regions, options):
    """Rule 1 per layer (castability.regularise_layer) -> (regions, the
    largest change (mm, layer, (x, y)) or None, {layer: the changed pieces})."""
    w = float(options.min_feature)
    if w <= 0:
        return all_regions, None, {}
    out, worst, changed = [], None, {}
    for k, regs in enumerate(all_regions):
        pieces = []
        try:
            new, (mm, xy) = castability.regularise_layer(regs, w, options.eps_area, grid=GRID, record=pieces)
        except shapely.errors.GEOSException:
            # GEOS can fail on nearly collinear edges from a mesh section: the
            # same regions snapped to a coarser grid are regularised instead
            snapped = [(m, _clean(shapely.set_precision(shapely.make_valid(g), 1e3 * GRID))) for m, g in regs]
            pieces = []
            new, (mm, xy) = castability.regularise_layer(snapped, w, options.eps_area, grid=1e3 * GRID,
                                                         record=pieces)
        if xy is not None and len(new) > 1:
            # snapped one by one, neighbours may overlap by a rounding: the
            # regions partition the layer again on the grid
            part, taken = [], MultiPolygon()
            for m, g in new:
                g = _diff(_clean(g), taken)
                if not g.is_empty:
                    part.append((m, g))
                    taken = _union([taken, g])
            new = part
        out.append([(m, slicer.as_multipolygon(g)) for m, g in new])
        if xy is not None:
            changed[k] = _union(pieces)
            if worst is None or mm > worst[0]:
                worst = (mm, k, xy)
    return out, worst, changed


def _absorb_slivers(pieces, width):
    """Rule 1 once more, after brushes, lips and fills have split a layer:
    the parts of a material piece narrower than `width` (what an opening
    by width/2 takes off) go to the touching piece of another material
    they share most boundary with, so no element is a sliver a laser
    cannot cut or a pour cannot fill. Parts touching nothing stay (the
    sliver warning names them). -> (pieces, moved geometry or None)."""
    mats = [m for m, _ in pieces]
    if width <= 0 or len(set(mats)) < 2:
        return pieces, None       # a sliver only ever moves to another material
    geoms = [g for _, g in pieces]
    moved = []
    for i in range(len(geoms)):
        g = geoms[i]
        if g.is_empty or not castability.narrow(g, width):
            continue
        lost = g.difference(castability.opening(g, width))
        for q in polygons(lost):
            if q.area <= 1e-9:
                continue
            grown = q.buffer(1e-4)
            best, shared = None, 0.0
            for j in range(len(geoms)):
                if j == i or mats[j] == mats[i] or geoms[j].is_empty:
                    continue
                ln = grown.intersection(geoms[j].boundary).length
                if ln > shared:
                    best, shared = j, ln
            if best is None:
                continue
            merged = _union([geoms[best], MultiPolygon([q])])
            if len(merged.geoms) != 1:
                continue           # would not join up: leave it where it is
            geoms[best] = merged.geoms[0]
            geoms[i] = _diff(geoms[i], MultiPolygon([q]))
            moved.append(q)
    if not moved:
        return pieces, None
    out = []
    for m, g in zip(mats, geoms):
        out += [(m, p) for p in polygons(g)]
    return out, _union([MultiPolygon([q]) for q in moved])


def _vanished_parts(placed, sections, before, after, options):
    """A part the regularisation took away whole (every section of it
    narrower than min_feature, e.g. a thin wall around a core) is named: the
    deviation alone would not say that a part is gone."""
    if len(placed) < 2 or before is after:
        return []
    out = []
    for i, m in enumerate(placed):
        had = left = 0.0
        for k, sec in enumerate(sections[i]):
            poly = sec[0]
            if poly.is_empty:
                continue
            was = [g for mat, g in before[k] if mat == m.material]
            now = [g for mat, g in after[k] if mat == m.material]
            had += _inter(poly, _union(was)).area if was else 0.0
            left += _inter(poly, _union(now)).area if now else 0.0
        if had > 0 and left < 0.01 * had:
            into = sorted({mat for k in range(len(after)) for mat, g in after[k]
                           if not sections[i][k][0].is_empty and _inter(sections[i][k][0], g).area > 0} - {m.material})
            out.append(f"part '{m.name}' ({m.material}) is narrower than min_feature {options.min_feature:g} mm "
                       f"everywhere and is gone from the mold (regularisation)"
                       f"{': its place is ' + ', '.join(into) if into else ''}; thicken it, or use a smaller "
                       f"--min-feature if your laser cuts finer")
    return out


def _align(all_regions, options, changed):
    """Boundaries between materials that lie within the slicing's own
    tolerance of the same boundary in the layer below are made to coincide
    (castability.align_interfaces): sections of two parts meeting there are
    simplified one by one, and their few-hundredths overhangs would stack
    the casts of a wall and its core layer by layer. `changed` gets the
    moved slivers (their exact faces no longer match)."""
    tol = 2.0 * float(options.chordal_tolerance)
    if tol <= 0 or len({m for regs in all_regions for m, _ in regs}) < 2:
        return all_regions
    moved = []
    out, _ = castability.align_interfaces(all_regions, tol, options.eps_area, GRID, float(options.min_feature),
                                          record=moved)
    for k, g in moved:
        changed[k] = _union([changed.get(k, MultiPolygon()), g])
    return [[(m, slicer.as_multipolygon(g)) for m, g in regs] for regs in out]


def _small_regions(all_regions, placed, sections, t, options, changed):
    """Rule 1's minimum batch (batches.absorb_small_regions): regions of a
    material that can never make a batch become their neighbour; the parts
    that are themselves below a batch stay. `changed` gets the pieces."""
    mb = float(getattr(options, "min_batch_ml", 0.0) or 0.0)
    if mb <= 0:
        return all_regions, []
    spill = float(getattr(options, "spillage", 0.15))
    factor = t / 1000.0 * (1.0 + spill)
    whole = []
    for i, m in enumerate(placed):
        fps = {k: sec[0] for k, sec in enumerate(sections[i]) if not sec[0].is_empty}
        if sum(g.area for g in fps.values()) * factor < mb:
            whole.append((m.material, fps))
    out, absorbed, moved = batches.absorb_small_regions(all_regions, t, mb, spill, whole, options.eps_area)
    for k, g in moved.items():
        changed[k] = _union([changed.get(k, MultiPolygon()), g])
    return out, absorbed


def _cut_lips(all_regions, lips):
    """Each lip [(island layer k, geometry)] becomes object in layer k, given
    to the material it borders most there: the island piece shrinks to
    what can be lifted out past the object above, and no sheet sliver is
    left (taking the lip off the layers above would leave one there).
    -> (regions, (mm, layer, (x, y)) or None)."""
    worst = None
    out = list(all_regions)
    for k, lip in lips:
        regs = [(m, g) for m, g in out[k]]
        if not regs:
            continue
        for piece in lip.geoms:
            grown = piece.buffer(1e-4)
            i = max(range(len(regs)), key=lambda j: grown.intersection(regs[j][1].boundary).length)
            regs[i] = (regs[i][0], _union([regs[i][1], MultiPolygon([piece])]))
            # a lip is a band; its width is about twice its area over its length
            mm = 2 * piece.area / piece.length if piece.length > 0 else 0.0
            if worst is None or mm > worst[0]:
                c = piece.representative_point()
                worst = (mm, k, (c.x, c.y))
        out[k] = regs
    return out, worst


def _regions(placed, sections, brushes, mesh_secs, zmids, options, used=None):
    """Per layer: [(material, MultiPolygon)] with later parts and brushes
    overriding; and per layer the exact faces per material for BREP."""
    n = len(zmids)
    want_faces = any(m.kind == "brep" for m in placed)
    regions = []
    exact = []
    for k in range(n):
        polys = [sections[i][k][0] for i in range(len(placed))]
        later = MultiPolygon()
        parts = [None] * len(placed)
        for i in range(len(placed) - 1, -1, -1):
            parts[i] = _diff(polys[i], later)
            if i and not polys[i].is_empty:     # the first part overrides none
                later = _union([later, polys[i]])
        by_mat = {}
        for i, m in enumerate(placed):
            region = parts[i]
            if region.is_empty:
                continue
            painted = []
            for bi, b in enumerate(brushes):
                if b.part != i:
                    continue
                br = _brush_region(m, b, k, zmids[k], polys[i], mesh_secs[i], options)
                br = _inter(br, region)
                if br.is_empty:
                    continue
                if used is not None:
                    used.add(bi)
                # A later brush overrides an earlier one where they overlap.
                painted = [(mat, _diff(g, br)) for mat, g in painted] + [(b.material, br)]
            rest = region
            for mat, g in painted:
                rest = _diff(rest, g)
            for mat, g in [(m.material, rest)] + painted:
                if not g.is_empty:
                    by_mat.setdefault(mat, []).append(g)
        # one piece of a material is already on the grid: no union for it
        regions.append([(mat, gs[0] if len(gs) == 1 else _union(gs)) for mat, gs in sorted(by_mat.items())])
        exact.append(_exact_faces(placed, sections, polys, k, options) if want_faces else {})
    return n, regions, exact


def _exact_faces(placed, sections, polys, k, options):
    """{material: [exact faces]} of layer k: each B-rep part's section minus
    the later parts' sections (planar booleans, only where they overlap)."""
    from .occ import section
    out = {}
    for i, m in enumerate(placed):
        faces = sections[i][k][1]
        if not faces:
            continue
        tools = []
        for j in range(i + 1, len(placed)):
            if shapely.intersection(polys[i], polys[j], grid_size=GRID).area > options.eps_area:
                later = sections[j][k][1]
                tools += later if later else [section.polygon_face(p) for p in polys[j].geoms]
        faces = section.cut_faces(faces, tools) if tools else list(faces)
        out.setdefault(m.material, []).append(faces)
    # Parts of one material merge where they touch; one part's faces are
    # already disjoint.
    return {mat: (section.fuse_faces([f for fs in groups for f in fs]) if len(groups) > 1 else groups[0])
            for mat, groups in out.items()}


def _attach_breps(layers, exact, fills, options, changed=None):
    """Element.brep: the exact face whose polygon is the element's (else a
    face with the element polygon's straight edges, extra['brep_exact'] =
    False: brushed and dissolvable regions, and elements that rule 1's
    regularisation changed, whose exact face no longer matches);
    Layer.cavity_brep: the
    compound of the layer's element faces."""
    from .occ import section, shapes
    for layer in layers:
        faces_by_mat = exact[layer.index]
        if not faces_by_mat:
            continue
        # where regularisation changed an element, its exact section is not
        # its polygon any more: that element takes the polygon's face
        touched = (changed or {}).get(layer.index)
        if touched is not None and not touched.is_empty:
            touched = touched.buffer(1e-3)
        else:
            touched = None
        for mat, faces in faces_by_mat.items():
            cands = [e for e in layer.elements if e.material == mat]
            for f in faces:
                fp = section.face_polygon(f, options.chordal_tolerance)
                if fp.is_empty:
                    continue
                for e in cands:
                    if touched is not None and e.polygon.intersects(touched):
                        continue
                    if e.brep is None and _same(e.polygon, fp, options):
                        e.brep = shapes.to_brep_text(f)
                        break
        all_faces = []
        for e in layer.elements:
            if e.brep is None:
                e.brep = shapes.to_brep_text(section.polygon_face(e.polygon))
                e.extra["brep_exact"] = False
            all_faces.append(shapes.from_brep_text(e.brep))
        # The cavity as the compound of its elements' faces: they tile it and
        # share their edges (fusing them would cost a boolean per layer).
        layer.cavity_brep = shapes.to_brep_text(shapes.compound(all_faces))


def _same(p, q, options):
    tol = max(4 * options.chordal_tolerance * p.length, 10 * options.eps_area)
    return abs(p.area - q.area) <= tol and p.symmetric_difference(q).area <= tol


def _dissolvable(objects, options):
    """D_k = island(S_k) ∩ ⋃_{j>k} O_j, grown to the whole island piece where
    the rest of the piece would be thinner than min_feature; and the lips:
    trapped bands narrower than min_feature, which are taken out of the
    object above instead (-> fills, [(k, lip)])."""
    n = len(objects)
    fills = [MultiPolygon()] * n
    lips = []
    holed = [k for k in range(n) if any(len(p.interiors) for p in objects[k].geoms)]
    if not holed:
        return fills, lips
    # Union of the object above each holed layer, accumulated from the top.
    above = {}
    acc = MultiPolygon()
    for k in range(n - 1, holed[0] - 1, -1):
        above[k] = acc
        acc = _union([acc, objects[k]])
    for k in holed:
        o = objects[k]
        if above[k].is_empty:
            continue
        holes = [Polygon(r) for p in o.geoms for r in p.interiors]
        islands = _diff(_union(holes), o)
        d = []
        for piece in islands.geoms:
            trapped = _inter(MultiPolygon([piece]), above[k])
            if trapped.area <= options.eps_area:
                continue
            if options.min_feature > 0:
                # under a lip narrower than min_feature the piece is not
                # trapped: the lip goes (rule 1), the piece stays sheet
                kept = _inter(_clean(castability.opening(trapped, options.min_feature)), trapped)
                thin = [p for p in _diff(trapped, kept).geoms if p.area > options.eps_area]
                if thin:
                    lips.append((k, _union(thin)))
                # the rest of the piece is what no object lies over (the lips
                # become object, not fill)
                rest = _diff(MultiPolygon([piece]), trapped)
                trapped = kept
                if trapped.area <= options.eps_area:
                    continue
            else:
                rest = _diff(MultiPolygon([piece]), trapped)
            # a rest too thin to cut, or too narrow to take a pin (it would float
            # in the fill's melt), goes with the fill: melted out, it leaves the same void
            thin = [r for r in rest.geoms if _thin(r, options.min_feature)
                    or r.buffer(-PIN_WIDTH / 2).is_empty]
            d.append(_union([trapped] + thin))
        fills[k] = _union(d)
    return fills, lips


def _part_warnings(placed, sections, objects, n, t, options):
    out = []
    for i, m in enumerate(placed):
        # A part made of several solids (bodies) is expected in that many pieces.
        if m.kind == "brep":
            from .occ import shapes
            pieces = len(shapes.solid_list(m.shape))
        else:
            pieces = int(m.mesh.bodies().max()) + 1 if len(m.mesh.triangles) else 1
        split = [k for k in range(n) if len(sections[i][k][0].geoms) > max(pieces, 1)]
        if split:
            out.append(f"part '{m.name}' is cut into several pieces in layers {_ranges(split)}; "
                       f"check they are meant to be separate there, or use thinner sheets "
                       f"(e.g. {t / 2:g} mm)")
    if len(placed) > 1:
        boxes = []
        for i in range(len(placed)):
            geoms = [sections[i][k][0] for k in range(n) if not sections[i][k][0].is_empty]
            boxes.append(_union(geoms) if geoms else MultiPolygon())
        for i, m in enumerate(placed):
            if boxes[i].is_empty:
                out.append(f"part '{m.name}' has no section in any layer (it is thinner than a sheet)")
                continue
            others = _union([boxes[j] for j in range(len(placed)) if j != i])
            if boxes[i].distance(others) > options.eps_len:
                out.append(f"part '{m.name}' does not touch the other parts: it becomes a separate object")
    return out


def _ranges(ks):
    ks = sorted(ks)
    out = []
    start = prev = ks[0]
    for k in ks[1:] + [None]:
        if k is not None and k == prev + 1:
            prev = k
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if k is not None:
            start = prev = k
    return ", ".join(out)


ON_SURFACE = 1.0   # mm: how far a component's point may lie from the surface


def _check_on_surface(spec, placed):
    """A component sits in the surface: half in the cast, half in its
    fixture. A point off the surface would leave it floating in air or
    buried, so refuse it with the distance."""
    from .brushes import _point_triangle_distance
    from .occ.shapes import point_distance
    p = np.asarray(spec.point, dtype=float)
    best = float("inf")
    for m in placed:
        if m.kind == "mesh":
            T = m.mesh.vertices[m.mesh.triangles]
            if len(T):
                best = min(best, float(_point_triangle_distance(p, T).min()))
        elif m.shape is not None:
            best = min(best, point_distance(m.shape, p))
    if best > ON_SURFACE:
        raise ParameterError(f"component '{spec.id}' is {best:.1f} mm off the surface of the model",
                             "place it on the surface (pick the point on a face, in the model's frame "
                             "after --scale / Scale)")


STACK_HEIGHT_WARNING = 0.10   # the cast more than 10 % taller or shorter than the model is worth a word


def _stack_height_warning(n, t, height):
    """The cast is n whole sheets tall: say so when that is far from the
    model's height, with the thickness that would fit it."""
    cast = n * t
    off = (cast - height) / height
    if abs(off) <= STACK_HEIGHT_WARNING:
        return []
    k = max(1, int(round(height / t)))
    better = height / k
    sheets = f"{n} sheet{'s' if n > 1 else ''}"
    return [f"the cast will be {cast:.3g} mm tall ({sheets} of {t:g} mm), {abs(off):.0%} "
            f"{'taller' if off > 0 else 'shorter'} than the model ({height:.4g} mm); "
            f"{k} sheet{'s' if k > 1 else ''} of {better:.3g} mm would match it, or scale the model to "
            f"{cast:.4g} mm"]


SNAP_STEP = 0.05  # mm


def _inside_model(placed, q):
    """q inside (or on) one of the parts: the outer surface of the whole
    object is where this turns false, not the faces between two parts."""
    from .occ.shapes import point_inside
    for m in placed:
        if m.kind == "mesh":
            T = m.mesh.vertices[m.mesh.triangles]
            if len(T) and _ray_parity(q, T):
                return True
        elif m.shape is not None and point_inside(m.shape, q):
            return True
    return False


def _ray_parity(q, T):
    """Point in a closed mesh: odd number of triangle crossings of the ray +z
    (the ray is nudged off the mesh's edges and vertices)."""
    q = np.asarray(q, dtype=float) + np.array([3.7e-5, 6.1e-5, 0.0])
    a, b, c = T[:, 0, :2] - q[:2], T[:, 1, :2] - q[:2], T[:, 2, :2] - q[:2]
    d1 = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    d2 = b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]
    d3 = c[:, 0] * a[:, 1] - c[:, 1] * a[:, 0]
    hit = ((d1 > 0) & (d2 > 0) & (d3 > 0)) | ((d1 < 0) & (d2 < 0) & (d3 < 0))
    if not hit.any():
        return False
    tot = d1 + d2 + d3
    w = np.where(np.abs(tot) > 1e-15, tot, 1.0)
    z = (d2 * T[:, 0, 2] + d3 * T[:, 1, 2] + d1 * T[:, 2, 2]) / w
    return int(np.count_nonzero(hit & (z > q[2]))) % 2 == 1


def _snap_to_surface(spec, placed):
    """Move the component's point along its axis onto the object's outer
    surface (where the axis leaves the object) when that is within
    ON_SURFACE; refuse a point farther in or out, naming the distance. A
    point on a face between two parts is inside the object, not on it."""
    p = np.asarray(spec.point, dtype=float)
    nv = np.asarray(spec.normal, dtype=float)
    inside = _inside_model(placed, p)
    reach = 20.0
    steps = int(reach / SNAP_STEP)
    found = None
    for i in range(1, steps + 1):
        s = i * SNAP_STEP * (1.0 if inside else -1.0)
        if _inside_model(placed, p + s * nv) != inside:
            found = s - (0.5 * SNAP_STEP if inside else -0.5 * SNAP_STEP)
            break
    if found is None and _inside_model(placed, p + 0.5 * ON_SURFACE * nv) \
            and not _inside_model(placed, p - 0.5 * ON_SURFACE * nv):
        flip = ",".join(f"{-x + 0.0:.3g}" for x in spec.normal)   # + 0.0: no "-0"
        raise ParameterError(f"component '{spec.id}': its axis points into the model, so its fixture would stand "
                             f"inside the cast", f"give the outward normal of the surface there, e.g. {flip}")
    if found is None or abs(found) > ON_SURFACE:
        where = "inside" if inside else "outside"
        dist = f"{abs(found):.1f} mm" if found is not None else f"more than {reach:g} mm"
        raise ParameterError(f"component '{spec.id}' lies {dist} {where} the model along its axis "
                             f"(the surface is {'farther out' if inside else 'farther in'})",
                             "put its point on the outer surface of the model (not on a face between two "
                             "parts), with its axis along the outward normal")
    q = p + found * nv
    return replace(spec, point=tuple(float(x) for x in q))


def _component(c, R, translation, t, n):
    """ComponentSpec in the mold frame and its plan entry; the layers are
    set from the fixture once the instance exists."""
    from .validate import vector
    dims = component_library.dimensions(c.kind, c.dims)
    vector(c.point if any(c.point) else (1.0, 0.0, 0.0), f"component '{c.id}': its point",
           fix="give the point on the model's surface in mm")   # finite; the origin is a point too
    vector(c.normal, f"component '{c.id}': its normal", fix="give its outward axis, e.g. 0,0,1")
    p = R @ np.asarray(c.point, dtype=float) + translation
    nv = R @ np.asarray(c.normal, dtype=float)
    if np.linalg.norm(nv) < 1e-12:
        raise ParameterError(f"component '{c.id}' has a zero normal", "give its outward axis, e.g. 0,0,1")
    nv = nv / np.linalg.norm(nv)
    first = last = int(min(max(math.floor(p[2] / t), 0), n - 1))
    spec = replace(c, point=tuple(p.tolist()), normal=tuple(nv.tolist()),
                   dims={k: v for k, v in dims.items()})
    comp = Component(c.id, c.kind, (first, last),
                     extra={"point": [round(x, 6) for x in p.tolist()],
                            "normal": [round(x, 6) for x in nv.tolist()]})
    return spec, comp
