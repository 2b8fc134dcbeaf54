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
from shapely.ops import unary_union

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


MIN_WALL = 1.0   # mm of holder above and below the pocket once snapped to the sheets


@dataclass
class Geometry:
    """Where a fixture is, layer by layer: `footprints` (holder and
    component together), `pockets` (the component's part in the cavity,
    which the cast shares), `holder` pieces {layer: (polygon, z0, z1)},
    `above` (polygon, z0, z1) of a holder rising over the top sheet, and
    the sheets' `cutouts` (with the print clearance)."""
    footprints: dict
    pockets: dict
    holder: dict
    above: object
    cutouts: dict
    layers: tuple
    removable: bool


def _bounds(instance):
    zs = sorted({float(l.z0) for l in instance.layers} | {float(instance.layers[-1].z1)})
    return zs


def geometry(spec, instance, wall=WALL, clearance=None):
    """The fixture of ComponentSpec `spec` in `instance`: a holder block
    around the component's exposed half whose bottom and top are snapped
    to sheet faces (so it rests on the sheet under it), kept out of every
    layer's cavity (only the component reaches in), with cut-outs of
    `clearance` per side in the sheets it passes (castability.md 4, 7)."""
    d, clr, length, w, dp, (sx, sy, top) = _sizes(spec, wall)
    if clearance is not None:
        clr = float(clearance)
        sx, sy = w + 2 * (wall + clr), dp + 2 * (wall + clr)
    axis = _unit(spec.normal)
    p = tuple(float(c) for c in spec.point)
    hull = MultiPoint([(q[0], q[1]) for q in _box_corners(p, axis, sx, sy, 0.0, top)]).convex_hull
    pocket = _box_corners(p, axis, w + 2 * clr, dp + 2 * clr, -length / 2, length / 2 + clr)
    outer = _box_corners(p, axis, w + 2 * clr, dp + 2 * clr, 0.0, length / 2 + clr)
    pz0, pz1 = min(q[2] for q in outer), max(q[2] for q in outer)
    zs = _bounds(instance)
    zb = max([z for z in zs if z <= pz0 - MIN_WALL + 1e-9] or [zs[0]])
    ups = [z for z in zs if z >= pz1 + MIN_WALL - 1e-9]
    top_z = zs[-1]
    zt = min(ups) if ups else pz1 + MIN_WALL
    eps = instance.eps_area
    bz0, bz1 = min(q[2] for q in pocket), max(q[2] for q in pocket)
    footprints, pockets, holder = {}, {}, {}
    for layer in instance.layers:
        k = layer.index
        cav = instance.cavity(k)
        body = _slab_footprint(pocket, layer.z0, layer.z1)
        if body is not None and (min(bz1, layer.z1) - max(bz0, layer.z0) <= 1e-3 or body.area <= eps):
            body = None
        h = None
        if min(zt, layer.z1) - max(zb, layer.z0) > 1e-3:
            h = hull.difference(cav) if not cav.is_empty else hull
            h = _keep(h, eps)
        parts = [g for g in (body, h) if g is not None]
        if parts:
            footprints[k] = unary_union(parts)
        if body is not None and not cav.is_empty:
            pk = body.intersection(cav)
            if pk.area > eps:
                pockets[k] = pk
        if h is not None:
            holder[k] = (h, max(zb, layer.z0), min(zt, layer.z1))
    above = (hull, top_z, zt) if zt > top_z + 1e-9 else None
    above = _bridge(instance, holder, footprints, above, eps)
    ks = sorted(footprints)
    layers = (ks[0], ks[-1]) if ks else booked_layers_raw(spec, instance, wall)
    cutouts = {}
    n = len(instance.layers)
    # the plan puts the fixture in before any sheet above it: cut-outs only
    # in its own layers, each letting through what lies below it
    for j in range(layers[0], min(layers[1], n - 1) + 1):
        pas = unary_union([footprints[k] for k in ks if k <= j])
        if pas.is_empty:
            continue
        cut = pas.buffer(clr, join_style=2) if clr > 0 else pas
        cut = _keep(cut.difference(instance.cavity(j)), eps)
        if cut is not None:
            cutouts[j] = cut
    return Geometry(footprints, pockets, holder, above, cutouts, layers, abs(axis[2]) > 0.99)


BRIDGE = 6.0   # mm wide bar from a holder over the cavity to the sheet beside it


