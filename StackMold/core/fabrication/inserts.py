"""High-fidelity inserts: printed shells that give chosen faces of the
model their true surface instead of the stair steps of the sheets.

For a list of model faces (mold frame, outward normals): the faces are
thickened along their normals (the insert's skin) and further by an
extension so that the shell reaches into every sheet the surface passes;
the sheets are then subtracted, which leaves the shell with a stair-step
back that seats on the sheets. The result is printed (STL).
"""

from ..errors import StackMoldError
from .. import occ
from . import labels as L
from .parts import MoldPart, KIND_COLORS

S = occ.lazy("solids")

THICKNESS = 5.0     # mm of printed skin along the normals
EXTEND = 10.0       # mm further, so the shell meets every sheet it crosses


MIN_VOLUME = 1.0    # mm³: smaller pieces of stair step are not worth printing
FLANGE = 2.0        # mm of lip around an insert at the top of the stack
FLANGE_T = 1.5      # mm thick, resting on the top sheet
MIN_PRINT = 1.0     # mm: narrower pieces are not printed


LIFT = 0.05         # mm the copied surface sits above the true one under a lip


def _fused_groups(pieces):
    """Pieces fused where their boxes touch (the prisms of two layers meet
    on a face); apart ones stay as they are."""
    from ..model import linked_groups
    boxes = [S.bbox(p) for p in pieces]

    def touching():
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                a, b = boxes[i], boxes[j]
                if all(min(a[k + 3], b[k + 3]) - max(a[k], b[k]) > -1e-6 for k in range(3)):
                    yield i, j
    out = []
    for ids in linked_groups(len(pieces), touching()):
        members = [pieces[i] for i in ids]
        out.extend(S.solids_of(S.unify(S.fuse(members))) if len(members) > 1 else members)
    return out


def _near(shape, others):
    """The shapes of `others` whose boxes overlap the shape's (a boolean
    with the rest changes nothing and costs the most)."""
    b = S.bbox(shape)
    out = []
    for o in others or []:
        c = S.bbox(o)
        if c is not None and all(min(b[i + 3], c[i + 3]) - max(b[i], c[i]) > 1e-6 for i in range(3)):
            out.append(o)
    return out


def _largest_solid(shape):
    sols = [q for q in S.solids_of(shape) if S.volume(q) > 1e-6]
    return max(sols, key=S.volume) if sols else shape


def _section_polys(shape, z):
    from ..occ.section import section
    try:
        return list(section(shape, z).polygons)
    except Exception:
        return []


def footprints_of(shape, instance):
    """layer -> xy footprint of the solid within the layer's slab (union of
    its sections near the slab's bottom, middle and top)."""
    from shapely.ops import unary_union
    b = S.bbox(shape)
    out = {}
    for layer in instance.layers:
        if min(b[5], layer.z1) - max(b[2], layer.z0) <= 1e-3:
            continue
        lo, hi = max(b[2], layer.z0), min(b[5], layer.z1)
        zs = [lo + 0.02, 0.5 * (lo + hi), hi - 0.02] if hi - lo > 0.05 else [0.5 * (lo + hi)]
        polys = [p for z in zs for p in _section_polys(shape, z)]
        g = unary_union(polys).buffer(0) if polys else None
        if g is not None and g.area > instance.eps_area:
            out[layer.index] = g
    return out


