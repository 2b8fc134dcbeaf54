"""trimesh's multi-plane section, timed in the benchmark's own venv (trimesh
is no dependency of StackMold). Reads a job JSON (argv[1]) and prints one
JSON line: per mesh, `section_multiplane` at every plane and each plane's
Path2D turned into shapely polygons (`polygons_full`: outlines with their
holes), the usual way to get cuttable regions out of trimesh.
"""

import json
import sys
import time

import numpy as np
import trimesh


def sections(V, F, zs):
    # A fresh mesh each time, so nothing cached by an earlier run is reused.
    mesh = trimesh.Trimesh(V, F, process=False)
    paths = mesh.section_multiplane(plane_origin=[0.0, 0.0, 0.0], plane_normal=[0.0, 0.0, 1.0],
                                    heights=zs)
    return [list(p.polygons_full) if p is not None else [] for p in paths]


def main():
    with open(sys.argv[1]) as f:
        job = json.load(f)
    repeat = int(job.get("repeat", 3))
    zs = np.asarray(job["z"], dtype=float)
    res = {"version": trimesh.__version__, "meshes": {}}
    for m in job.get("meshes", []):
        try:
            loaded = trimesh.load(m["path"], force="mesh", process=True)   # merges STL's corners
            V = np.asarray(loaded.vertices, dtype=float)
            F = np.asarray(loaded.faces, dtype=np.int64)
            times, polys = [], None
            for _ in range(repeat):
                t = time.perf_counter()
                polys = sections(V, F, zs)
                times.append(time.perf_counter() - t)
            res["meshes"][m["name"]] = {"times": times, "triangles": int(len(F)),
                                        "area": float(sum(p.area for plane in polys for p in plane))}
        except Exception as exc:  # report it per model, keep the others
            res["meshes"][m["name"]] = {"error": f"{type(exc).__name__}: {exc}"}
    print(json.dumps(res))


if __name__ == "__main__":
    main()
