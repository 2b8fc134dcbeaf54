"""Read a build folder back as the maker's machines will see it, and check
that the files agree with the plan (castability.md, "The verifier and the
files agree"):

- every cut path of the laser files (SVG and DXF) is closed and bounds its
  part within the kerf: a prop's outline is its compartment, a sheet's
  pieces are the outline minus the layer's cavity (holes for vents, slots
  and cut-outs aside), every other part has the area the build gave it;
  the SVG and the DXF cut the same thing;
- no engraving lies on a face region that touches the cast (rule 6);
- every STEP part is a valid closed solid with its colour;
- every printed STL is a closed, watertight surface.

The plan (plan.json) says what should be there, report.json where each
laser part lies on which stock sheet. OCP calls stay in core.occ.
"""

import json
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from shapely import affinity
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from .segments import loop_gaps, loops_region
from .model import polygons
from . import occ

X = occ.lazy("export")
S = occ.lazy("solids")

LASER_KINDS = ("sheet", "prop", "bracket", "box_base", "box_wall")
ENGRAVE_MARGIN = 1.0


@dataclass
class Finding:
    part: str
    file: str
    message: str

    def __str__(self):
        return f"{self.part} ({self.file}): {self.message}"


@dataclass
class ReadbackResult:
    folder: str
    problems: list = field(default_factory=list)     # [Finding]
    checked: dict = field(default_factory=dict)      # what was read: counts
    skipped: list = field(default_factory=list)      # [str] checks not made, and why

    @property
    def ok(self):
        return not self.problems

    def describe(self):
        c = self.checked
        head = (f"files read back: {c.get('laser_parts', 0)} laser parts in {c.get('laser_files', 0)} files, "
                f"{c.get('step_parts', 0)} STEP parts, {c.get('stl_files', 0)} STL files")
        lines = [head + (": all agree with the plan" if self.ok else f": {len(self.problems)} problem(s)")]
        lines += [f"  {p}" for p in self.problems]
        lines += [f"  not checked: {s}" for s in self.skipped]
        return "\n".join(lines)


def _tol(geom):
    """Area two outlines of one part may differ by: a 0.1 mm band along the
    outline (chordal tolerance of curves, mitred corners) and 0.5 %."""
    return 0.1 * geom.length + 0.005 * geom.area + 0.05


# ------------------------------------------------------------------ the SVG

_TOKEN = re.compile(r"[MLAZ]|-?\d+(?:\.\d+)?(?:e-?\d+)?", re.I)