def make_insert_solids(faces, instance, object_solids, thickness=THICKNESS, extend=EXTEND,
                       min_inlet=4.0, clearance=0.2, notes=None):
    """[(solid, footprints, above footprint or None)]: printed inserts for
    OCP `faces`. Each is a closed solid in the stair steps between the true
    surface and the sheets, outside the object (`object_solids`) but on the
    faces it copies; a piece that reaches the top of the stack gets a lip
    resting on the top sheet, and one that would close its compartment's
    top gets a pour hole of `min_inlet` (+ clearance). Pieces too small,
    or with nothing to rest on, are left out and said in `notes`."""
    from shapely.geometry import Point
    from shapely.ops import unary_union
    notes = notes if notes is not None else []
    body = _thickened(faces, thickness + extend)
    region = cavity_region(instance)
    pieces = []
    # solid by solid: a boolean of a whole compound against the object
    # silently keeps what lies inside it
    for sol in S.solids_of(S.common(body, region)):
        near = _near(sol, object_solids)
        rest = S.cut(sol, near) if near else sol
        pieces += [q for q in S.solids_of(rest) if S.volume(q) > 1e-6]
    if not pieces:
        raise StackMoldError("the insert is empty: the chosen faces lie where no sheet steps are",
                             "choose sloped or curved faces inside the mold")
    merged = S.compound(_fused_groups(pieces))
    n = len(instance.layers)
    top = instance.layers[-1].z1
    out, small, loose, trapped = [], 0.0, 0.0, 0.0
    for sol in S.solids_of(merged):
        v = S.volume(sol)
        if v < MIN_VOLUME:
            small += v
            continue
        fps = footprints_of(sol, instance)
        if not fps:
            small += v
            continue
        if all(fp.buffer(-0.5 * MIN_PRINT).is_empty for fp in fps.values()):
            small += v        # thinner than a printer makes
            continue
        if any(instance.cavity(j).intersection(fp).area > instance.eps_area
               for k, fp in fps.items() for j in range(k + 1, n)):
            trapped += v      # the object stands over it: it could not be lifted off
            continue
        kt = max(fps)
        above = None
        if kt == n - 1 and S.bbox(sol)[5] > top - 1e-3:
            above = fps[kt].buffer(FLANGE, join_style=2)
            lip = [q for f in S.geometry_faces(above) for q in S.solids_of(S.prism(f, top, FLANGE_T))]
            sol = S.unify(S.fuse([sol] + lip))
            if object_solids:
                # the object touching the top sheet's face would meet the lip in a
                # single point (not a printable solid): lift the copied surface
                # by LIFT so that it cuts the lip in a small dimple instead
                near = _near(sol, [S.translate(o, 0.0, 0.0, LIFT) for o in object_solids])
                sol = _largest_solid(S.cut(sol, near)) if near else sol
        supported = above is not None or any(
            k == 0 or fp.intersection(instance.sheet(k - 1)).area > instance.eps_area for k, fp in fps.items())
        if not supported:
            loose += v
            continue
        # a pour hole where the insert closes the top of its compartment
        upper = instance.layers[kt + 1].elements if kt + 1 < n else []
        # only where the compartment ends (nothing of its material goes on up)
        tops = [e.polygon for e in instance.layers[kt].elements
                if e.polygon.intersection(fps[kt]).area > instance.eps_area and not any(
                    u.material == e.material and u.polygon.intersection(e.polygon).area > instance.eps_area
                    for u in upper)]
        cover = unary_union([fps[kt]] + ([above] if above is not None else []))
        r = 0.5 * min_inlet
        for ep in tops:
            if not ep.difference(cover).buffer(-r).is_empty:
                continue
            from shapely.ops import polylabel
            c = polylabel(ep.buffer(-r) if not ep.buffer(-r).is_empty else ep, tolerance=0.05)
            rh = r + clearance
            b = S.bbox(sol)
            hole = S.cylinder_solid((c.x, c.y, b[2] - 1.0), (0.0, 0.0, 1.0), rh, b[5] - b[2] + 2.0)
            sol = S.cut(sol, [hole])
            disc = Point(c.x, c.y).buffer(rh, 64)
            fps = {k: fp.difference(disc) for k, fp in fps.items()}
            if above is not None:
                above = above.difference(disc)
            notes.append(f"pour hole of {2 * rh:.1f} mm through the insert at x={c.x:.1f}, y={c.y:.1f}: "
                         f"trim the sprue stub after demolding")
        sols = [q for q in S.solids_of(sol) if S.volume(q) > 1e-3]
        sol = sols[0] if len(sols) == 1 else S.unify(S.fuse(sols))
        fps = {k: fp for k, fp in fps.items() if fp.area > instance.eps_area}
        out.append((sol, fps, above))
    if small > 1e-3:
        notes.append(f"{small:.1f} mm³ of stair steps thinner than a printable insert are left as steps")
    if trapped > 1e-3:
        notes.append(f"{trapped:.1f} mm³ of insert lie under the object and could not be lifted off: left out")
    if loose > 1e-3:
        notes.append(f"{loose:.1f} mm³ of insert with nothing to rest on (inside the stack) are left out")
    if not out:
        raise StackMoldError("the insert has no piece that can be placed: every piece is too small or "
                             "has nothing to rest on", "choose faces at the top of the model")
    return out


def _thickened(faces, depth):
    """The chosen faces thickened by `depth` into one solid, or the user's
    error naming the fix."""
    if not faces:
        raise StackMoldError("no faces chosen for the insert", "select the model faces it should copy")
    shells = []
    for f in faces:
        try:
            shells.append(S.thicken_face(f, depth))
        except RuntimeError:
            raise StackMoldError("a chosen face cannot be thickened into an insert",
                                 "pick smoother faces, or split the selection") from None
    return S.fuse(shells)


def make_insert(faces, sheets, thickness=THICKNESS, extend=EXTEND, region=None):
    """Solid of the insert for OCP `faces`, minus the sheet solids
    `sheets`; kept inside `region` (a solid, e.g. cavity_region) if given."""
    body = _thickened(faces, thickness + extend)
    if region is not None:
        body = S.common(body, region)
    if sheets:
        body = S.cut(body, list(sheets))
    solids = [s for s in S.solids_of(body) if S.volume(s) > 1e-6]
    if not solids:
        raise StackMoldError("the insert is empty: the chosen faces lie where no sheet steps are",
                             "choose sloped or curved faces inside the mold")
    return solids[0] if len(solids) == 1 else S.compound(solids)


