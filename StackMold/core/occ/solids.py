"""Exact solids of the mold parts: every OCP call fabrication makes.

Profiles are planar faces in z=0 (built from shapely polygons or read from
BREP text); parts are prisms of those faces, placed in the mold frame by a
translation or by a plate frame (origin, u, v, normal) for the vertical
pieces (box walls, brackets, wedges). Face edges come back out as lines,
arcs and circles so the laser files keep arcs where the input was exact.
"""

import math

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse, BRepAlgoAPI_Common
from OCP.BRepBuilderAPI import (BRepBuilderAPI_MakePolygon, BRepBuilderAPI_MakeFace,
                                BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire,
                                BRepBuilderAPI_Transform, BRepBuilderAPI_NurbsConvert)
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.BRepOffset import BRepOffset_MakeOffset, BRepOffset_Skin
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakeOffset
from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism, BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.GCPnts import GCPnts_QuasiUniformDeflection
from OCP.GProp import GProp_GProps
from OCP.GeomAbs import (GeomAbs_Line, GeomAbs_Circle, GeomAbs_Arc, GeomAbs_Intersection, GeomAbs_Ellipse,
                         GeomAbs_BSplineCurve, GeomAbs_BezierCurve)
from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID, TopAbs_WIRE, TopAbs_REVERSED, TopAbs_EDGE
from OCP.TopTools import TopTools_ListOfShape
from OCP.TopoDS import TopoDS, TopoDS_Compound
from OCP.gp import gp_Pnt, gp_Vec, gp_Dir, gp_Ax2, gp_Ax3, gp_Circ, gp_Trsf, gp_Pln

from ..segments import arc_sweep
from .shapes import explore

# Tolerance for the fuzzy booleans: the elements of one layer share edges
# that come from one section, so near-coincident boundaries must merge.
FUZZY = 1e-5


# ----------------------------------------------------------------- BREP text

def brep_text(shape):
    from .shapes import to_brep_text
    return to_brep_text(shape)


def shape_from_brep(text):
    """The shape of BREP text; InputError (cause and fix) for garbage."""
    from .shapes import from_brep_text
    return from_brep_text(text)


# -------------------------------------------------------------- exploration

def faces_of(shape):
    return [TopoDS.Face_s(f) for f in explore(shape, TopAbs_FACE)]


def solids_of(shape):
    from .shapes import solid_list
    return solid_list(shape)


def compound(shapes):
    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for s in shapes:
        b.Add(comp, s)
    return comp


def volume(shape):
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    return props.Mass()


def area(shape):
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props)
    return props.Mass()


def perimeter(shape):
    props = GProp_GProps()
    BRepGProp.LinearProperties_s(shape, props)
    return props.Mass()


def center_of_mass(shape, surface=True):
    props = GProp_GProps()
    if surface:
        BRepGProp.SurfaceProperties_s(shape, props)
    else:
        BRepGProp.VolumeProperties_s(shape, props)
    p = props.CentreOfMass()
    return (p.X(), p.Y(), p.Z())


def bbox(shape):
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    if box.IsVoid():
        return None
    return box.Get()   # xmin, ymin, zmin, xmax, ymax, zmax


def is_valid(shape):
    return BRepCheck_Analyzer(shape).IsValid()


def is_closed_solid(shape):
    """Valid, made of solids only, each bounded by a closed shell."""
    solids = solids_of(shape)
    if not solids or not is_valid(shape):
        return False
    from OCP.TopAbs import TopAbs_SHELL
    from OCP.BRepCheck import BRepCheck_Shell, BRepCheck_NoError
    for so in solids:
        shells = list(explore(so, TopAbs_SHELL))
        if not shells or any(BRepCheck_Shell(TopoDS.Shell_s(sh)).Closed() != BRepCheck_NoError for sh in shells):
            return False
        if volume(so) <= 0:
            return False
    return True


# ------------------------------------------------------------------ 2D faces

def _ring_wire(coords, z=0.0):
    pts = list(coords)
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]
    mp = BRepBuilderAPI_MakePolygon()
    last = None
    for x, y in pts:
        p = (float(x), float(y))
        if last is not None and abs(p[0] - last[0]) < 1e-9 and abs(p[1] - last[1]) < 1e-9:
            continue
        mp.Add(gp_Pnt(p[0], p[1], z))
        last = p
    mp.Close()
    return mp.Wire()


