"""Exact planar sections with OCP, and their polygons for planning.

A section keeps the exact edges (lines, arcs, splines) of the solid cut by
the plane z = const: the cut edges are chained into wires, nested by the
even-odd rule (judged on their discretisation) and made into planar faces in
the z = 0 plane. Polygons for planning discretise every edge so that no point
of the curve is farther than the chordal tolerance from its chord.
"""

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, MultiPolygon, Polygon

from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepBndLib import BRepBndLib
from OCP.Bnd import Bnd_Box
from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse, BRepAlgoAPI_Section
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon
from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
from OCP.GCPnts import GCPnts_TangentialDeflection
from OCP.GeomAbs import GeomAbs_Line
from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED, TopAbs_WIRE
from OCP.TopTools import TopTools_HSequenceOfShape, TopTools_ListOfShape
from OCP.TopoDS import TopoDS
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt

from . import shapes
from .shapes import explore

ANGULAR_DEFLECTION = 0.5   # rad; the chordal tolerance is what usually decides
WIRE_TOLERANCE = 1e-5      # mm: section edges closer than this are chained


def _plane(z):
    return gp_Pln(gp_Pnt(0.0, 0.0, float(z)), gp_Dir(0.0, 0.0, 1.0))


_FACES = []     # recent shapes sliced: [(shape, faces, z-ranges)], newest last


def _faces_at(shape, z):
    """A compound of the faces of `shape` whose z-range holds z. The section
    is built on these alone: the boolean's set-up costs grow with every face
    it is given, and a face that misses the plane adds no edge. The faces
    keep their shared edges, so the cut edges still meet at the same
    vertices. One shape is sliced at many heights in a row, so the face
    ranges of the last few shapes are kept."""
    hit = next((e for e in _FACES if e[0].IsEqual(shape)), None)
    if hit is None:
        faces = shapes.face_list(shape)
        zr = np.empty((len(faces), 2))
        for i, f in enumerate(faces):
            b = Bnd_Box()
            BRepBndLib.Add_s(f, b, False)    # loose box: never misses the face
            _, _, z0, _, _, z1 = b.Get()
            zr[i] = (z0, z1)
        hit = (shape, faces, zr)
        _FACES.append(hit)
        del _FACES[:-4]
    _, faces, zr = hit
    sel = np.flatnonzero((zr[:, 0] <= z + 1e-6) & (zr[:, 1] >= z - 1e-6))
    if len(sel) == len(faces):
        return shape
    return shapes.compound([faces[i] for i in sel]) if len(sel) else None


def section_edges(shape, z):
    """The edges where the plane z cuts `shape`, moved to z = 0."""
    shape = _faces_at(shape, z)
    if shape is None:
        return []
    sec = BRepAlgoAPI_Section(shape, _plane(z), False)
    sec.Approximation(True)       # splines rather than polylines on free-form faces
    sec.ComputePCurveOn1(False)
    # Nor on the plane: a plane's pcurves follow from its 3D curves, and the
    # faces made from these edges are planar (a quarter less time on
    # free-form faces).
    sec.ComputePCurveOn2(False)
    sec.Build()
    if not sec.IsDone():
        return []
    moved = shapes.translated(sec.Shape(), dz=-float(z))
    return [TopoDS.Edge_s(e) for e in explore(moved, TopAbs_EDGE)]


def edge_points(edge, tolerance):
    """Points along an edge (in its own orientation), chordal error <= tolerance."""
    curve = BRepAdaptor_Curve(edge)
    u0, u1 = curve.FirstParameter(), curve.LastParameter()
    if curve.GetType() == GeomAbs_Line:
        pts = [curve.Value(u0), curve.Value(u1)]
    else:
        d = GCPnts_TangentialDeflection(curve, u0, u1, ANGULAR_DEFLECTION, tolerance, 2)
        pts = [d.Value(i) for i in range(1, d.NbPoints() + 1)]
    xy = np.array([[p.X(), p.Y()] for p in pts])
    if edge.Orientation() == TopAbs_REVERSED:
        xy = xy[::-1]
    return xy


def wire_ring(wire, tolerance, face=None, with_gap=False):
    """Ring coordinates of a wire (first point not repeated); with_gap also
    returns the distance between its ends (0 for a closed wire)."""
    exp = BRepTools_WireExplorer(wire, face) if face is not None else BRepTools_WireExplorer(wire)
    chunks = []
    while exp.More():
        xy = edge_points(exp.Current(), tolerance)
        if chunks and len(xy) and np.abs(chunks[-1][-1] - xy[-1]).max() < np.abs(chunks[-1][-1] - xy[0]).max():
            xy = xy[::-1]     # an edge the explorer hands over backwards
        chunks.append(xy)
        exp.Next()
    if not chunks:
        return (np.zeros((0, 2)), np.inf) if with_gap else np.zeros((0, 2))
    pts = np.vstack([c[:-1] for c in chunks] + [chunks[-1][-1:]])
    gap = float(np.linalg.norm(pts[0] - pts[-1]))
    if len(pts) > 1 and gap < 1e-4:
        pts = pts[:-1]
    return (pts, gap) if with_gap else pts


def _wires_from_edges(edges):
    seq = TopTools_HSequenceOfShape()
    for e in edges:
        seq.Append(e)
    out = TopTools_HSequenceOfShape()
    ShapeAnalysis_FreeBounds.ConnectEdgesToWires_s(seq, WIRE_TOLERANCE, False, out)
    return [TopoDS.Wire_s(out.Value(i)) for i in range(1, out.Length() + 1)]