def cavity_region(instance):
    """The cavities of all layers as prisms: where an insert may be (not
    in the bracket slots or vents the shell would otherwise reach)."""
    solids = []
    for k, layer in enumerate(instance.layers):
        for f in S.geometry_faces(instance.cavity(k)):
            solids.extend(S.solids_of(S.prism(f, layer.z0, layer.z1 - layer.z0)))
    return S.compound(solids)


def make_insert_parts(mold, instance, face_groups, thickness=THICKNESS, extend=EXTEND, object_solids=None,
                      min_inlet=4.0, clearance=0.2, notes=None):
    """Insert parts per face group, numbered after the mold's existing
    inserts (I01, I02...), with their occupants (`part.extra["occupant"]`).
    The mold is not changed."""
    from ..model import Occupant
    from ..planfile import wkt
    start = len(mold.by_kind("insert")) if mold is not None else 0
    new = []
    for faces in face_groups:
        for shape, fps, above in make_insert_solids(list(faces), instance, object_solids or [], thickness, extend,
                                                    min_inlet, clearance, notes):
            n = start + len(new)
            pid = L.insert_id(n)
            occ = Occupant(pid, "insert", fps, None, {"volume_mm3": round(S.volume(shape), 3)})
            if above is not None:
                occ.extra["above"] = wkt(above)
            new.append(MoldPart(pid, "insert", L.insert_label(n), None, None, KIND_COLORS["insert"],
                                shape, None, {"faces": len(faces), "thickness": thickness, "extend": extend,
                                              "volume_mm3": S.volume(shape), "occupant": occ}))
    return new


def add_inserts(mold, instance, face_groups, thickness=THICKNESS, extend=EXTEND):
    """make_insert_parts, added to the mold; returns the new parts."""
    new = make_insert_parts(mold, instance, face_groups, thickness, extend)
    mold.parts.extend(new)
    return new


def insert_occupants(layered, high_fidelity, options=None):
    """Make the printed inserts of `high_fidelity` [(part index, faces)]
    before planning, so the plan places them: their occupants join the
    instance, the parts are kept for make_parts. Returns the notes."""
    notes = []
    cache = getattr(layered, "insert_parts", None)
    if cache is None:
        cache = {}
        layered.insert_parts = cache
    made = 0
    for part_index, faces in high_fidelity:
        key = (part_index, tuple(faces))
        try:
            parts = _parts_for_faces(None, layered, part_index, faces, options, notes, start=made)
        except StackMoldError as exc:
            notes.append(f"no printed insert for part {part_index}: {exc}")
            continue
        made += len(parts)
        cache[key] = parts
        layered.instance.occupants.extend(p.extra["occupant"] for p in parts)
    return notes


def _face_index(f, n, name):
    if isinstance(f, str) and f.startswith("Face") and f[4:].isdigit():
        i = int(f[4:]) - 1          # FreeCAD's sub-element names count from 1
    elif isinstance(f, int) and not isinstance(f, bool):
        i = f
    else:
        raise StackMoldError(f"face {f!r} of part {name} is neither an index nor 'FaceN'",
                             "mark the faces again")
    if not 0 <= i < n:
        raise StackMoldError(f"part {name} has no face {f!r} (it has {n})",
                             "the model changed: mark its high-fidelity faces again")
    return i


def inserts_for_faces(mold, layered, part_index, faces, options=None):
    """The insert for faces of input part `part_index` (face indices from 0
    in the part's face order, or 'FaceN' names), in the mold frame.
    Returns the new parts; the caller adds them to the mold. Inserts made
    before planning (insert_occupants) are handed back as made."""
    cached = (getattr(layered, "insert_parts", None) or {}).get((part_index, tuple(faces)))
    if cached is not None:
        return cached
    return _parts_for_faces(mold, layered, part_index, faces, options)


def _parts_for_faces(mold, layered, part_index, faces, options=None, notes=None, start=None):
    try:
        model = layered.models[part_index]
    except (IndexError, TypeError):
        raise StackMoldError(f"there is no input part {part_index} for the insert",
                             "mark the high-fidelity faces on one of the mold's parts") from None
    name = getattr(model, "name", "") or f"#{part_index}"
    if getattr(model, "kind", "brep") != "brep" or getattr(model, "shape", None) is None:
        raise StackMoldError(f"part {name} is a mesh: inserts copy exact faces",
                             "load the part as STEP or BREP to make high-fidelity inserts")
    from ..occ.shapes import face_list
    from ..castability import THRESHOLDS
    all_faces = face_list(model.shape)   # FreeCAD's Face1, Face2, ... order, as the user picked them
    chosen = [all_faces[_face_index(f, len(all_faces), name)] for f in faces]
    objects = [m.shape for m in layered.models if getattr(m, "shape", None) is not None]
    min_inlet = getattr(options, "min_inlet", THRESHOLDS["min_inlet"])
    clearance = getattr(options, "print_clearance", THRESHOLDS["print_clearance"])

    class _Start:
        def by_kind(self, kind):
            return [None] * (start or 0)
    return make_insert_parts(mold if start is None else _Start(), layered.instance, [chosen],
                             object_solids=objects, min_inlet=min_inlet, clearance=clearance, notes=notes)