def polygon_face(poly, z=0.0, circles=()):
    """Planar face of a shapely Polygon (holes kept) in the plane z, with
    extra round holes `circles` [(x, y, r)] inside it, clear of its rings."""
    from shapely.geometry.polygon import orient
    poly = orient(poly, 1.0)
    plane = gp_Pln(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1))
    mf = BRepBuilderAPI_MakeFace(plane, _ring_wire(poly.exterior.coords, z), True)
    for ring in poly.interiors:
        mf.Add(_ring_wire(ring.coords, z))
    for x, y, r in circles:
        circ = gp_Circ(gp_Ax2(gp_Pnt(x, y, z), gp_Dir(0, 0, 1)), r)
        wire = BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(circ).Edge()).Wire()
        mf.Add(TopoDS.Wire_s(wire.Reversed()))     # holes run clockwise
    face = mf.Face()
    # a valid shapely polygon, oriented, gives a valid face as it is
    return face if poly.is_valid else _fixed(face)


def _fixed(face):
    from OCP.ShapeFix import ShapeFix_Face
    fix = ShapeFix_Face(face)
    fix.Perform()
    return fix.Face()


def geometry_faces(geom, z=0.0):
    """Faces of a shapely Polygon / MultiPolygon / collection."""
    from shapely.geometry import Polygon
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [polygon_face(geom, z)]
    out = []
    for g in getattr(geom, "geoms", []):
        if isinstance(g, Polygon) and not g.is_empty and g.area > 0:
            out.append(polygon_face(g, z))
    return out


def circle_face(cx, cy, r, z=0.0):
    circ = gp_Circ(gp_Ax2(gp_Pnt(cx, cy, z), gp_Dir(0, 0, 1)), r)
    wire = BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(circ).Edge()).Wire()
    return BRepBuilderAPI_MakeFace(wire, True).Face()


def rect_face(x0, y0, x1, y1, z=0.0):
    from shapely.geometry import box
    return polygon_face(box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)), z)


def faces_from_brep(text):
    return faces_of(shape_from_brep(text))


# ------------------------------------------------------------------ booleans

def _list(shapes):
    lst = TopTools_ListOfShape()
    for s in shapes:
        lst.Append(s)
    return lst


def _run(op, args, tools):
    op.SetArguments(_list(args))
    op.SetTools(_list(tools))
    op.SetFuzzyValue(FUZZY)
    op.SetRunParallel(False)
    op.Build()
    if not op.IsDone():
        raise RuntimeError("OCCT boolean failed")
    return op.Shape()


def cut(shape, tools):
    tools = [t for t in tools if t is not None]
    if not tools:
        return shape
    return _run(BRepAlgoAPI_Cut(), [shape], tools)


def fuse(shapes):
    shapes = [s for s in shapes if s is not None]
    if len(shapes) == 1:
        return shapes[0]
    return _run(BRepAlgoAPI_Fuse(), shapes[:1], shapes[1:])


def common(a, b):
    return _run(BRepAlgoAPI_Common(), [a], [b])


def unify(shape):
    """Merge faces/edges split by a boolean back into one (straight edges
    stay one edge, arcs one arc)."""
    u = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
    u.Build()
    return u.Shape()


def overlap_volume(a, b):
    ba, bb = bbox(a), bbox(b)
    if ba is None or bb is None:
        return 0.0
    for i in range(3):
        if ba[i + 3] <= bb[i] + 1e-9 or bb[i + 3] <= ba[i] + 1e-9:
            return 0.0
    return volume(common(a, b))


# ------------------------------------------------------------------- solids

_PLAIN_CURVES = (GeomAbs_Line, GeomAbs_Circle, GeomAbs_Ellipse, GeomAbs_BSplineCurve, GeomAbs_BezierCurve)


def _plain_curves(face):
    """The face with every edge a line, conic or B-spline: an offset
    curve (OCCT's kerf offset of an ellipse or spline) extrudes into a
    surface of extrusion that STEP readers drop, leaving loose faces
    where the solid was. Such a face is converted to B-splines."""
    f = TopoDS.Face_s(face)
    if all(BRepAdaptor_Curve(TopoDS.Edge_s(e)).GetType() in _PLAIN_CURVES for e in explore(f, TopAbs_EDGE)):
        return f
    try:
        nf = TopoDS.Face_s(BRepBuilderAPI_NurbsConvert(f, True).Shape())
        return nf if is_valid(nf) else f
    except Exception:
        return f


def prism(face_or_faces, z0, height):
    """Solid(s) of the face(s) in z=0 extruded over [z0, z0 + height]."""
    faces = face_or_faces if isinstance(face_or_faces, (list, tuple)) else faces_of(face_or_faces)
    solids = []
    for f in faces:
        s = BRepPrimAPI_MakePrism(_plain_curves(f), gp_Vec(0, 0, height), True).Shape()
        solids.extend(solids_of(s))
    shape = solids[0] if len(solids) == 1 else compound(solids)
    return translate(shape, 0.0, 0.0, z0) if z0 else shape