def _arc_centre(p0, p1, r, large, ccw):
    mx, my = (p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2
    hx, hy = (p1[0] - p0[0]) / 2, (p1[1] - p0[1]) / 2
    h = math.hypot(hx, hy)
    if h < 1e-12:
        return (mx, my), r
    r = max(r, h)
    d = math.sqrt(max(r * r - h * h, 0.0))
    nx, ny = -hy / h, hx / h          # left of the chord
    s = 1.0 if (ccw != large) else -1.0
    return (mx + s * d * nx, my + s * d * ny), r


def svg_path_loops(d, height):
    """Loops of segments (mold y up) of an SVG path as the writer draws it
    (M, L, A, Z; absolute)."""
    toks = _TOKEN.findall(d)
    loops, cur, pos, start = [], [], None, None
    i = 0

    def num():
        nonlocal i
        v = float(toks[i])
        i += 1
        return v

    while i < len(toks):
        t = toks[i]
        i += 1
        if t in "Mm":
            if cur:
                loops.append(cur)
            cur = []
            pos = (num(), height - num())
            start = pos
        elif t in "Ll":
            q = (num(), height - num())
            cur.append(("line", pos, q))
            pos = q
        elif t in "Aa":
            r, _ = num(), num()
            num()
            large, flag = int(num()), int(num())
            q = (num(), height - num())
            ccw = flag == 0          # the y flip turns the sweep around
            c, r = _arc_centre(pos, q, r, bool(large), ccw)
            cur.append(("arc", c, r, pos, q, ccw))
            pos = q
        elif t in "Zz":
            if pos is not None and start is not None and math.dist(pos, start) > 1e-9:
                cur.append(("line", pos, start))
            if cur:
                loops.append(cur)
            cur = []
            pos = start
    if cur:
        loops.append(cur)     # not closed by Z: its gap shows in loop_gaps
    return loops


def read_svg(path):
    """{part id: {"cut": [loops], "engrave": [(points, face)]}} of a laser SVG."""
    root = ET.parse(path).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    vb = [float(x) for x in root.get("viewBox").split()]
    h = vb[3]
    out = {}
    for g in root.iter("{http://www.w3.org/2000/svg}g"):
        gid = g.get("id")
        for el in g:
            eid = el.get("id") or ""
            tag = el.tag.split("}")[-1]
            if gid == "cut":
                if tag == "circle":
                    pid = eid.rsplit("-circle", 1)[0]
                    c = (float(el.get("cx")), h - float(el.get("cy")))
                    out.setdefault(pid, {"cut": [], "engrave": []})["cut"].append([("circle", c, float(el.get("r")))])
                elif tag == "path" and not eid.endswith("-perforation"):
                    out.setdefault(eid, {"cut": [], "engrave": []})["cut"].extend(svg_path_loops(el.get("d"), h))
            elif gid == "engrave" and tag == "path":
                pid = eid[:-len("-engrave")] if eid.endswith("-engrave") else eid
                face = el.get("data-face", "top")
                lines = [[p for s in lp for p in ([s[1], s[2]] if s[0] == "line" else [])] for lp in
                         svg_path_loops(el.get("d"), h)]
                out.setdefault(pid, {"cut": [], "engrave": []})["engrave"] += [(ln, face) for ln in lines if ln]
    del ns
    return out


# ------------------------------------------------------------------ the DXF

def _bulge_segments(pts, closed):
    segs = []
    n = len(pts)
    for j in range(n if closed else n - 1):
        x0, y0, b = pts[j][0], pts[j][1], pts[j][2]
        x1, y1 = pts[(j + 1) % n][0], pts[(j + 1) % n][1]
        p0, p1 = (float(x0), float(y0)), (float(x1), float(y1))
        if abs(b) < 1e-12:
            segs.append(("line", p0, p1))
            continue
        sweep = 4 * math.atan(abs(b))
        h = math.dist(p0, p1) / 2
        r = h / math.sin(sweep / 2) if h > 0 else 0.0
        c, r = _arc_centre(p0, p1, r, sweep > math.pi, b > 0)
        segs.append(("arc", c, r, p0, p1, b > 0))
    return segs


def read_dxf(path):
    """{part id: {"cut": [loops], "engrave": [(points, face)]}} of a laser
    DXF (parts named by the STACKMOLD XDATA of each entity)."""
    import ezdxf
    from .fabrication.dxf import APPID, CUT, ENGRAVE_BOTTOM
    doc = ezdxf.readfile(path)
    out = {}
    for e in doc.modelspace():
        try:
            tags = [v for _, v in e.get_xdata(APPID)]
        except Exception:
            tags = []
        pid = tags[0] if tags else "(unnamed)"
        rec = out.setdefault(pid, {"cut": [], "engrave": []})
        layer = e.dxf.layer
        if e.dxftype() == "CIRCLE" and layer == CUT:
            c = e.dxf.center
            rec["cut"].append([("circle", (float(c[0]), float(c[1])), float(e.dxf.radius))])
        elif e.dxftype() == "LWPOLYLINE":
            pts = list(e.get_points("xyb"))
            if layer == CUT:
                if "perforation" in tags:
                    continue
                segs = _bulge_segments(pts, e.closed)
                if not e.closed:
                    # an open contour: the laser closes it with a straight chord
                    rec["open"] = rec.get("open", 0) + 1
                if not segs:       # one vertex: a closed polyline that cuts nothing but a point
                    p0 = (float(pts[0][0]), float(pts[0][1]))
                    segs = [("line", p0, p0)]
                rec["cut"].append(segs)
            else:
                face = "bottom" if layer == ENGRAVE_BOTTOM else "top"
                rec["engrave"].append(([(float(p[0]), float(p[1])) for p in pts], face))
    return out


# ------------------------------------------------------------ the checks

def _to_flat(geom, rec):
    """A geometry on the bed back in the part's flat frame (mold xy for
    sheets and props): undo the shift, the turn and a face-down mirror."""
    g = affinity.translate(geom, -rec.get("dx", 0.0), -rec.get("dy", 0.0))
    if rec.get("rotated"):
        g = affinity.rotate(g, -90, origin=(0, 0))
    if rec.get("engraved_face") == "bottom":
        g = affinity.scale(g, xfact=-1.0, yfact=1.0, origin=(0, 0))
    return g


def _material(region, d):
    return region.buffer(-d, join_style=2) if d > 0 else region


def _check_loops(pid, fname, loops, problems):
    for lp in loops:
        gaps = loop_gaps(lp, 1e-3)
        if gaps:
            a, b = gaps[0]
            problems.append(Finding(pid, fname, f"a cut path is not closed: it jumps from "
                                                f"({a[0]:.2f}, {a[1]:.2f}) to ({b[0]:.2f}, {b[1]:.2f}) mm on the bed, "
                                                "and the laser closes it with a straight chord"))
            return False
    return True


def check_build(folder, plan=None):
    """-> ReadbackResult for the build folder `folder` (plan: the plan to
    compare with; read from plan.json when None)."""
    from . import planfile
    from .model import Plan
    res = ReadbackResult(folder)
    P = res.problems
    try:
        with open(os.path.join(folder, "report.json"), encoding="utf-8") as f:
            report = json.load(f)
    except (OSError, ValueError) as exc:
        P.append(Finding("report.json", "report.json", f"cannot be read ({exc}); build the folder again"))
        return res
    if plan is None:
        try:
            plan = planfile.read(os.path.join(folder, "plan.json"))
        except Exception as exc:
            P.append(Finding("plan.json", "plan.json", f"cannot be read: {exc}"))
            return res
    if not isinstance(plan, Plan):
        P.append(Finding("plan.json", "plan.json", "holds no steps: it is not a plan"))
        return res
    inst = plan.instance
    records = report.get("parts")
    if records is None:
        res.skipped.append("laser paths and STEP colours: report.json lists no parts "
                           "(written by an older StackMold; build again)")
        records = []
    recs = {r["id"]: r for r in records}
    kerf = float(report.get("laser", {}).get("kerf_mm", 0.0))
    d = kerf / 2
    cast = (plan.summary or {}).get("castability") or {}
    prop_fit = float(cast.get("prop_fit", 0.05))
    files = report.get("files", [])
    laser_files = sorted(f for f in files if f.startswith("laser/"))
    res.checked["laser_files"] = len(laser_files)

    # laser paths, per part and per file
    by_part = {}      # pid -> {fname: data}
    for fname in laser_files:
        path = os.path.join(folder, fname)
        try:
            data = read_svg(path) if fname.endswith(".svg") else read_dxf(path) if fname.endswith(".dxf") else {}
        except Exception as exc:
            P.append(Finding(os.path.basename(fname), fname, f"cannot be read ({type(exc).__name__}: {exc})"))
            continue
        for pid, rec in data.items():
            by_part.setdefault(pid, {})[fname] = rec
    laser_recs = [r for r in records if "stock" in r]
    res.checked["laser_parts"] = len(laser_recs)
    regions = {}      # pid -> material region in the flat frame (from the SVG)
    for r in laser_recs:
        pid = r["id"]
        stock = r["stock"]
        seen = by_part.get(pid, {})
        for ext in ("svg", "dxf"):
            fname = f"laser/sheet_{stock:02d}.{ext}"
            if fname not in laser_files:
                continue
            got = seen.get(fname)
            if not got or not got["cut"]:
                P.append(Finding(pid, fname, "has no cut path in the laser file"))
                continue
            if got.get("open"):
                P.append(Finding(pid, fname, f"{got['open']} cut contour(s) are open polylines; "
                                             "the laser closes them with a straight chord"))
            if not _check_loops(pid, fname, got["cut"], P):
                continue
            region = _to_flat(loops_region(got["cut"]), r)
            mat = _material(region, d)
            want = r.get("area_mm2")
            if want is not None and abs(mat.area - want) > _tol(mat) + 0.01 * want:
                P.append(Finding(pid, fname, f"the cut paths bound {mat.area:.1f} mm2 of material, the part "
                                             f"is {want:.1f} mm2"))
                continue
            if ext == "svg":
                regions[pid] = mat
            elif pid in regions:
                diff = regions[pid].symmetric_difference(mat).area
                if diff > _tol(mat):
                    P.append(Finding(pid, fname, f"the DXF and the SVG cut different outlines "
                                                 f"({diff:.1f} mm2 apart)"))
            _engraving_check(pid, fname, r, got.get("engrave", []), inst, P)

    # props against their compartments, sheets against their layers; the
    # plan's vents and sprues are round holes through the stack, and one that
    # crosses a prop's edge notches its outline: those discs are left out of
    # the comparison
    emap = inst.element_map()
    holes = {}
    extra = dict(getattr(inst, "extra", None) or {}, **(getattr(plan, "extra", None) or {}))
    for h in list(extra.get("vents") or []) + list(extra.get("sprues") or []):
        try:
            (x, y), r = h["xy"], 0.5 * float(h["diameter"]) + d + prop_fit + 0.01
            first, last = (int(v) for v in h["layers"])
        except (KeyError, TypeError, ValueError):
            continue
        for k in range(first, last + 1):
            holes.setdefault(k, []).append(Point(float(x), float(y)).buffer(r, quad_segs=16))
    for r in laser_recs:
        pid, mat = r["id"], regions.get(r["id"])
        if mat is None:
            continue
        if r["kind"] == "prop":
            e = emap.get(pid[2:] if pid.startswith("P_") else pid)
            if e is None:
                continue
            want = e.polygon.buffer(-prop_fit, join_style=2) if prop_fit > 0 else e.polygon
            if want.is_empty:
                want = e.polygon      # narrower than twice its fit: cut as drawn (the build warns)
            outer = unary_union([Polygon(g.exterior) for g in _polys(mat)])
            want_outer = unary_union([Polygon(g.exterior) for g in _polys(want)])
            if holes.get(e.layer):
                cut = unary_union(holes[e.layer])
                outer, want_outer = outer.difference(cut), want_outer.difference(cut)
            diff = outer.symmetric_difference(want_outer).area
            if diff > _tol(want_outer) + 0.05 * kerf * want_outer.length:
                P.append(Finding(pid, f"laser/sheet_{r['stock']:02d}.svg",
                                 f"the prop is cut {outer.area:.1f} mm2 for a compartment of {e.polygon.area:.1f} mm2 "
                                 f"({diff:.1f} mm2 apart): it would not block element {e.id}"))
    for k in range(len(inst.layers)):
        pieces = [r for r in laser_recs if r["kind"] == "sheet" and r.get("layer") == k]
        if not pieces or any(p["id"] not in regions for p in pieces):
            continue
        got = unary_union([regions[p["id"]] for p in pieces])
        cav = inst.cavity(k)
        over = got.intersection(cav.buffer(-0.2)).area if not cav.is_empty else 0.0
        if over > _tol(cav) * 0.5 + 0.5:
            P.append(Finding(pieces[0]["id"], f"laser/sheet_{pieces[0]['stock']:02d}.svg",
                             f"the sheet of layer {k} is cut over {over:.1f} mm2 of its cavity: it would block the cast"))
        plain = inst.outline.difference(cav)
        missing = plain.difference(got.buffer(0.05)).area
        allowed = sum(float(p.get("holes_mm2", 0.0)) for p in pieces)
        if missing > allowed + _tol(plain):
            P.append(Finding(pieces[0]["id"], f"laser/sheet_{pieces[0]['stock']:02d}.svg",
                             f"the sheet of layer {k} lacks {missing - allowed:.1f} mm2 that is neither cavity nor a hole: "
                             "the cast would flood there"))

    _check_pins_and_bars(extra.get("pins") or [], records, regions, inst, d, res)
    _check_step(folder, files, records, res, report.get("laser", {}).get("stock_thickness_mm"))
    _check_stl(folder, files, res)
    return res


def _check_pins_and_bars(pins, records, regions, inst, d, res):
    """Castability rule 5 in the files: every pin of the plan is a part of
    the build (a steel cylinder in the STEP), and every hold-down bar a pin
    hangs from is cut: its path is the plan's bar (on the sheet outline)
    less the pin's hole, within the kerf."""
    from shapely import wkt
    by_pin = {}
    for r in records:
        if r.get("kind") in ("pin", "bar"):
            by_pin.setdefault((r["kind"], r.get("pin")), r)
    for pin in pins:
        if not isinstance(pin, dict):
            continue
        pid = pin.get("id")
        if ("pin", pid) not in by_pin:
            res.problems.append(Finding(str(pid), "report.json", "the plan's pin is not a part of the build "
                                                                 "(not in the STEP or the catalog)"))
        if pin.get("anchor") != "bar":
            continue
        r = by_pin.get(("bar", pid))
        if r is None or "stock" not in r:
            res.problems.append(Finding(str(pid), "laser", "its hold-down bar is not cut in the laser files"))
            continue
        got = regions.get(r["id"])
        if got is None:
            continue          # its path could not be read: reported above
        try:
            want = wkt.loads(pin["bar"]).intersection(inst.outline)
            x, y = float(pin["xy"][0]), float(pin["xy"][1])
            want = want.difference(Point(x, y).buffer(0.5 * float(pin["diameter"]), 32))
        except Exception:
            res.problems.append(Finding(r["id"], "plan.json", "the plan's hold-down bar cannot be read"))
            continue
        diff = got.symmetric_difference(want).area
        if diff > _tol(want) + 0.5 * d * want.length:
            res.problems.append(Finding(r["id"], f"laser/sheet_{r['stock']:02d}.svg",
                                        f"the hold-down bar is cut {got.area:.1f} mm2, the plan's bar is "
                                        f"{want.area:.1f} mm2 ({diff:.1f} mm2 apart)"))


_polys = polygons


def _engraving_check(pid, fname, rec, engrave, inst, P):
    """Rule 6: no engraving where the face it is on touches the cast."""
    k = rec.get("layer")
    if k is None or rec["kind"] not in ("sheet", "prop") or not engrave:
        return
    n = len(inst.layers)
    on = {"top": inst.cavity(k + 1) if k + 1 < n else None, "bottom": inst.cavity(k - 1) if k > 0 else None}
    length = 0.0
    for pts, face in engrave:
        cast = on.get(face)
        if cast is None or cast.is_empty or len(pts) < 2:
            continue
        ln = _to_flat(LineString(pts), rec)
        length += ln.intersection(cast.buffer(ENGRAVE_MARGIN - 0.05)).length
    if length > 0.5:
        P.append(Finding(pid, fname, f"{length:.0f} mm of engraving lie on a face that touches the cast "
                                     "(it would be moulded into the object)"))


def engraving_on_cast(folder, plan=None):
    """{part id: mm of engraving on faces that touch the cast}, read from
    the SVG files of a build (a measure for rule 6)."""
    from . import planfile
    with open(os.path.join(folder, "report.json"), encoding="utf-8") as f:
        report = json.load(f)
    plan = plan or planfile.read(os.path.join(folder, "plan.json"))
    out = {}
    for r in report.get("parts", []):
        if "stock" not in r:
            continue
        data = read_svg(os.path.join(folder, f"laser/sheet_{r['stock']:02d}.svg")).get(r["id"], {})
        P = []
        _engraving_check(r["id"], "", r, data.get("engrave", []), plan.instance, P)
        if P:
            out[r["id"]] = float(P[0].message.split(" mm")[0])
    return out


def _check_step(folder, files, records, res, thickness=None):
    if "mold.step" not in files:
        res.skipped.append("STEP parts: the build wrote no mold.step (--no-step)")
        return
    path = os.path.join(folder, "mold.step")
    try:
        parts = X.read_step_parts(path)
    except Exception as exc:
        res.problems.append(Finding("mold.step", "mold.step", f"cannot be read ({exc})"))
        return
    res.checked["step_parts"] = len(parts)
    got = {}
    for name, shape, color in parts:
        got[name] = (shape, color)
    for r in records:
        pid = r["id"]
        if pid not in got:
            res.problems.append(Finding(pid, "mold.step", "is missing from the STEP assembly"))
            continue
        shape, color = got[pid]
        if not S.is_closed_solid(shape):
            nf = len(S.faces_of(shape))
            res.problems.append(Finding(pid, "mold.step", f"is not a valid closed solid ({nf} loose faces)"))
        elif "area_mm2" in r and thickness:
            # the STEP part is the part the laser cuts: its plate, stock thick
            vol, flat = S.volume(shape), r["area_mm2"] * thickness
            if abs(vol - flat) > 0.02 * flat + 1.0:
                res.problems.append(Finding(pid, "mold.step", f"is {vol:.0f} mm3, the laser part {flat:.0f} mm3 "
                                                              f"({r['area_mm2']:.1f} mm2 x {thickness:g} mm)"))
        if r.get("kind") == "pin" and S.is_closed_solid(shape):
            why = _pin_solid_problem(shape, r)
            if why:
                res.problems.append(Finding(pid, "mold.step", why))
        want = (r.get("color") or "").lower()
        if color is None:
            res.problems.append(Finding(pid, "mold.step", f"carries no colour (should be {want})"))
        elif want and color.lower() != want:
            res.problems.append(Finding(pid, "mold.step", f"has colour {color}, the part is {want}"))


def _pin_solid_problem(shape, r):
    """Why the STEP solid is not the pin of the record (None if it is): a
    cylinder of its diameter and length standing at its place."""
    try:
        dia, length = float(r["diameter_mm"]), float(r["length_mm"])
        x, y, z0 = float(r["xy"][0]), float(r["xy"][1]), float(r["z0"])
    except (KeyError, TypeError, ValueError, IndexError):
        return None
    vol = S.volume(shape)
    want = math.pi * (0.5 * dia) ** 2 * length
    if abs(vol - want) > 0.02 * want + 0.05:
        return f"is {vol:.1f} mm3, a steel pin of {dia:g} x {length:g} mm is {want:.1f} mm3"
    b = S.bbox(shape)
    tol = 0.05
    if (abs(0.5 * (b[0] + b[3]) - x) > tol or abs(0.5 * (b[1] + b[4]) - y) > tol
            or abs(b[2] - z0) > tol or abs(b[5] - z0 - length) > tol):
        return (f"stands at ({0.5 * (b[0] + b[3]):.2f}, {0.5 * (b[1] + b[4]):.2f}) from z {b[2]:.2f} to {b[5]:.2f}, "
                f"the pin at ({x:.2f}, {y:.2f}) from z {z0:.2f} to {z0 + length:.2f}")
    return None


def _check_stl(folder, files, res):
    stls = [f for f in files if f.startswith("print/") and f.endswith(".stl")]
    res.checked["stl_files"] = len(stls)
    for f in stls:
        pid = os.path.splitext(os.path.basename(f))[0]
        try:
            bad = X.stl_defects(os.path.join(folder, f))
        except OSError as exc:
            bad = [f"cannot be read ({exc.strerror})"]
        if bad:
            res.problems.append(Finding(pid, f, "the printed part is not watertight: " + "; ".join(bad)))


def verify_folder(folder):
    """-> (exit code, text) for `stackmold verify DIR`: the plan simulated,
    then the files read back. 0 all good, 1 a problem (naming the part),
    2 not a build folder."""
    from . import verify as V
    plan_path = os.path.join(folder, "plan.json")
    if not os.path.isfile(plan_path) or not os.path.isfile(os.path.join(folder, "report.json")):
        return 2, (f"{folder}: not a build folder (no plan.json and report.json); "
                   "make one with `stackmold build ... --out DIR`")
    code, text = V.verify_file(plan_path)
    if code == 2:
        return 2, text
    try:
        res = check_build(folder)
    except Exception as exc:       # a reader fault must still name itself, not end in a traceback
        return 1, text + f"\n{folder}: the files could not be read back ({type(exc).__name__}: {exc})"
    out = text + "\n" + res.describe()
    return (1 if code == 1 or not res.ok else 0), out
