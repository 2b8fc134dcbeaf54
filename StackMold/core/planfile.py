"""Read and write `stackmold-plan/1` documents (plans and layered instances).

Writing is deterministic: keys in a fixed order, coordinates rounded to
1e-6 mm, exteriors counter-clockwise, so the same plan gives the same bytes.
Reading checks everything a hand-edited or truncated file can get wrong and
raises PlanFileError naming the place.
"""

import json
import math

import shapely.wkt
from shapely.geometry import Polygon, MultiPolygon
from shapely.geometry.polygon import orient
from shapely.errors import ShapelyError

from .errors import PlanFileError, InputError
from .materials import Material, DEFAULT
from .model import Instance, Layer, Element, Component, Plan, FORMAT, EPS_LEN, EPS_AREA

DIGITS = 6


def wkt(geom):
    if isinstance(geom, Polygon) and not geom.is_empty:
        geom = orient(geom, 1.0)
    elif isinstance(geom, MultiPolygon):
        geom = MultiPolygon([orient(g, 1.0) for g in geom.geoms])
    return shapely.wkt.dumps(geom, rounding_precision=DIGITS, trim=True)


def _num(x):
    x = round(float(x), DIGITS)
    return 0.0 if x == 0 else x


def instance_to_json(inst):
    d = {
        "format": FORMAT,
        "units": "mm",
        "sheet_thickness": _num(inst.sheet_thickness),
        "eps_len": inst.eps_len,
        "eps_area": inst.eps_area,
        "outline": wkt(inst.outline),
        "materials": {name: inst.materials[name].to_json() for name in sorted(inst.materials)},
        "layers": [],
    }
    for layer in inst.layers:
        ld = {"index": layer.index, "z0": _num(layer.z0), "z1": _num(layer.z1), "elements": []}
        for e in layer.elements:
            ed = {"id": e.id, "material": e.material, "polygon": wkt(e.polygon)}
            ed.update({k: v for k, v in sorted(e.extra.items()) if k not in ed})
            ld["elements"].append(ed)
        ld.update({k: v for k, v in sorted(layer.extra.items()) if k not in ld})
        d["layers"].append(ld)
    if inst.components:
        d["components"] = [dict({"id": c.id, "kind": c.kind, "layers": list(c.layers)}, **c.extra)
                           for c in inst.components]
    if getattr(inst, "occupants", None):
        d["occupants"] = occupants_to_json(inst.occupants)
    for k, v in sorted(inst.extra.items()):
        d.setdefault(k, v)
    return d


def occupants_to_json(occupants):
    """[Occupant] -> the plan file's `occupants` list (footprints as WKT)."""
    out = []
    for o in occupants:
        od = {"id": o.id, "kind": o.kind}
        if o.component is not None:
            od["component"] = o.component
        od["footprints"] = {str(k): wkt(o.footprints[k]) for k in sorted(o.footprints)}
        od.update({k: v for k, v in sorted(o.extra.items()) if k not in od})
        out.append(od)
    return out


def occupants_from_json(raw, n_layers, ids):
    """The plan file's `occupants` list -> [Occupant]; PlanFileError naming
    the entry on anything wrong."""
    from .model import Occupant
    if raw is None:
        return []
    if not isinstance(raw, list):
        _fail("occupants", "must be a list of {id, kind, footprints}")
    out = []
    for i, od in enumerate(raw):
        w = f"occupants[{i}]"
        if not isinstance(od, dict) or not isinstance(od.get("id"), str):
            _fail(w, "needs an 'id'")
        if od.get("kind") not in ("fixture", "insert", "pin"):
            _fail(w, "'kind' must be fixture, insert or pin")
        if od["id"] in ids:
            _fail(w, f"id '{od['id']}' is used twice", "ids are unique across the plan")
        ids.add(od["id"])
        fps = od.get("footprints")
        if not isinstance(fps, dict) or not fps:
            _fail(w, "needs 'footprints', {layer: WKT polygon}")
        footprints = {}
        for key, text in fps.items():
            try:
                k = int(key)
            except (TypeError, ValueError):
                k = -1
            if not 0 <= k < n_layers or str(k) != str(key).strip():
                _fail(f"{w}.footprints", f"layer '{key}' is not within 0..{n_layers - 1}")
            footprints[k] = _footprint(text, f"{w}.footprints[{key}]")
        comp = od.get("component")
        if comp is not None and not isinstance(comp, str):
            _fail(w, "'component' must be the component's id")
        out.append(Occupant(od["id"], od["kind"], footprints, comp,
                            extra={k: v for k, v in od.items() if k not in ("id", "kind", "component", "footprints")}))
    return out


def _footprint(text, where):
    """A footprint: a POLYGON, or a MULTIPOLYGON of valid polygons."""
    if isinstance(text, str) and text.lstrip().upper().startswith("MULTIPOLYGON"):
        try:
            g = shapely.wkt.loads(text)
        except (ShapelyError, ValueError, TypeError, AttributeError):
            _fail(where, "broken WKT")
        parts = [_polygon(shapely.wkt.dumps(p), where) for p in g.geoms]
        return MultiPolygon(parts)
    return _polygon(text, where)