def translate(shape, dx, dy, dz=0.0):
    tr = gp_Trsf()
    tr.SetTranslation(gp_Vec(dx, dy, dz))
    # a location only: the geometry is shared, which is all a rigid move needs
    return BRepBuilderAPI_Transform(shape, tr, False).Shape()


def place(shape, origin, u, v):
    """Map local (x, y, z) to origin + x*u + y*v + z*(u x v): how a plate
    cut flat on the bed stands in the mold frame."""
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    tr = gp_Trsf()
    tr.SetTransformation(gp_Ax3(gp_Pnt(*origin), gp_Dir(*n), gp_Dir(*u)), gp_Ax3())
    return BRepBuilderAPI_Transform(shape, tr, True).Shape()


def plate(face, thickness, origin=(0, 0, 0), u=(1, 0, 0), v=(0, 1, 0)):
    return place(prism(face, 0.0, thickness), origin, u, v)


def box_solid(x0, y0, z0, x1, y1, z1):
    return BRepPrimAPI_MakeBox(gp_Pnt(min(x0, x1), min(y0, y1), min(z0, z1)),
                               gp_Pnt(max(x0, x1), max(y0, y1), max(z0, z1))).Shape()


def cylinder_solid(center, axis, radius, length):
    ax = gp_Ax2(gp_Pnt(*center), gp_Dir(*axis))
    return BRepPrimAPI_MakeCylinder(ax, radius, length).Shape()


def oriented_box(center, axis, size_x, size_y, z_from, z_to):
    """A box in the frame whose z is `axis` through `center`:
    x, y in [-size/2, size/2], z in [z_from, z_to]."""
    ax = _frame(center, axis)
    b = BRepPrimAPI_MakeBox(gp_Pnt(-size_x / 2, -size_y / 2, z_from),
                            gp_Pnt(size_x / 2, size_y / 2, z_to)).Shape()
    tr = gp_Trsf()
    tr.SetTransformation(ax, gp_Ax3())
    return BRepBuilderAPI_Transform(b, tr, True).Shape()


def oriented_cylinder(center, axis, radius, z_from, z_to):
    ax = _frame(center, axis)
    c = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, z_from), gp_Dir(0, 0, 1)), radius, z_to - z_from).Shape()
    tr = gp_Trsf()
    tr.SetTransformation(ax, gp_Ax3())
    return BRepBuilderAPI_Transform(c, tr, True).Shape()


def _frame(center, axis):
    ax, ay, az = axis
    # a stable x direction: world x unless the axis is (nearly) along it
    ref = (1.0, 0.0, 0.0) if abs(ax) < 0.9 else (0.0, 1.0, 0.0)
    return gp_Ax3(gp_Pnt(*center), gp_Dir(ax, ay, az), _xdir(axis, ref))


def _xdir(axis, ref):
    # ref minus its component along axis, normalised
    n = math.sqrt(sum(a * a for a in axis))
    a = [c / n for c in axis]
    d = sum(r * c for r, c in zip(ref, a))
    x = [r - d * c for r, c in zip(ref, a)]
    m = math.sqrt(sum(c * c for c in x))
    return gp_Dir(*(c / m for c in x))


def thicken_face(face, thickness):
    """A solid shell of `thickness` on the face's normal side."""
    mo = BRepOffset_MakeOffset()
    mo.Initialize(face, thickness, 1e-6, BRepOffset_Skin, False, False, GeomAbs_Intersection, True)
    mo.MakeOffsetShape()
    if not mo.IsDone():
        raise RuntimeError("face thickening failed")
    return mo.Shape()


def section_z(shape, z):
    """Faces of the solid's section by the plane z (for checks)."""
    big = 1e5
    slab = box_solid(-big, -big, z - 1e-7, big, big, z + 1e-7)
    return common(shape, slab)


# --------------------------------------------------------- kerf offsets in 2D

def without_round_holes(face):
    """(the face without its holes that are one whole circle, [(center, r)]
    of those holes). A round hole's kerf offset is just another radius,
    and OCCT's 2D offset has crashed on faces with small round holes."""
    outer = outer_wire(face)
    keep, round_ = [], []
    for w in inner_wires(face):
        segs = wire_segments(w)
        if len(segs) == 1 and segs[0][0] == "circle":
            round_.append((segs[0][1], segs[0][2]))
        else:
            keep.append(w)
    if not round_:
        return face, []
    return face_from_wires(face, outer, keep), round_


