"""Fixtures: printed holders that keep an embedded component (LED, switch,
button, speaker...) in place while the material around it is cast.

The component sits at its surface point with its axis along the outward
normal, its length centred on that point: half of it reaches into the
cavity (the cast grips it), the outer half stays exposed and sits in the
holder. The holder is a block bridging the sheets it crosses; each of
those sheets gets a cut-out of the holder's footprint in its layer, so the
holder drops in between sheets like a prop.

The layers a plan books for a component are those the component and its
holder cross together: `booked_layers` is that rule, and `Fixture.layers`
is its answer for the holder that is made.
"""

import math
from dataclasses import dataclass, field

from shapely.geometry import MultiPoint, Polygon

from .. import occ

S = occ.lazy("solids")

# Dimensions (mm) when the component library gives none. 'round' parts
# have a diameter and a length along the axis; 'box' parts a width, depth
# and length along the axis.
DEFAULTS = {
    "led5": {"shape": "round", "diameter": 5.0, "length": 8.6},
    "led3": {"shape": "round", "diameter": 3.0, "length": 5.3},
    "switch6": {"shape": "box", "width": 6.0, "depth": 6.0, "length": 5.0},
    "button12": {"shape": "box", "width": 12.0, "depth": 12.0, "length": 8.0},
    "speaker28": {"shape": "round", "diameter": 28.0, "length": 5.0},
    "box": {"shape": "box", "width": 10.0, "depth": 10.0, "length": 10.0},
    "cylinder": {"shape": "round", "diameter": 10.0, "length": 10.0},
}
ALIASES = {"generic": "box", "generic_box": "box", "generic_cylinder": "cylinder"}
WALL = 2.0   # mm of holder around the component


def component_dims(kind, dims=None):
    """The component's dimensions: the component library's entry when it
    knows the kind (its d / w / h spelling), else the built-in defaults,
    overridden by the caller's own `dims`."""
    kind = ALIASES.get(kind, kind)
    d = dict(DEFAULTS.get(kind, DEFAULTS["box"]))
    given = dict(dims or {})
    try:
        from .. import components as lib
    except ImportError:
        lib = None
    if lib is not None and kind in getattr(lib, "KINDS", {}):
        lib_given = {k: v for k, v in given.items() if k in ("d", "w", "h")}
        try:
            full = lib.dimensions(kind, lib_given)
        except Exception:
            try:   # a generic kind without sizes: fill in ours
                full = lib.dimensions(kind, {**_library_spelling(d), **lib_given})
            except Exception:
                full = None
        if full:
            if full.get("shape") == "cylinder":
                d = {"shape": "round", "diameter": full["d"], "length": full["h"]}
            else:
                d = {"shape": "box", "width": full["w"], "depth": full["d"], "length": full["h"]}
    for k, v in given.items():
        if k in ("diameter", "width", "depth", "length"):
            d[k] = float(v)
    if given.get("shape") in ("round", "cylinder"):
        d["shape"] = "round"
    elif given.get("shape") == "box":
        d["shape"] = "box"
    if d["shape"] == "round" and "diameter" not in d:
        d["diameter"] = float(d.get("width", 10.0))
    if d["shape"] == "box" and "width" not in d:
        d["width"] = d["depth"] = float(d.get("diameter", 10.0))
    return d


def _library_spelling(d):
    if d.get("shape") == "round":
        return {"d": d["diameter"], "h": d["length"]}
    return {"w": d["width"], "d": d["depth"], "h": d["length"]}


@dataclass
class Fixture:
    id: str
    component: str
    kind: str
    shape: object            # the holder (OCP solid, mold frame)
    body: object             # the component's envelope (OCP solid), for drawings
    cutouts: dict = field(default_factory=dict)   # layer -> shapely Polygon
    layers: tuple = (0, 0)
    dims: dict = field(default_factory=dict)


def _unit(v):
    n = math.sqrt(sum(c * c for c in v))
    if n < 1e-12:
        return (0.0, 0.0, 1.0)
    return tuple(c / n for c in v)


def _box_corners(center, axis, sx, sy, z0, z1):
    """Corners of the oriented box (same frame as solids.oriented_box)."""
    a = _unit(axis)
    ref = (1.0, 0.0, 0.0) if abs(a[0]) < 0.9 else (0.0, 1.0, 0.0)
    d = sum(r * c for r, c in zip(ref, a))
    xd = _unit(tuple(r - d * c for r, c in zip(ref, a)))
    yd = (a[1] * xd[2] - a[2] * xd[1], a[2] * xd[0] - a[0] * xd[2], a[0] * xd[1] - a[1] * xd[0])
    pts = []
    for lz in (z0, z1):
        for lx in (-sx / 2, sx / 2):
            for ly in (-sy / 2, sy / 2):
                pts.append(tuple(center[i] + lx * xd[i] + ly * yd[i] + lz * a[i] for i in range(3)))
    return pts


