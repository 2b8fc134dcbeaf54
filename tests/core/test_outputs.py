"""The files of a build: laser SVG/DXF that read back to the sheets'
profiles (kerf included), arcs kept as arcs, deterministic bytes, an
all-or-nothing output folder, report and STEP."""

import json
import math
import os
import re
import xml.etree.ElementTree as ET
from functools import reduce

import ezdxf
import pytest
from shapely.geometry import Polygon, Point

from StackMold.core.errors import ParameterError
from StackMold.core.pipeline import Options
from StackMold.core.fabrication import parts as P, outputs, nesting, svg as SVG, manual

from test_fabrication import hand_plan, circle_plan

SVGNS = "{http://www.w3.org/2000/svg}"


def assert_same_bytes(a, b):
    """Byte equality with a short report (pytest's own diff of megabytes takes minutes)."""
    if a == b:
        return
    la, lb = a.splitlines(), b.splitlines()
    i = next((k for k, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
    raise AssertionError(f"files differ first at line {i + 1}: "
                         f"{la[i][:200] if i < len(la) else b'<end>'!r} != {lb[i][:200] if i < len(lb) else b'<end>'!r}")


@pytest.fixture(scope="module")

def built(tmp_path_factory):
    plan, lay = hand_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    out = tmp_path_factory.mktemp("build") / "mold"
    res = outputs.write_outputs(mold, plan, o, out)
    return plan, mold, o, res


# ----------------------------------------------------------- SVG reading

def _arc_points(p0, p1, r, large, sweep, n=64):
    """Points of an SVG arc (circle, no rotation) in SVG coordinates."""
    (x0, y0), (x1, y1) = p0, p1
    dx, dy = (x1 - x0) / 2, (y1 - y0) / 2
    d2 = dx * dx + dy * dy
    h = math.sqrt(max(r * r - d2, 0.0))
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    ux, uy = -dy / math.sqrt(d2), dx / math.sqrt(d2)
    sign = 1 if large != sweep else -1
    cx, cy = mx + sign * h * ux, my + sign * h * uy
    a0 = math.atan2(y0 - cy, x0 - cx)
    a1 = math.atan2(y1 - cy, x1 - cx)
    da = a1 - a0
    if sweep and da < 0:
        da += 2 * math.pi
    if not sweep and da > 0:
        da -= 2 * math.pi
    return [(cx + r * math.cos(a0 + da * i / n), cy + r * math.sin(a0 + da * i / n)) for i in range(1, n + 1)]


def parse_path(d):
    """Closed subpaths of M/L/A/Z path data -> list of point rings."""
    toks = re.findall(r"[MLAZ]|-?\d+(?:\.\d+)?(?:e-?\d+)?", d)
    rings, cur, i = [], [], 0
    while i < len(toks):
        t = toks[i]
        if t == "M":
            if cur:
                rings.append(cur)
            cur = [(float(toks[i + 1]), float(toks[i + 2]))]
            i += 3
        elif t == "L":
            cur.append((float(toks[i + 1]), float(toks[i + 2])))
            i += 3
        elif t == "A":
            r = float(toks[i + 1])
            large, sweep = int(toks[i + 4]), int(toks[i + 5])
            end = (float(toks[i + 6]), float(toks[i + 7]))
            cur += _arc_points(cur[-1], end, r, large, sweep)
            i += 8
        elif t == "Z":
            rings.append(cur)
            cur = []
            i += 1
        else:
            raise AssertionError(f"unexpected token {t}")
    if cur:
        rings.append(cur)
    return rings


def even_odd(rings):
    polys = [Polygon(r).buffer(0) for r in rings if len(r) >= 3]
    return reduce(lambda a, b: a.symmetric_difference(b), polys, Polygon())


def svg_parts(path):
    """part id -> material region read back from the cut group."""
    root = ET.parse(path).getroot()
    cut = [g for g in root.iter(SVGNS + "g") if g.get("id") == "cut"][0]
    rings = {}
    for el in cut:
        pid = el.get("id")
        if el.tag == SVGNS + "circle":
            base = pid.rsplit("-circle", 1)[0]
            c = Point(float(el.get("cx")), float(el.get("cy"))).buffer(float(el.get("r")), quad_segs=64)
            rings.setdefault(base, []).append(list(c.exterior.coords))
        elif el.tag == SVGNS + "path" and not pid.endswith("-perforation"):
            rings.setdefault(pid, []).extend(parse_path(el.get("d")))
    return root, {pid: even_odd(r) for pid, r in rings.items()}


def placed_profile(stock, pid, geom):
    """The part's flat profile moved where the nest put it (SVG y down)."""
    from shapely import affinity
    pl = [p for p in stock.placements if p.part_id == pid][0]
    g = affinity.rotate(geom, 90, origin=(0, 0)) if pl.rotated else geom
    return g


# ------------------------------------------------------------------ tests

def test_files_of_a_build(built):
    plan, mold, o, res = built
    names = set(res.files)
    assert {"laser/sheet_01.svg", "laser/sheet_01.dxf", "manual/index.html", "report.json",
            "mold.step", "plan.json"} <= names
    for f in res.files:
        assert os.path.getsize(os.path.join(res.out_dir, f)) > 0, f
    # nothing left beside the folder
    parent = os.path.dirname(res.out_dir)
    assert sorted(os.listdir(parent)) == ["mold"]


def test_svg_is_in_millimetres_with_separate_cut_and_engrave(built):
    plan, mold, o, res = built
    root = ET.parse(os.path.join(res.out_dir, "laser/sheet_01.svg")).getroot()
    w, h = o.bed
    assert root.get("width") == f"{w:g}mm" and root.get("height") == f"{h:g}mm"
    assert root.get("viewBox") == f"0 0 {w:g} {h:g}"
    groups = {g.get("id"): g for g in root.iter(SVGNS + "g")}
    assert groups["cut"].get("stroke") == "#ff0000" and groups["engrave"].get("stroke") == "#0000ff"
    assert float(groups["cut"].get("stroke-width")) <= 0.0254
    assert len(groups["engrave"]) > 0 and len(groups["cut"]) > 0


def test_svg_outlines_equal_the_parts_grown_by_half_the_kerf(built):
    plan, mold, o, res = built
    _, regions = svg_parts(os.path.join(res.out_dir, "laser/sheet_01.svg"))
    laser = {p.id: p for p in mold.laser_parts()}
    assert set(regions) == set(laser)
    for pid, region in regions.items():
        want = laser[pid].profile.geom.buffer(o.kerf / 2, join_style=1, quad_segs=16)
        assert region.area == pytest.approx(want.area, rel=2e-3), pid
        # same shape, not just same area: the nest may have turned it 90 degrees
        # counter-clockwise; SVG y runs down
        from shapely import affinity
        b = region.bounds
        best = None
        if (laser[pid].extra or {}).get("engraved_face") == "bottom":
            want = affinity.scale(want, -1, 1, origin=(0, 0))     # cut face down
        for turned in (want, affinity.rotate(want, 90, origin=(0, 0))):
            flipped = affinity.scale(turned, 1, -1, origin=(0, 0))
            bw = flipped.bounds
            moved = affinity.translate(flipped, b[0] - bw[0], b[1] - bw[1])
            d = region.symmetric_difference(moved).area
            if best is None or d < best[0]:
                best = (d, moved)
        d, moved = best
        assert d < 0.01 * want.area, pid
        # within the kerf: OCCT's arc joins and shapely's round buffer differ in the corners
        assert region.hausdorff_distance(moved) < o.kerf, pid


def _bulge_ring(pts):
    """Points of a closed polyline whose bulges are exact arcs."""
    ring = []
    for i, (x, y, b) in enumerate(pts):
        ring.append((x, y))
        if b:
            x1, y1 = pts[(i + 1) % len(pts)][:2]
            sweep = 4 * math.atan(b)                   # signed, counter-clockwise > 0
            chord = math.hypot(x1 - x, y1 - y)
            r = chord / (2 * math.sin(abs(sweep) / 2))
            mx, my = (x + x1) / 2, (y + y1) / 2
            h = r * math.cos(sweep / 2) * (1 if b > 0 else -1)   # centre left of the chord for b > 0
            ux, uy = (x1 - x) / chord, (y1 - y) / chord
            cx, cy = mx - uy * h, my + ux * h
            a0 = math.atan2(y - cy, x - cx)
            n = max(8, int(abs(sweep) * 200))
            ring += [(cx + r * math.cos(a0 + sweep * k / n), cy + r * math.sin(a0 + sweep * k / n))
                     for k in range(1, n)]
    return ring


def _dxf_regions(path):
    doc = ezdxf.readfile(path)
    msp = doc.modelspace()
    rings = []
    chain = []
    for e in msp:
        if e.dxf.layer != "CUT":
            continue
        t = e.dxftype()
        if t == "LWPOLYLINE" and e.closed:
            rings.append(_bulge_ring(list(e.get_points("xyb"))))
        elif t == "CIRCLE":
            c = e.dxf.center
            rings.append(list(Point(c[0], c[1]).buffer(e.dxf.radius, quad_segs=64).exterior.coords))
        elif t in ("LINE", "ARC"):
            chain.append(e)
    # LINE/ARC loops: walk endpoints
    segs = []
    for e in chain:
        if e.dxftype() == "LINE":
            segs.append([tuple(e.dxf.start)[:2], tuple(e.dxf.end)[:2]])
        else:
            c, r = e.dxf.center, e.dxf.radius
            a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
            if a1 <= a0:
                a1 += 2 * math.pi
            segs.append([(c[0] + r * math.cos(a0 + (a1 - a0) * i / 32), c[1] + r * math.sin(a0 + (a1 - a0) * i / 32))
                         for i in range(33)])
    key = lambda p: (round(p[0], 4), round(p[1], 4))
    while segs:
        ring = segs.pop(0)
        while key(ring[-1]) != key(ring[0]):
            for i, s in enumerate(segs):
                if key(s[0]) == key(ring[-1]):
                    ring += s[1:]
                    segs.pop(i)
                    break
                if key(s[-1]) == key(ring[-1]):
                    ring += list(reversed(s))[1:]
                    segs.pop(i)
                    break
            else:
                raise AssertionError("open contour in the DXF")
        rings.append(ring)
    return doc, even_odd(rings)


def test_dxf_reads_back_to_the_cut_parts(built):
    plan, mold, o, res = built
    doc, region = _dxf_regions(os.path.join(res.out_dir, "laser/sheet_01.dxf"))
    assert {"CUT", "ENGRAVE"} <= {l.dxf.name for l in doc.layers}
    assert doc.units == ezdxf.units.MM
    want = sum(p.profile.geom.buffer(o.kerf / 2, join_style=1, quad_segs=16).area for p in mold.laser_parts())
    assert region.area == pytest.approx(want, rel=2e-3)
    assert any(e.dxf.layer == "ENGRAVE" for e in doc.modelspace())


def test_outputs_are_byte_identical_across_builds(tmp_path):
    plan, lay = hand_plan()
    o = Options()
    digests = []
    for name in ("a", "b"):
        m = P.make_parts(*hand_plan(), o)
        res = outputs.write_outputs(m, plan, o, tmp_path / name, step=False)
        digests.append({f: open(os.path.join(res.out_dir, f), "rb").read() for f in res.files
                        if f.endswith((".svg", ".dxf", ".json", ".html"))})
    assert digests[0].keys() == digests[1].keys()
    for f in digests[0]:
        assert digests[0][f] == digests[1][f], f
    text = digests[0]["laser/sheet_01.dxf"].decode()
    import datetime
    assert "2000-01-01" in text and str(datetime.date.today().year) not in text   # no time stamp


def test_exact_circle_gives_dxf_circle_and_svg_circle(tmp_path):
    plan, lay = circle_plan()
    o = Options(kerf=0.2)
    mold = P.make_parts(plan, lay, o)
    res = outputs.write_outputs(mold, plan, o, tmp_path / "c", step=False)
    doc = ezdxf.readfile(os.path.join(res.out_dir, "laser/sheet_01.dxf"))
    circles = [e for e in doc.modelspace() if e.dxftype() == "CIRCLE" and e.dxf.layer == "CUT"]
    assert any(abs(c.dxf.radius - 5.9) < 1e-6 for c in circles)     # hole r=6 shrunk by kerf/2
    root = ET.parse(os.path.join(res.out_dir, "laser/sheet_01.svg")).getroot()
    assert any(abs(float(c.get("r")) - 5.9) < 1e-6 for c in root.iter(SVGNS + "circle"))
    # the straight outline grows by kerf/2 with sharp (mitred) corners: four
    # lines and the key's corner cut, no arcs
    outline = nesting.part_paths(mold.part("S00"), o.kerf).cut[-1]
    assert [s[0] for s in outline] == ["line"] * 5
    xs = sorted(s[1][0] for s in outline)
    assert (xs[0], xs[-1]) == (pytest.approx(-20.1, abs=1e-9), pytest.approx(20.1, abs=1e-9))


def _d_shape_part():
    """A laser part whose outline is a 20 mm wide half disc: a straight
    edge and an exact arc, so the kerf offset goes through OCCT."""
    from types import SimpleNamespace
    from StackMold.core.fabrication.parts import Profile
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire, BRepBuilderAPI_MakeFace
    from OCP.GC import GC_MakeArcOfCircle
    from OCP.gp import gp_Pnt
    a, m, b = gp_Pnt(-10, 0, 0), gp_Pnt(0, 10, 0), gp_Pnt(10, 0, 0)
    arc = BRepBuilderAPI_MakeEdge(GC_MakeArcOfCircle(b, m, a).Value()).Edge()
    line = BRepBuilderAPI_MakeEdge(a, b).Edge()
    face = BRepBuilderAPI_MakeFace(BRepBuilderAPI_MakeWire(arc, line).Wire(), True).Face()
    geom = Point(0, 0).buffer(10, quad_segs=256).intersection(Polygon([(-11, 0), (11, 0), (11, 11), (-11, 11)]))
    prof = Profile(geom, face)
    return SimpleNamespace(id="D1", label="D1", profile=prof)


def test_arcs_stay_arcs_in_svg_and_dxf(tmp_path):
    from StackMold.core.fabrication import dxf as DXF
    part = _d_shape_part()
    kerf = 0.2
    paths = nesting.part_paths(part, kerf)
    segs = [s for lp in paths.cut for s in lp]
    assert any(s[0] == "arc" and abs(s[2] - 10.1) < 1e-6 for s in segs)
    st = nesting.nest([part], kerf, (100.0, 100.0), 3.0)[0]
    want = math.pi * 10.1 ** 2 / 2 + 20.0 * 0.1 + math.pi * 0.1 ** 2 / 2   # half disc grown by kerf/2
    # DXF: one closed polyline with exact bulges, no loose LINE/ARC entities
    f = tmp_path / "d.dxf"
    f.write_text(DXF.stock_dxf(st))
    doc, region = _dxf_regions(str(f))
    kinds = [e.dxftype() for e in doc.modelspace() if e.dxf.layer == "CUT"]
    assert kinds == ["LWPOLYLINE"]
    assert region.area == pytest.approx(want, rel=1e-4)
    pl = [e for e in doc.modelspace() if e.dxftype() == "LWPOLYLINE"][0]
    assert any(abs(b) > 0.5 for *_, b in pl.get_points("xyb"))
    # SVG: the arc is an arc command
    root = ET.fromstring(SVG.stock_svg(st, Options().laser_preset))
    assert any(" A " in (p.get("d") or "") for p in root.iter(SVGNS + "path"))


def test_a_failed_build_keeps_the_previous_outputs(tmp_path, monkeypatch):
    plan, lay = hand_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    out = tmp_path / "mold"
    outputs.write_outputs(mold, plan, o, out, step=False)
    before = {f: (out / f).read_bytes() for f in ("report.json", "laser/sheet_01.svg")}

    def broken(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(manual, "manual_html", broken)
    with pytest.raises(RuntimeError):
        outputs.write_outputs(mold, plan, o.with_(kerf=0.3), out, step=False)
    for f, data in before.items():
        assert (out / f).read_bytes() == data
    assert sorted(os.listdir(tmp_path)) == ["mold"]


def test_report_counts_and_amounts(built):
    plan, mold, o, res = built
    rep = json.load(open(os.path.join(res.out_dir, "report.json")))
    assert rep == res.report
    c = rep["counts"]
    assert (c["sheets"], c["props"], c["casts"], c["cures"]) == (4, 2, 3, 3)
    assert rep["laser"]["stock_sheets"] == 1
    assert rep["laser"]["cut_length_mm"] > 0 and rep["laser"]["estimated_minutes"] > 0
    # cast 1 is e0: 20 x 10 mm x 3 mm = 0.6 ml, mixed with the spillage allowance
    c1 = rep["casts"][0]
    assert c1["elements"] == ["e0"] and c1["volume_ml"] == pytest.approx(0.6)
    assert c1["mix_ml"] == pytest.approx(0.6 * (1 + o.spillage), abs=1e-3)
    dens = plan.instance.materials["resin_black"].density_g_per_ml
    assert c1["mix_g"] == pytest.approx(0.6 * (1 + o.spillage) * dens, abs=1e-3)
    assert rep["time"]["cure_minutes"] == 720
    assert rep["time"]["total_minutes"] == pytest.approx(
        rep["time"]["laser_minutes"] + rep["time"]["bench_minutes"] + rep["time"]["cure_minutes"], abs=0.01)


def test_step_file_is_byte_identical_across_builds(built, tmp_path):
    from StackMold.core.occ import export
    plan, mold, o, res = built
    export.write_step([(p.id, p.shape, p.color) for p in mold.parts], tmp_path / "again.step")
    first = open(os.path.join(res.out_dir, "mold.step"), "rb").read()
    assert_same_bytes(first, (tmp_path / "again.step").read_bytes())
    assert b"2000-01-01T00:00:00" in first[:600]


def test_step_writes_in_one_process_agree(built, tmp_path):
    """FreeCAD exports in-process, again and again: each write must give the same bytes."""
    from StackMold.core.occ import export
    plan, mold, o, res = built
    items = [(p.id, p.shape, p.color) for p in mold.parts]
    export.write_step(items, tmp_path / "one.step")
    export.write_step(items, tmp_path / "two.step")
    assert_same_bytes((tmp_path / "one.step").read_bytes(), (tmp_path / "two.step").read_bytes())


def test_step_names_every_part(built):
    plan, mold, o, res = built
    text = open(os.path.join(res.out_dir, "mold.step"), encoding="latin-1").read()
    for p in mold.parts:
        assert f"PRODUCT('{p.id}'" in text, p.id


def test_nesting_uses_few_stock_sheets_and_never_overlaps():
    plan, lay = hand_plan()
    mold = P.make_parts(plan, lay, Options())
    stocks = nesting.nest(mold.laser_parts(), 0.1, (120.0, 80.0), 3.0)
    assert len(stocks) >= 2
    placed = [pl.part_id for st in stocks for pl in st.placements]
    assert sorted(placed) == sorted(p.id for p in mold.laser_parts())
    from shapely.geometry import box
    for st in stocks:
        boxes = [box(p.x, p.y, p.x + p.width, p.y + p.height) for p in st.placements]
        for b in boxes:
            assert b.bounds[0] >= 3.0 - 1e-9 and b.bounds[2] <= 117.0 + 1e-9
            assert b.bounds[1] >= 3.0 - 1e-9 and b.bounds[3] <= 77.0 + 1e-9
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                assert boxes[i].intersection(boxes[j]).area < 1e-9
        # each part's paths lie in its box
        for pl in st.placements:
            pts = [s[1] for lp in st.paths[pl.part_id].cut for s in lp if s[0] == "line"]
            for x, y in pts:
                assert pl.x - 1e-6 <= x <= pl.x + pl.width + 1e-6 and pl.y - 1e-6 <= y <= pl.y + pl.height + 1e-6
    with pytest.raises(ParameterError) as exc:
        nesting.nest(mold.laser_parts(), 0.1, (30.0, 30.0), 3.0)
    assert "bed" in exc.value.fix


def test_presets():
    assert SVG.preset("epilog")["stroke"] == pytest.approx(0.0254)
    assert SVG.preset("glowforge")["cut"] != SVG.preset("glowforge")["engrave"]
    with pytest.raises(ParameterError):
        SVG.preset("nope")


def test_unknown_preset_fails_before_writing(tmp_path):
    plan, lay = hand_plan()
    o = Options(laser_preset="nope")
    mold = P.make_parts(plan, lay, o)
    with pytest.raises(ParameterError):
        outputs.write_outputs(mold, plan, o, tmp_path / "x", step=False)
    assert not (tmp_path / "x").exists()
    assert os.listdir(tmp_path) == []


def test_fixtures_are_printed(tmp_path):
    from test_fabrication import _block_with_component
    plan, lay = _block_with_component()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    res = outputs.write_outputs(mold, plan, o, tmp_path / "f", step=False)
    assert "print/F_led1.stl" in res.files
    assert os.path.getsize(os.path.join(res.out_dir, "print/F_led1.stl")) > 84
    html = open(os.path.join(res.out_dir, "manual/index.html")).read()
    assert "F-led1" in html


def test_step_reads_back_to_valid_solids_of_the_same_volume(built):
    from OCP.STEPControl import STEPControl_Reader
    from OCP.IFSelect import IFSelect_RetDone
    from StackMold.core.occ import solids as S
    plan, mold, o, res = built
    r = STEPControl_Reader()
    assert r.ReadFile(os.path.join(res.out_dir, "mold.step")) == IFSelect_RetDone
    r.TransferRoots()
    solids = S.solids_of(r.OneShape())
    assert len(solids) == len(mold.parts)
    assert all(S.is_valid(s) for s in solids)
    assert sum(S.volume(s) for s in solids) == pytest.approx(sum(S.volume(p.shape) for p in mold.parts), rel=1e-6)


def test_a_failing_step_writer_fails_the_build_and_keeps_the_previous_outputs(tmp_path, monkeypatch):
    from StackMold.core.occ import export
    plan, lay = hand_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    out = tmp_path / "mold"
    outputs.write_outputs(mold, plan, o, out, step=False)
    before = (out / "report.json").read_bytes()

    def broken(*a, **k):
        raise OSError("no space left for mold.step")
    monkeypatch.setattr(export, "write_step", broken)
    with pytest.raises((OSError, RuntimeError), match="no space left for mold.step"):
        outputs.write_outputs(mold, plan, o, out)
    assert (out / "report.json").read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["mold"]


_WRITE_IN_A_FRESH_PROCESS = """
import sys
sys.path.insert(0, sys.argv[2])
from test_fabrication import hand_plan
from StackMold.core.pipeline import Options
from StackMold.core.fabrication import parts as P, outputs
plan, lay = hand_plan()
o = Options()
outputs.write_outputs(P.make_parts(plan, lay, o), plan, o, sys.argv[1])
"""


def test_outputs_are_byte_identical_across_processes(tmp_path):
    """Hash seeds and memory addresses change from run to run: neither the
    DXF classes nor the STEP colour styles may follow them."""
    import subprocess
    import sys
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(here))
    digests = []
    for seed in ("1", "2"):
        out = tmp_path / seed
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=os.pathsep.join([root, here]))
        subprocess.run([sys.executable, "-c", _WRITE_IN_A_FRESH_PROCESS, str(out), here],
                       check=True, env=env, cwd=root)
        digests.append({f: (out / f).read_bytes() for f in ("laser/sheet_01.dxf", "mold.step", "report.json")})
    for f in digests[0]:
        assert digests[0][f] == digests[1][f], f