def plan_to_json(plan):
    d = instance_to_json(plan.instance)
    d["steps"] = [dict(s) for s in plan.steps]
    d["summary"] = dict(plan.summary)
    for k, v in sorted(plan.extra.items()):
        d.setdefault(k, v)
    return d


def dumps(obj):
    d = plan_to_json(obj) if isinstance(obj, Plan) else instance_to_json(obj)
    return json.dumps(d, indent=1, sort_keys=False, allow_nan=False) + "\n"


def write(obj, path):
    """Write atomically: a half-written plan never replaces a good one."""
    import os
    import tempfile
    text = dumps(obj)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".stackmold-", suffix=".json", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; a plan is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# ---------------------------------------------------------------- reading

def _fail(where, what, fix="check the file against the stackmold-plan/1 format"):
    raise PlanFileError(f"{where}: {what}", fix)


def _polygon(text, where):
    if not isinstance(text, str):
        _fail(where, "polygon must be a WKT string")
    try:
        g = shapely.wkt.loads(text)
    except (ShapelyError, ValueError, TypeError, AttributeError) as exc:
        _fail(where, f"broken WKT ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})")
    if not isinstance(g, Polygon):
        _fail(where, f"expected a POLYGON, got {g.geom_type}")
    if g.is_empty:
        _fail(where, "empty polygon")
    if g.has_z or g.has_m:
        _fail(where, "expected 2D coordinates (x y), found z or m values")
    for x, y in g.exterior.coords:
        if not (math.isfinite(x) and math.isfinite(y)):
            _fail(where, "non-finite coordinate")
    if not g.is_valid:
        from shapely.validation import explain_validity
        _fail(where, f"invalid polygon ({explain_validity(g)})", "fix the ring (no self-intersection)")
    return orient(g, 1.0)


def _number(d, key, where, positive=False, default=None):
    v = d.get(key, default)
    try:
        finite = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    except OverflowError:   # an integer literal beyond float range
        finite = False
    if not finite:
        _fail(where, f"'{key}' must be a finite number")
    if positive and v <= 0:
        _fail(where, f"'{key}' must be positive")
    return float(v)


def instance_from_json(d, library=DEFAULT):
    if not isinstance(d, dict):
        _fail("top level", "not a JSON object")
    if d.get("format") != FORMAT:
        _fail("format", f"expected '{FORMAT}', found {d.get('format')!r}")
    if d.get("units", "mm") != "mm":
        _fail("units", f"only 'mm' is supported, found {d.get('units')!r}")
    t = _number(d, "sheet_thickness", "sheet_thickness", positive=True)
    outline = _polygon(d.get("outline"), "outline")
    mats = {}
    raw_m = d.get("materials", {})
    if not isinstance(raw_m, dict):
        _fail("materials", "must be an object of material name -> fields")
    for name, md in raw_m.items():
        if name in library and isinstance(md, dict):
            # fields the file leaves out come from the built-in material
            base = library[name].to_json()
            base.update(md)
            md = base
        try:
            mats[name] = Material.from_json(name, md)
        except InputError as exc:
            _fail(f"materials.{name}", exc.cause, exc.fix)
    layers_raw = d.get("layers")
    if not isinstance(layers_raw, list) or not layers_raw:
        _fail("layers", "must be a non-empty list")
    ids = set()
    layers = []
    for k, ld in enumerate(layers_raw):
        where = f"layers[{k}]"
        if not isinstance(ld, dict):
            _fail(where, "not an object")
        if ld.get("index", k) != k:
            _fail(where, f"index {ld.get('index')!r} out of order (expected {k})")
        z0 = _number(ld, "z0", where, default=k * t)
        z1 = _number(ld, "z1", where, default=(k + 1) * t)
        if z1 <= z0:
            _fail(where, "z1 must be above z0")
        els_raw = ld.get("elements", [])
        if not isinstance(els_raw, list):
            _fail(where, "'elements' must be a list")
        els = []
        for i, ed in enumerate(els_raw):
            w = f"{where}.elements[{i}]"
            if not isinstance(ed, dict):
                _fail(w, "not an object")
            eid = ed.get("id")
            if not isinstance(eid, str) or not eid:
                _fail(w, "missing 'id'")
            if eid in ids:
                _fail(w, f"id '{eid}' is used twice", "ids are unique across the plan")
            ids.add(eid)
            mat = ed.get("material")
            if not isinstance(mat, str):
                _fail(w, "missing 'material'")
            if mat not in mats:
                if mat in library:
                    mats[mat] = library[mat]
                else:
                    _fail(w, f"material '{mat}' is neither in 'materials' nor built in",
                          "declare it under 'materials'")
            poly = _polygon(ed.get("polygon"), f"{w} ({eid})")
            extra = {kk: v for kk, v in ed.items() if kk not in ("id", "material", "polygon")}
            els.append(Element(eid, k, mat, poly, extra=extra))
        lextra = {kk: v for kk, v in ld.items() if kk not in ("index", "z0", "z1", "elements")}
        layers.append(Layer(k, z0, z1, els, extra=lextra))
    comps = []
    comps_raw = d.get("components", []) or []
    if not isinstance(comps_raw, list):
        _fail("components", "must be a list of {id, kind, layers}")
    for i, cd in enumerate(comps_raw):
        w = f"components[{i}]"
        if not isinstance(cd, dict) or not isinstance(cd.get("id"), str):
            _fail(w, "needs an 'id'")
        lay = cd.get("layers")
        if (not isinstance(lay, list) or len(lay) != 2 or not all(isinstance(x, int) and not isinstance(x, bool) for x in lay)
                or not 0 <= lay[0] <= lay[1] < len(layers)):
            _fail(w, f"'layers' must be [first, last] within 0..{len(layers) - 1}")
        if cd["id"] in ids:
            _fail(w, f"id '{cd['id']}' is used twice", "ids are unique across the plan")
        ids.add(cd["id"])
        comps.append(Component(cd["id"], str(cd.get("kind", "generic")), tuple(lay),
                               extra={k: v for k, v in cd.items() if k not in ("id", "kind", "layers")}))
    known = {"format", "units", "sheet_thickness", "outline", "materials", "layers",
             "components", "steps", "summary", "eps_len", "eps_area", "occupants"}
    inst = Instance(t, outline, mats, layers, comps,
                    eps_len=_number(d, "eps_len", "eps_len", positive=True, default=EPS_LEN),
                    eps_area=_number(d, "eps_area", "eps_area", positive=True, default=EPS_AREA),
                    extra={k: v for k, v in d.items() if k not in known})
    inst.occupants = occupants_from_json(d.get("occupants"), len(layers), ids)
    return inst


