"""FreeCAD's own slicing, timed in FreeCAD's interpreter (run by
bench_peers.py with FreeCAD's own Python; FreeCAD's library folder, asked
from freecadcmd, comes in STACKMOLD_FREECAD_LIB and is added to the path here). Reads a job JSON (argv[1]) and prints one JSON line:

  meshes: Mesh.crossSections at every plane, then each plane's polylines
          made into faces (Part.makeFace with the bullseye face maker,
          which nests holes in outlines), as a FreeCAD user turns a mesh
          section into something to cut.
  brep:   Part.Shape.slices at every plane, then the wires of each plane
          made into faces the same way.
"""

import json
import os
import sys
import time

FREECAD_LIB = os.environ["STACKMOLD_FREECAD_LIB"]
if FREECAD_LIB not in sys.path:
    sys.path.append(FREECAD_LIB)

import FreeCAD  # noqa: E402
import Mesh  # noqa: E402
import Part  # noqa: E402

V = FreeCAD.Vector


def mesh_faces(mesh, zs):
    planes = [(V(0, 0, z), V(0, 0, 1)) for z in zs]
    sections = mesh.crossSections(planes, 1e-6, False)
    faces = []
    for z, polylines in zip(zs, sections):
        wires = []
        for pts in polylines:
            if len(pts) < 3:
                continue
            # the points come back in single precision: put them back on the
            # plane, or makeFace refuses the wires as not coplanar
            pts = [V(p.x, p.y, z) for p in pts]
            if pts[0] != pts[-1]:
                pts = list(pts) + [pts[0]]   # an open polyline cannot bound a face
            wires.append(Part.makePolygon(pts))
        faces.append(Part.makeFace(wires, "Part::FaceMakerBullseye") if wires else None)
    return faces


def brep_faces(shape, zs):
    comp = shape.slices(V(0, 0, 1), list(zs))
    by_plane = {}
    for w in comp.Wires:
        # slices() returns every plane's wires in one compound: sort them back
        k = min(range(len(zs)), key=lambda i: abs(zs[i] - w.BoundBox.ZMin))
        by_plane.setdefault(k, []).append(w)
    faces = []
    for k in range(len(zs)):
        wires = [w for w in by_plane.get(k, []) if w.isClosed()]
        faces.append(Part.makeFace(wires, "Part::FaceMakerBullseye") if wires else None)
    return faces


def area(faces):
    return float(sum(f.Area for f in faces if f is not None))


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return times, out


def main():
    with open(sys.argv[1]) as f:
        job = json.load(f)
    repeat = int(job.get("repeat", 3))
    zs = [float(z) for z in job.get("z", [])]
    res = {"version": ".".join(FreeCAD.Version()[:3]), "occt": Part.OCC_VERSION, "meshes": {}}
    for m in job.get("meshes", []):
        try:
            base = Mesh.Mesh(m["path"])
            times, faces = timed(lambda: mesh_faces(base.copy(), zs), repeat)
            res["meshes"][m["name"]] = {"times": times, "area": area(faces),
                                        "triangles": int(base.CountFacets)}
        except Exception as exc:  # report it per model, keep the others
            res["meshes"][m["name"]] = {"error": f"{type(exc).__name__}: {exc}"}
    b = job.get("brep")
    if b:
        try:
            shape = Part.read(b["path"])
            shape.scale(float(b["scale"]), V(0, 0, 0))   # uniform: stays an exact B-rep
            shape.translate(V(*b["translate"]))
            bz = [float(z) for z in b["z"]]
            times, faces = timed(lambda: brep_faces(shape, bz), repeat)
            t_sl, _ = timed(lambda: shape.slices(V(0, 0, 1), bz), repeat)
            res["brep"] = {"times": times, "slices_only": t_sl, "area": area(faces),
                           "faces": len(shape.Faces), "zmin": shape.BoundBox.ZMin, "zmax": shape.BoundBox.ZMax}
        except Exception as exc:
            res["brep"] = {"error": f"{type(exc).__name__}: {exc}"}
    print(json.dumps(res))


if __name__ == "__main__":
    main()
