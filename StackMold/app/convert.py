"""Conversions between FreeCAD and the core.

FreeCAD's Part and the core's OCP are two builds of OpenCASCADE in one
process, so shapes never cross as pointers: they cross as BREP text, which
both read and write. Meshes cross as numpy arrays.
"""

import hashlib

import numpy as np

import FreeCAD
import Part

from ..core import pipeline
from ..core.errors import InputError


def to_brep(shape):
    """BREP text of a Part.Shape (its placement included)."""
    return shape.exportBrepToString()


def from_brep(text):
    shape = Part.Shape()
    shape.importBrepFromString(text)
    return shape


def digest(text):
    return hashlib.sha1(text.encode("utf-8") if isinstance(text, str) else text).hexdigest()


def is_mesh(obj):
    return obj is not None and obj.isDerivedFrom("Mesh::Feature")


def mesh_arrays(mesh):
    """(vertices Nx3 float64, triangles Mx3 int64) of a Mesh.Mesh, in the
    document frame (Topology already applies the mesh placement)."""
    points, facets = mesh.Topology
    v = np.array([(p.x, p.y, p.z) for p in points], dtype=np.float64).reshape(-1, 3)
    f = np.array(facets, dtype=np.int64).reshape(-1, 3)
    return v, f


def source_shape(obj):
    """The solid a document object stands for, in the document frame:
    Part features, PartDesign bodies (their tip), links and imported STEP
    all resolve through Part.getShape."""
    shape = Part.getShape(obj)
    if shape.isNull():
        raise InputError(f"'{obj.Label}' has no shape",
                         "recompute it, or pick a solid, a PartDesign body or a mesh")
    if not shape.Solids:
        # A closed shell (e.g. from an IGES import) is still a usable volume.
        shells = [s for s in shape.Shells if s.isClosed()]
        if not shells:
            raise InputError(f"'{obj.Label}' is not a closed solid",
                             "close it (Part > Create shape from mesh > Solid, or Part > Convert to solid)")
        shape = Part.makeCompound([Part.makeSolid(s) for s in shells]) if len(shells) > 1 else Part.makeSolid(shells[0])
    return shape


def part_spec(obj, material):
    """A core PartSpec for a source object and its material."""
    if is_mesh(obj):
        if obj.Mesh.CountFacets == 0:
            raise InputError(f"mesh '{obj.Label}' is empty", "pick a mesh with triangles")
        return pipeline.PartSpec(mesh_arrays(obj.Mesh), material, obj.Label)
    return pipeline.PartSpec(pipeline.BrepText(to_brep(source_shape(obj))), material, obj.Label)


def spec_digest(spec):
    """A stable fingerprint of a PartSpec, to tell whether slicing must rerun."""
    src = spec.source
    h = hashlib.sha1()
    if isinstance(src, pipeline.BrepText):
        h.update(src.text.encode("utf-8"))
    else:
        v, f = src
        h.update(np.ascontiguousarray(v).tobytes())
        h.update(np.ascontiguousarray(f).tobytes())
    h.update(b"\0" + spec.material.encode("utf-8") + b"\0" + spec.name.encode("utf-8"))
    return h.hexdigest()


def face_index(subname):
    """'Face12' -> 11 (Brush.faces count from 0 in the part's face order,
    which is FreeCAD's Face1, Face2, ... order)."""
    if not subname.startswith("Face") or not subname[4:].isdigit():
        raise InputError(f"'{subname}' is not a face", "select faces (Face1, Face2, ...) to brush")
    return int(subname[4:]) - 1


def color_tuple(hexcolor):
    """'#rrggbb' -> (r, g, b) floats in 0..1, as ViewObject colours want."""
    c = hexcolor.lstrip("#")
    return tuple(int(c[i:i + 2], 16) / 255.0 for i in (0, 2, 4))


def mold_placement(rotation, translation):
    """The placement that carries the mold frame back into the document
    frame: the core maps model -> mold by p' = R p + t."""
    r = [list(map(float, row)) for row in rotation]
    t = [float(x) for x in translation]
    m = FreeCAD.Matrix(r[0][0], r[0][1], r[0][2], t[0],
                       r[1][0], r[1][1], r[1][2], t[1],
                       r[2][0], r[2][1], r[2][2], t[2],
                       0.0, 0.0, 0.0, 1.0)
    return FreeCAD.Placement(m).inverse()


def polygon_face(polygon, z=0.0):
    """A planar Part.Face from a shapely Polygon (holes kept) at height z."""
    def wire(coords):
        pts = [FreeCAD.Vector(float(x), float(y), z) for x, y in coords]
        if (pts[0] - pts[-1]).Length > 1e-9:
            pts.append(pts[0])
        return Part.makePolygon(pts)
    wires = [wire(polygon.exterior.coords)] + [wire(r.coords) for r in polygon.interiors]
    # Bullseye nests the hole wires inside the outer one, whatever their order.
    return Part.makeFace(wires, "Part::FaceMakerBullseye")


def element_solid(element, layer):
    """The cast volume of one element: its exact section when the slicer
    kept one, else its polygon, as a prism over the layer."""
    if element.brep:
        base = from_brep(element.brep)
        base.translate(FreeCAD.Vector(0, 0, layer.z0))
    else:
        base = polygon_face(element.polygon, layer.z0)
    return base.extrude(FreeCAD.Vector(0, 0, layer.z1 - layer.z0))