def plan_from_json(d, library=DEFAULT):
    inst = instance_from_json(d, library)
    steps = d.get("steps")
    if not isinstance(steps, list):
        _fail("steps", "a plan needs a 'steps' list (this looks like a layered instance)",
              "plan it first with `stackmold plan FILE --json PLAN`")
    for i, s in enumerate(steps):
        if not isinstance(s, dict) or not isinstance(s.get("op"), str):
            _fail(f"steps[{i}]", "each step is an object with an 'op'")
    summary = d.get("summary", {})
    if not isinstance(summary, dict):
        _fail("summary", "must be an object")
    extra = {key: inst.extra.pop(key) for key in PLAN_KEYS if key in inst.extra}
    for key in ("sprues", "vents"):
        if key in extra:
            _holes(extra[key], key, len(inst.layers), len(steps))
    return Plan(inst, [dict(s) for s in steps], dict(summary), extra)


# Top-level keys that belong to the plan (its steps), not to the instance.
PLAN_KEYS = ("sprues", "vents")


def _holes(items, key, n_layers, n_steps):
    """Sprues and vents: [{"cast", "xy", "diameter", "layers", ...}]."""
    if not isinstance(items, list):
        _fail(key, "must be a list")
    for i, h in enumerate(items):
        w = f"{key}[{i}]"
        if not isinstance(h, dict):
            _fail(w, "must be an object with cast, xy, diameter and layers")
        c = h.get("cast")
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < n_steps:
            _fail(w, f"'cast' must be the index of a cast step (0..{n_steps - 1})")
        xy = h.get("xy")
        if (not isinstance(xy, list) or len(xy) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in xy)):
            _fail(w, "'xy' must be [x, y] in mm")
        _number(h, "diameter", w, positive=True)
        lay = h.get("layers")
        if (not isinstance(lay, list) or len(lay) != 2 or not all(isinstance(v, int) and not isinstance(v, bool)
                                                                 for v in lay)
                or not 0 <= lay[0] <= lay[1] < max(n_layers, 1) + 1):
            _fail(w, f"'layers' must be [first, last] within 0..{n_layers}")


def _no_constant(name):
    # NaN/Infinity are not JSON numbers; refusing them keeps every file we read writable again
    raise ValueError(f"{name} is not a JSON number")


def loads(text, library=DEFAULT):
    """A Plan if the document has steps, else an Instance."""
    try:
        d = json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError) as exc:
        raise PlanFileError(f"not valid JSON ({exc})", "the file may be truncated; write it again") from None
    if isinstance(d, dict) and "steps" in d:
        return plan_from_json(d, library)
    return instance_from_json(d, library)


def read(path, library=DEFAULT):
    from .inputfiles import read_bytes, MAX_TEXT_BYTES
    try:
        raw = read_bytes(path, "plan file", MAX_TEXT_BYTES)
    except InputError as exc:
        raise PlanFileError(exc.cause, exc.fix) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise PlanFileError(f"{path} is not UTF-8 text", "is it a plan JSON file?") from None
    try:
        return loads(text, library)
    except PlanFileError as exc:
        raise PlanFileError(f"{path}: {exc.cause}", exc.fix) from None