def offset_face_wires(face, distance, sharp=False):
    """Wires of the face offset by `distance` in its plane (>0 grows the
    material: outlines out, holes in), corners of the grown side rounded
    as the beam rounds them (sharp: extended until they meet). None when
    OCCT cannot do it."""
    if abs(distance) < 1e-12:
        return [TopoDS.Wire_s(w) for w in _wires(face)]
    try:
        mo = BRepOffsetAPI_MakeOffset(face, GeomAbs_Intersection if sharp else GeomAbs_Arc)
        mo.Perform(distance)
        if not mo.IsDone():
            return None
        shape = mo.Shape()
    except Exception:
        return None
    wires = [TopoDS.Wire_s(w) for w in _wires(shape)]
    return wires or None


def straight_rings(face):
    """The face as (outer ring, [hole rings], [(center, r) round holes]) in
    xy when every edge is a straight line, bar holes that are one whole
    circle; None otherwise (arcs, splines, or a round outline)."""
    outer = BRepTools.OuterWire_s(face)
    out, holes, circles = None, [], []
    for w in _wires(face):
        w = TopoDS.Wire_s(w)
        curves = []
        exp = BRepTools_WireExplorer(w)
        while exp.More():
            edge = exp.Current()
            if not BRep_Tool.Degenerated_s(edge):
                curves.append((BRepAdaptor_Curve(edge), edge.Orientation() == TopAbs_REVERSED))
            exp.Next()
        if len(curves) == 1 and curves[0][0].GetType() == GeomAbs_Circle and not w.IsSame(outer):
            c = curves[0][0]
            if abs(c.LastParameter() - c.FirstParameter() - 2 * math.pi) > 1e-9:
                return None
            circles.append((_xy(c.Circle().Location()), c.Circle().Radius()))
            continue
        ring = []
        for c, rev in curves:
            if c.GetType() != GeomAbs_Line:
                return None
            ring.append(_xy(c.Value(c.LastParameter() if rev else c.FirstParameter())))
        if len(ring) < 3:
            return None
        if w.IsSame(outer):
            out = ring
        else:
            holes.append(ring)
    if out is None:
        return None
    return out, holes, circles


def offset_face(face, distance, sharp=False):
    """The face offset in its plane as a face (outer wire + holes), or None."""
    wires = offset_face_wires(face, distance, sharp)
    if not wires:
        return None
    try:
        ws = sorted(wires, key=lambda w: -abs(_wire_area(w)))
        mf = BRepBuilderAPI_MakeFace(ws[0], True)
        if not mf.IsDone():
            return None
        for w in ws[1:]:
            mf.Add(w)
        f = _fixed(mf.Face())
        return f if area(f) > 0 else None
    except Exception:
        return None


def _wire_area(wire):
    try:
        f = BRepBuilderAPI_MakeFace(wire, True).Face()
        return area(f)
    except Exception:
        return 0.0


def _wires(shape):
    return list(explore(shape, TopAbs_WIRE))


# ------------------------------------------------------------- face -> paths

def face_loops(shape, deflection=0.02):
    """Closed loops of the face(s)/wire(s) in `shape` as segment lists in
    xy: ('line', p0, p1), ('arc', center, r, p0, p1, ccw) and
    ('circle', center, r). Curves other than lines and circles become
    lines within `deflection`."""
    loops = []
    for w in _wires(shape):
        segs = wire_segments(TopoDS.Wire_s(w), deflection)
        if segs:
            loops.append(segs)
    return loops


def wire_segments(wire, deflection=0.02):
    segs = []
    exp = BRepTools_WireExplorer(wire)
    while exp.More():
        edge = exp.Current()
        segs.extend(edge_segments(edge, deflection))
        exp.Next()
    return segs


def _xy(p):
    return (p.X(), p.Y())


def edge_segments(edge, deflection=0.02):
    if BRep_Tool.Degenerated_s(edge):
        return []
    c = BRepAdaptor_Curve(edge)
    u0, u1 = c.FirstParameter(), c.LastParameter()
    rev = edge.Orientation() == TopAbs_REVERSED
    kind = c.GetType()
    if kind == GeomAbs_Line:
        a, b = _xy(c.Value(u0)), _xy(c.Value(u1))
        if rev:
            a, b = b, a
        return [("line", a, b)]
    if kind == GeomAbs_Circle:
        circ = c.Circle()
        ctr = _xy(circ.Location())
        r = circ.Radius()
        if abs(u1 - u0 - 2 * math.pi) < 1e-9:
            return [("circle", ctr, r)]
        a, m, b = _xy(c.Value(u0)), _xy(c.Value(0.5 * (u0 + u1))), _xy(c.Value(u1))
        if rev:
            a, b = b, a
        # a is already the start in the wire's direction, and the midpoint
        # lies within half a turn of it: the turn from a to m is the sense
        cross = (a[0] - ctr[0]) * (m[1] - ctr[1]) - (a[1] - ctr[1]) * (m[0] - ctr[0])
        return [("arc", ctr, r, a, b, cross > 0)]
    disc = GCPnts_QuasiUniformDeflection(c, deflection, u0, u1)
    pts = [_xy(disc.Value(i)) for i in range(1, disc.NbPoints() + 1)] if disc.IsDone() else \
        [_xy(c.Value(u0)), _xy(c.Value(u1))]
    if rev:
        pts.reverse()
    return [("line", pts[i], pts[i + 1]) for i in range(len(pts) - 1)]


