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


def make_insert(faces, sheets, thickness=THICKNESS, extend=EXTEND, region=None):
    """Solid of the insert for OCP `faces`, minus the sheet solids
    `sheets`; kept inside `region` (a solid, e.g. cavity_region) if given."""
    if not faces:
        raise StackMoldError("no faces chosen for the insert", "select the model faces it should copy")
    shells = []
    for f in faces:
        try:
            shells.append(S.thicken_face(f, thickness + extend))
        except RuntimeError:
            raise StackMoldError("a chosen face cannot be thickened into an insert",
                                 "pick smoother faces, or split the selection") from None
    body = S.fuse(shells)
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


def make_insert_parts(mold, instance, face_groups, thickness=THICKNESS, extend=EXTEND):
    """One insert part per face group, numbered after the mold's existing
    inserts (I01, I02...). The mold is not changed."""
    # the cavities are exactly where no sheet is: keeping the shell inside
    # them is subtracting the sheets (and keeps it out of slots and vents)
    region = cavity_region(instance)
    start = len(mold.by_kind("insert"))
    new = []
    for i, faces in enumerate(face_groups):
        shape = make_insert(list(faces), None, thickness, extend, region)
        n = start + i
        new.append(MoldPart(L.insert_id(n), "insert", L.insert_label(n), None, None, KIND_COLORS["insert"],
                            shape, None, {"faces": len(faces), "thickness": thickness, "extend": extend,
                                          "volume_mm3": S.volume(shape)}))
    return new


def add_inserts(mold, instance, face_groups, thickness=THICKNESS, extend=EXTEND):
    """make_insert_parts, added to the mold; returns the new parts."""
    new = make_insert_parts(mold, instance, face_groups, thickness, extend)
    mold.parts.extend(new)
    return new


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
    Returns the new parts; the caller adds them to the mold."""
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
    all_faces = face_list(model.shape)   # FreeCAD's Face1, Face2, ... order, as the user picked them
    chosen = [all_faces[_face_index(f, len(all_faces), name)] for f in faces]
    return make_insert_parts(mold, layered.instance, [chosen])