class Section:
    """Exact section of one shape at one height: faces in z = 0 and their
    polygons (one shapely Polygon per face, same order)."""

    def __init__(self, faces, polygons, open_wires=0):
        self.faces = faces
        self.polygons = polygons
        self.open_wires = open_wires

    @property
    def multipolygon(self):
        return MultiPolygon([p for p in self.polygons if not p.is_empty]) if self.polygons else MultiPolygon()

    def brep(self):
        return shapes.to_brep_text(shapes.compound(self.faces)) if self.faces else None


def section(shape, z, tolerance=0.05):
    """Exact faces of `shape` cut by the plane z, built from the cut edges
    with even-odd nesting, in the z = 0 plane."""
    edges = section_edges(shape, z)
    if not edges:
        return Section([], [])
    wires = _wires_from_edges(edges)
    rings, keep, open_wires = [], [], 0
    for w in wires:
        pts, gap = wire_ring(w, tolerance, with_gap=True)
        if len(pts) < 3 or gap > 1e-4:
            open_wires += 1   # only a closed wire bounds material
            continue
        rings.append(pts)
        keep.append(w)
    if not rings:
        return Section([], [], open_wires)
    shells = [Polygon(r) for r in rings]
    areas = np.array([_signed_area(r) for r in rings])
    tree = shapely.STRtree(shells)
    pi, si = tree.query(shapely.points([r[0] for r in rings]), predicate="within")
    ok = pi != si
    pi, si = pi[ok], si[ok]
    depth = np.bincount(pi, minlength=len(rings))
    parent = np.full(len(rings), -1)
    direct = depth[si] == depth[pi] - 1
    parent[pi[direct]] = si[direct]
    faces, polys = [], []
    for s in np.flatnonzero(depth % 2 == 0):
        holes = [h for h in np.flatnonzero((depth % 2 == 1) & (parent == s))]
        outer = keep[s] if areas[s] > 0 else TopoDS.Wire_s(keep[s].Reversed())
        mf = BRepBuilderAPI_MakeFace(_plane(0.0), outer, True)
        for h in holes:
            mf.Add(keep[h] if areas[h] < 0 else TopoDS.Wire_s(keep[h].Reversed()))
        if not mf.IsDone():
            continue
        faces.append(mf.Face())
        ext = rings[s] if areas[s] > 0 else rings[s][::-1]
        poly = Polygon(ext, [rings[h] if areas[h] < 0 else rings[h][::-1] for h in holes])
        if not poly.is_valid:
            poly = _largest(shapely.make_valid(poly))
        polys.append(poly)
    return Section(faces, polys, open_wires)


def _signed_area(r):
    x, y = r[:, 0], r[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _largest(g):
    parts = [p for p in shapely.get_parts(g) if isinstance(p, Polygon)]
    return max(parts, key=lambda p: p.area) if parts else Polygon()


def face_polygon(face, tolerance=0.05):
    """Shapely polygon of a planar face (outer wire, holes), CCW exterior."""
    outer = BRepTools.OuterWire_s(face)
    ext = wire_ring(outer, tolerance, face)
    holes = []
    for w in explore(face, TopAbs_WIRE):
        w = TopoDS.Wire_s(w)
        if w.IsSame(outer):
            continue
        holes.append(wire_ring(w, tolerance, face))
    poly = shapely.orient_polygons(Polygon(ext, holes)) if len(ext) >= 3 else Polygon()
    if not poly.is_valid:
        poly = _largest(shapely.make_valid(poly))
    return poly


def faces_of(shape):
    return [TopoDS.Face_s(f) for f in explore(shape, TopAbs_FACE)]


def _list(shapes_):
    lst = TopTools_ListOfShape()
    for s in shapes_:
        lst.Append(s)
    return lst


def _unify(shape):
    u = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
    u.Build()
    return u.Shape()


def cut_faces(faces, tools):
    """Faces minus tool faces (planar booleans), merged where coplanar."""
    if not tools:
        return list(faces)
    op = BRepAlgoAPI_Cut()
    op.SetArguments(_list(faces))
    op.SetTools(_list(tools))
    op.Build()
    if not op.IsDone():
        return list(faces)
    return faces_of(_unify(op.Shape()))


def fuse_faces(faces):
    """One face per connected region of the union of planar faces."""
    faces = list(faces)
    if len(faces) <= 1:
        return faces
    op = BRepAlgoAPI_Fuse()
    op.SetArguments(_list(faces[:1]))
    op.SetTools(_list(faces[1:]))
    op.Build()
    if not op.IsDone():
        return faces
    return faces_of(_unify(op.Shape()))


def polygon_face(poly):
    """A planar face in z = 0 with straight edges along a shapely polygon."""
    def wire(coords):
        mp = BRepBuilderAPI_MakePolygon()
        for x, y in coords[:-1]:
            mp.Add(gp_Pnt(float(x), float(y), 0.0))
        mp.Close()
        return mp.Wire()
    poly = shapely.orient_polygons(poly)
    mf = BRepBuilderAPI_MakeFace(_plane(0.0), wire(np.asarray(poly.exterior.coords)), True)
    for ring in poly.interiors:
        mf.Add(wire(np.asarray(ring.coords)))
    return mf.Face()


def cut_curves(faces, z, tolerance=0.05):
    """Where the plane z crosses the given faces (a brushed contour), as a
    MultiLineString in the section plane."""
    if not faces:
        return MultiLineString()
    edges = section_edges(shapes.compound(faces), z)
    lines = []
    for e in edges:
        xy = edge_points(e, tolerance)
        if len(xy) >= 2:
            lines.append(LineString(xy))
    return MultiLineString(lines) if lines else MultiLineString()


def edges_of(shape):
    return [TopoDS.Edge_s(e) for e in explore(shape, TopAbs_EDGE)]