def has_arcs(shape):
    return any(s[0] in ("arc", "circle") for loop in face_loops(shape) for s in loop)


# ------------------------------------------------------- face wires as data

def outer_wire(face):
    return BRepTools.OuterWire_s(face)


def inner_wires(face):
    outer = outer_wire(face)
    return [TopoDS.Wire_s(w) for w in _wires(face) if not w.IsSame(outer)]


def face_from_wires(face, outer, inners):
    """A face on `face`'s surface bounded by `outer` with holes `inners`."""
    surf = BRep_Tool.Surface_s(face)
    mf = BRepBuilderAPI_MakeFace(surf, outer, True)
    for w in inners:
        mf.Add(w)
    return _fixed(mf.Face())


def wire_points(wire, deflection=0.02):
    """The wire as a polyline [(x, y), ...] (arcs sampled within deflection)."""
    pts = []
    for s in wire_segments(wire, deflection):
        if s[0] == "line":
            seq = [s[1], s[2]]
        elif s[0] == "circle":
            c, r = s[1], s[2]
            n = _arc_steps(r, 2 * math.pi, deflection)
            seq = [(c[0] + r * math.cos(2 * math.pi * i / n), c[1] + r * math.sin(2 * math.pi * i / n))
                   for i in range(n + 1)]
        else:
            _, c, r, p0, p1, ccw = s
            a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
            sweep = arc_sweep(s)
            n = _arc_steps(r, sweep, deflection)
            sg = 1.0 if ccw else -1.0
            seq = [(c[0] + r * math.cos(a0 + sg * sweep * i / n), c[1] + r * math.sin(a0 + sg * sweep * i / n))
                   for i in range(n + 1)]
        if pts and math.dist(pts[-1], seq[0]) < 1e-9:
            seq = seq[1:]
        pts.extend(seq)
    return pts


def _arc_steps(r, sweep, deflection):
    if r <= deflection:
        return max(3, int(math.ceil(sweep / (math.pi / 2))))
    step = 2 * math.acos(max(-1.0, 1 - deflection / r))
    return max(3, int(math.ceil(sweep / max(step, 1e-3))))


def is_polygonal(face):
    """True when every edge of the face is a straight line."""
    return all(BRepAdaptor_Curve(TopoDS.Edge_s(e)).GetType() == GeomAbs_Line
               for e in explore(face, TopAbs_EDGE))


def axis_plate(poly, plane, at, thickness):
    """A plate in world coordinates: the shapely polygon's (a, b) laid on
    the axis plane 'xy', 'xz' or 'yz' at `at` on the third axis, extruded
    by `thickness` (signed) along that axis. Built in place, not moved
    there, so faces meant to coincide with other parts' faces do so to
    the last bit (booleans on the assembly need that)."""
    from shapely.geometry.polygon import orient

    def pt(a, b):
        if plane == "xy":
            return gp_Pnt(a, b, at)
        if plane == "xz":
            return gp_Pnt(a, at, b)
        return gp_Pnt(at, a, b)

    def wire(coords):
        mp = BRepBuilderAPI_MakePolygon()
        pts = list(coords)[:-1]
        for a, b in pts:
            mp.Add(pt(float(a), float(b)))
        mp.Close()
        return mp.Wire()

    poly = orient(poly, 1.0)
    mf = BRepBuilderAPI_MakeFace(wire(poly.exterior.coords), True)
    for r in poly.interiors:
        mf.Add(wire(r.coords))
    face = _fixed(mf.Face())
    vec = {"xy": gp_Vec(0, 0, thickness), "xz": gp_Vec(0, thickness, 0), "yz": gp_Vec(thickness, 0, 0)}[plane]
    solids = solids_of(BRepPrimAPI_MakePrism(face, vec, True).Shape())
    return (solids[0] if len(solids) == 1 else compound(solids)), face