def _bridge(instance, holder, footprints, above, eps):
    """A holder whose lowest piece stands over the cavity would fall in:
    give that piece a bar reaching over the nearest solid of the sheet
    below (castability.md 4: it must rest on a placed sheet). Returns the
    (possibly widened) part above the stack."""
    from shapely.geometry import LineString
    from shapely.ops import nearest_points
    n = len(instance.layers)
    if holder:
        kb = min(holder)
        poly, z0, z1 = holder[kb]
    elif above is not None:
        kb, (poly, z0, z1) = n, above
    else:
        return above
    if kb == 0:
        return above                  # on the base plate
    support = instance.sheet(kb - 1)
    if poly.intersection(support).area > eps:
        return above
    c = poly.centroid
    target = nearest_points(c, support)[1]
    dx, dy = target.x - c.x, target.y - c.y
    d = math.hypot(dx, dy)
    if d < 1e-9:
        return above
    end = (target.x + dx / d * BRIDGE / 2, target.y + dy / d * BRIDGE / 2)
    bar = LineString([(c.x, c.y), end]).buffer(BRIDGE / 2, cap_style=2, join_style=2)
    if kb < n:
        bar = bar.difference(instance.cavity(kb))
        new = unary_union([poly, bar])
        holder[kb] = (new, z0, z1)
        footprints[kb] = unary_union([footprints.get(kb, Polygon()), new])
        return above
    return (unary_union([poly, bar]), z0, z1)


def _keep(g, eps):
    from shapely.geometry import MultiPolygon as _MP
    if g is None or g.is_empty:
        return None
    polys = [q for q in getattr(g, "geoms", [g]) if isinstance(q, Polygon) and q.area > eps]
    if not polys:
        return None
    return polys[0] if len(polys) == 1 else _MP(polys)


def booked_layers_raw(spec, instance, wall=WALL):
    """(first, last) layer the unsnapped component and holder cross."""
    z0, z1 = z_extent(spec, wall)
    ks = [l.index for l in instance.layers if min(z1, l.z1) - max(z0, l.z0) > 1e-3]
    if not ks:
        n = len(instance.layers) - 1
        k = 0 if z1 <= instance.layers[0].z0 else n
        return (k, k)
    return (ks[0], ks[-1])


def booked_layers(spec, instance, wall=WALL):
    """(first, last) layer the fixture occupies: its component and its
    holder once snapped to the sheet faces."""
    return geometry(spec, instance, wall).layers


def make_fixture(spec, instance, fixture_id, wall=WALL, clearance=None):
    """The holder of ComponentSpec `spec` and the cut-outs it needs in the
    sheets of `instance` (layers in the mold frame)."""
    d, clr, length, w, dp, _ = _sizes(spec, wall)
    if clearance is not None:
        clr = float(clearance)
    axis = _unit(spec.normal)
    p = tuple(float(c) for c in spec.point)
    geo = geometry(spec, instance, wall, clearance)
    blocks = []
    for k, (poly, z0, z1) in sorted(geo.holder.items()):
        for f in S.geometry_faces(poly):
            blocks.extend(S.solids_of(S.prism(f, z0, z1 - z0)))
    if geo.above is not None:
        poly, z0, z1 = geo.above
        for f in S.geometry_faces(poly):
            blocks.extend(S.solids_of(S.prism(f, z0, z1 - z0)))
    if d.get("shape") == "round":
        body = S.oriented_cylinder(p, axis, w / 2, -length / 2, length / 2)
        pocket = S.oriented_cylinder(p, axis, w / 2 + clr, -length / 2, length / 2 + clr)
    else:
        body = S.oriented_box(p, axis, w, dp, -length / 2, length / 2)
        pocket = S.oriented_box(p, axis, w + 2 * clr, dp + 2 * clr, -length / 2, length / 2 + clr)
    holder = S.unify(S.fuse(blocks)) if len(blocks) > 1 else (blocks[0] if blocks else None)
    if holder is None:
        shape = S.compound([])
    else:
        shape = S.cut(holder, [pocket])
        solids = [x for x in S.solids_of(shape) if S.volume(x) > 1e-3]
        shape = solids[0] if len(solids) == 1 else S.compound(solids)
    fx = Fixture(fixture_id, spec.id, spec.kind, shape, body, geo.cutouts, geo.layers, d)
    fx.geometry = geo
    return fx