_EDGES = [(0, 1), (2, 3), (0, 2), (1, 3), (4, 5), (6, 7), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]


def _slab_footprint(corners, z0, z1):
    """xy footprint of (convex box) ∩ slab z0..z1: hull of the corners
    inside the slab and the edge crossings of its planes."""
    pts = [(p[0], p[1]) for p in corners if z0 - 1e-9 <= p[2] <= z1 + 1e-9]
    for i, j in _EDGES:
        p, q = corners[i], corners[j]
        for zc in (z0, z1):
            if (p[2] - zc) * (q[2] - zc) < 0:
                s = (zc - p[2]) / (q[2] - p[2])
                pts.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    if len(pts) < 3:
        return None
    hull = MultiPoint(pts).convex_hull
    return hull if isinstance(hull, Polygon) and hull.area > 1e-6 else None


def _sizes(spec, wall):
    d = component_dims(spec.kind, getattr(spec, "dims", None))
    clr = float(getattr(spec, "clearance", 0.2) or 0.0)
    length = float(d.get("length", 10.0))
    if d.get("shape") == "round":
        w = dp = float(d.get("diameter", 10.0))
    else:
        w, dp = float(d.get("width", 10.0)), float(d.get("depth", d.get("width", 10.0)))
    return d, clr, length, w, dp, (w + 2 * (wall + clr), dp + 2 * (wall + clr), length / 2 + wall)


def z_extent(spec, wall=WALL):
    """Lowest and highest z of the component (with its clearance) and its
    holder together, mold frame."""
    d, clr, length, w, dp, (sx, sy, top) = _sizes(spec, wall)
    axis = _unit(spec.normal)
    p = tuple(float(c) for c in spec.point)
    zs = [q[2] for q in _box_corners(p, axis, sx, sy, 0.0, top)]
    if d.get("shape") == "round":
        # a cylinder reaches r * sin(tilt) above and below its end centres
        r = w / 2 + clr
        spread = r * math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
        for lz in (-length / 2, length / 2 + clr):
            zs += [p[2] + lz * axis[2] - spread, p[2] + lz * axis[2] + spread]
    else:
        zs += [q[2] for q in _box_corners(p, axis, w + 2 * clr, dp + 2 * clr, -length / 2, length / 2 + clr)]
    return min(zs), max(zs)


def booked_layers(spec, instance, wall=WALL):
    """(first, last) layer the component and its holder cross: a layer
    counts when they reach more than a micrometre into its slab."""
    z0, z1 = z_extent(spec, wall)
    ks = [l.index for l in instance.layers if min(z1, l.z1) - max(z0, l.z0) > 1e-3]
    if not ks:
        n = len(instance.layers) - 1
        k = 0 if z1 <= instance.layers[0].z0 else n
        return (k, k)
    return (ks[0], ks[-1])


def make_fixture(spec, instance, fixture_id, wall=WALL):
    """The holder of ComponentSpec `spec` and the cut-outs it needs in the
    sheets of `instance` (layers in the mold frame)."""
    d, clr, length, w, dp, (sx, sy, top) = _sizes(spec, wall)
    axis = _unit(spec.normal)
    p = tuple(float(c) for c in spec.point)
    holder = S.oriented_box(p, axis, sx, sy, 0.0, top)
    if d.get("shape") == "round":
        body = S.oriented_cylinder(p, axis, w / 2, -length / 2, length / 2)
        pocket = S.oriented_cylinder(p, axis, w / 2 + clr, -length / 2, length / 2 + clr)
    else:
        body = S.oriented_box(p, axis, w, dp, -length / 2, length / 2)
        pocket = S.oriented_box(p, axis, w + 2 * clr, dp + 2 * clr, -length / 2, length / 2 + clr)
    shape = S.cut(holder, [pocket])
    solids = S.solids_of(shape)
    shape = solids[0] if len(solids) == 1 else S.compound(solids)
    corners = _box_corners(p, axis, sx, sy, 0.0, top)
    cutouts = {}
    hz0, hz1 = min(q[2] for q in corners), max(q[2] for q in corners)
    for layer in instance.layers:
        if min(hz1, layer.z1) - max(hz0, layer.z0) <= 1e-3:
            continue    # touching a slab's face is not crossing it
        fp = _slab_footprint(corners, layer.z0, layer.z1)
        if fp is not None and fp.area > instance.eps_area:
            cutouts[layer.index] = fp
    return Fixture(fixture_id, spec.id, spec.kind, shape, body, cutouts,
                   booked_layers(spec, instance, wall), d)
