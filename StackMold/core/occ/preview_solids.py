"""Solids of the cast preview: layer prisms of element profiles, fused into
one stair-stepped solid per material."""

from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse
from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
from OCP.TopTools import TopTools_ListOfShape

from . import solids as _s

# Layer prisms of one material share their top/bottom faces exactly, but
# exact B-rep sections of neighbouring layers can differ by rounding.
FUZZY = 1e-5


def profile_faces(polygon=None, brep=None):
    """Planar faces in z=0: the exact BREP section when given, else the polygon."""
    if brep:
        faces = _s.faces_from_brep(brep)
        if faces:
            return faces
    return _s.geometry_faces(polygon) if polygon is not None else []


def layer_prism(faces, z0, z1):
    return _s.prism(list(faces), z0, z1 - z0) if faces else None


FUSE_MAX_FACES = 600   # above this a general fuse costs seconds: show the layer solids as they are


def _face_count(shape):
    from OCP.TopAbs import TopAbs_FACE
    from .shapes import explore
    return sum(1 for _ in explore(shape, TopAbs_FACE))


def fuse_all(shapes):
    """One shape of all the prisms (one general fuse, then merged side faces
    so a straight wall over several layers is one face). Past FUSE_MAX_FACES
    faces (polygonal sections of meshes and brushes) the prisms stay a
    compound of stacked layer solids: the same cast object on screen, without
    a fuse that would make every recompute seconds longer."""
    shapes = [s for s in shapes if s is not None]
    if not shapes:
        return None
    if len(shapes) > 1 and sum(_face_count(s) for s in shapes) > FUSE_MAX_FACES:
        return _s.compound(shapes)
    if len(shapes) > 1:
        op = BRepAlgoAPI_Fuse()
        args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
        args.Append(shapes[0])
        for s in shapes[1:]:
            tools.Append(s)
        op.SetArguments(args)
        op.SetTools(tools)
        op.SetFuzzyValue(FUZZY)
        op.SetRunParallel(False)
        op.Build()
        if not op.IsDone():
            raise RuntimeError("OCCT fuse of the preview failed")
        shape = op.Shape()
    else:
        shape = shapes[0]
    u = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
    u.Build()
    return u.Shape()


def translated(shape, dx, dy=0.0, dz=0.0):
    return _s.translate(shape, dx, dy, dz)


def is_valid(shape):
    return _s.is_valid(shape)


def volume(shape):
    return _s.volume(shape)


def solid_count(shape):
    return len(_s.solids_of(shape))


def to_brep(shape):
    return _s.brep_text(shape)


def tessellate(shape, tolerance=0.05):
    from .shapes import tessellate as _t
    return _t(shape, tolerance)


def inside(shape, points, tolerance=1e-4):
    """Boolean mask: which points lie strictly inside the solid `shape`
    (on its surface counts as outside)."""
    import numpy as np
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.TopAbs import TopAbs_IN
    from OCP.gp import gp_Pnt
    out = np.zeros(len(points), bool)
    if len(points) == 0:
        return out
    cls = BRepClass3d_SolidClassifier(shape)
    for i, (x, y, z) in enumerate(points):
        cls.Perform(gp_Pnt(float(x), float(y), float(z)), tolerance)
        out[i] = cls.State() == TopAbs_IN
    return out
