"""Exact B-rep shapes through OCP: reading STEP/BREP/IGES, BREP text, rigid
transforms, face lists, bounds and tessellation."""

import io
import os

import numpy as np

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.Bnd import Bnd_Box
from OCP.GProp import GProp_GProps
from OCP.BRepGProp import BRepGProp
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.STEPControl import STEPControl_Reader
from OCP.IGESControl import IGESControl_Reader
from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID, TopAbs_REVERSED, TopAbs_SHELL
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Shape, TopoDS_Compound
from OCP.TopTools import TopTools_IndexedMapOfShape
from OCP.gp import gp_Trsf, gp_Vec, gp_Pnt

from ..errors import InputError

BREP_SUFFIXES = (".step", ".stp", ".brep", ".brp", ".iges", ".igs")


def is_shape(obj):
    return isinstance(obj, TopoDS_Shape)


def read_shape(path):
    """A TopoDS_Shape from a STEP (in mm), BREP or IGES file."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    from ..inputfiles import check_regular
    if check_regular(path, "model") == 0:
        raise InputError(f"{path} is empty", "export the model again from your modeller")
    if ext in (".step", ".stp"):
        Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
        reader = STEPControl_Reader()
        if reader.ReadFile(path) != IFSelect_RetDone:
            raise InputError(f"{path} is not a readable STEP file", "export it again (AP203/AP214/AP242)")
        # OCCT's transfer can crash on entities that failed to load: refuse
        # the file on its own load check first.
        fails = _step_load_fails(reader)
        if fails:
            raise InputError(f"{path} is a damaged STEP file ({fails} entities with syntax errors or "
                             f"missing references)", "export it again from your modeller")
        reader.TransferRoots()
        shape = reader.OneShape()
    elif ext in (".iges", ".igs"):
        reader = IGESControl_Reader()
        if reader.ReadFile(path) != IFSelect_RetDone:
            raise InputError(f"{path} is not a readable IGES file", "export it again, preferably as STEP")
        reader.TransferRoots()
        shape = reader.OneShape()
    elif ext in (".brep", ".brp"):
        shape = TopoDS_Shape()
        try:
            BRepTools.Read_s(shape, path, BRep_Builder())
        except Exception:
            pass
        if shape.IsNull():
            raise InputError(f"{path} is not a readable BREP file", "export it again from FreeCAD or OCCT")
    else:
        raise InputError(f"{path}: unknown B-rep format '{ext}'", "give STEP, BREP or IGES")
    if shape is None or shape.IsNull() or not face_list(shape):
        raise InputError(f"{path} holds no faces", "export the solid, not only sketches or points")
    return shape


def _step_load_fails(reader):
    checks = reader.WS().ModelCheckList(True)
    fails = 0
    checks.Start()
    while checks.More():
        fails += checks.Value().NbFails()
        checks.Next()
    return fails


def from_brep_text(text):
    shape = TopoDS_Shape()
    try:
        # The stream overload returns nothing; success shows in the shape.
        BRepTools.Read_s(shape, io.BytesIO(text.encode("ascii") if isinstance(text, str) else text),
                         BRep_Builder())
    except Exception:   # OCP raises Standard_Failure subclasses for garbage text
        pass
    if shape.IsNull():
        raise InputError("the BREP text is not a readable shape", "write it with BRepTools or Part.Shape.exportBrepToString")
    return shape


def to_brep_text(shape):
    buf = io.BytesIO()
    BRepTools.Write_s(shape, buf)
    return buf.getvalue().decode("ascii")


def transformed(shape, rotation=None, translation=(0.0, 0.0, 0.0)):
    """A copy of `shape` moved rigidly: x' = R x + t."""
    trsf = gp_Trsf()
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    t = np.asarray(translation, dtype=float)
    trsf.SetValues(R[0, 0], R[0, 1], R[0, 2], t[0],
                   R[1, 0], R[1, 1], R[1, 2], t[1],
                   R[2, 0], R[2, 1], R[2, 2], t[2])
    return BRepBuilderAPI_Transform(shape, trsf, True).Shape()


def scaled(shape, factor):
    """A copy of `shape` scaled about the origin (a similarity: exact
    geometry stays exact)."""
    if factor == 1.0:
        return shape
    trsf = gp_Trsf()
    trsf.SetScale(gp_Pnt(0.0, 0.0, 0.0), float(factor))
    return BRepBuilderAPI_Transform(shape, trsf, True).Shape()


def translated(shape, dx=0.0, dy=0.0, dz=0.0):
    trsf = gp_Trsf()
    trsf.SetTranslation(gp_Vec(dx, dy, dz))
    return BRepBuilderAPI_Transform(shape, trsf, True).Shape()


def face_list(shape):
    """Faces in TopExp::MapShapes order (FreeCAD's Face1, Face2, ...)."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return [TopoDS.Face_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def explore(shape, kind):
    """The sub-shapes of `shape` of TopAbs kind `kind`, in explorer order."""
    exp = TopExp_Explorer(shape, kind)
    while exp.More():
        yield exp.Current()
        exp.Next()


def solid_list(shape):
    return [TopoDS.Solid_s(s) for s in explore(shape, TopAbs_SOLID)]


def has_shell(shape):
    return TopExp_Explorer(shape, TopAbs_SHELL).More()


def bounds(shape, tight=True):
    """((xmin, ymin, zmin), (xmax, ymax, zmax)) of the exact geometry."""
    box = Bnd_Box()
    if tight:
        BRepBndLib.AddOptimal_s(shape, box, False, False)
    else:
        BRepBndLib.Add_s(shape, box)
    x0, y0, z0, x1, y1, z1 = box.Get()
    return np.array([x0, y0, z0]), np.array([x1, y1, z1])


def volume(shape):
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    return props.Mass()


def compound(shapes):
    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for s in shapes:
        b.Add(comp, s)
    return comp


def tessellate(shape, tolerance=0.05, angular=0.3):
    """(vertices Nx3, triangles Mx3, face index per triangle) of `shape`,
    with outward winding; face indices follow `face_list`."""
    BRepMesh_IncrementalMesh(shape, tolerance, False, angular, True)
    Vs, Fs, ids = [], [], []
    n = 0
    for i, face in enumerate(face_list(shape)):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None:
            continue
        trsf = loc.Transformation()
        nodes = np.array([[p.X(), p.Y(), p.Z()] for p in
                          (tri.Node(j).Transformed(trsf) for j in range(1, tri.NbNodes() + 1))])
        tris = np.array([tri.Triangle(j).Get() for j in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
        if face.Orientation() == TopAbs_REVERSED:
            tris = tris[:, ::-1]
        Vs.append(nodes)
        Fs.append(tris + n)
        ids.append(np.full(len(tris), i, dtype=np.int64))
        n += len(nodes)
    if not Vs:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    return np.vstack(Vs), np.vstack(Fs), np.concatenate(ids)


def point_distance(shape, point):
    """Shortest distance from a point to a shape (its faces, edges, vertices)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt
    v = BRepBuilderAPI_MakeVertex(gp_Pnt(*(float(x) for x in point))).Vertex()
    d = BRepExtrema_DistShapeShape(v, shape)
    return d.Value() if d.IsDone() else float("inf")


def point_inside(shape, point, tolerance=1e-6):
    """True if the point is inside the solid or on its boundary."""
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.TopAbs import TopAbs_IN, TopAbs_ON
    from OCP.gp import gp_Pnt
    c = BRepClass3d_SolidClassifier(shape, gp_Pnt(*(float(x) for x in point)), tolerance)
    return c.State() in (TopAbs_IN, TopAbs_ON)
