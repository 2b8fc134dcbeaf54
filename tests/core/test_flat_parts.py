"""Parts cut from mesh sections keep their straight-edged profile with round
vent holes as data (FlatFace); the exact face and solid are made from it
only when asked for. The laser files then need no OCCT, and what FreeCAD
or STEP gets is the same solid as before."""

import json
import math
import subprocess
import sys

import pytest

from StackMold.core import pipeline
from StackMold.core.fabrication import nesting
from StackMold.core.fabrication.parts import FlatFace, Profile
from StackMold.core.occ import solids as S

from meshes import box, write_stl  # tests/core is on sys.path


# a wide block under a narrow one, one pour: the block's top is covered by
# the sheet above, so that sheet and the one over it get a vent hole
BASE, TOP = box(0, 0, 0, 40, 40, 6), box(15, 15, 6, 25, 25, 12)


@pytest.fixture(scope="module")
def mold():
    o = pipeline.Options(sheet_thickness=3.0)
    models = pipeline.load_parts([pipeline.PartSpec(BASE, "resin_white", "base"),
                                  pipeline.PartSpec(TOP, "resin_white", "top")], o)
    layered = pipeline.make_instance(models, options=o)
    plan = pipeline.plan(layered.instance, o)
    return pipeline.make_parts(plan, layered, o), o


def test_mesh_parts_are_flat_with_round_vents(mold):
    m, _ = mold
    assert m.vents and all("blocked_by" not in v for v in m.vents)
    laser = m.laser_parts()
    assert laser and all(p.profile.flat is not None for p in laser)
    vented = [p for p in m.by_kind("sheet") if any(cs for _, cs in p.profile.flat.pieces)]
    assert len(vented) == 2
    for p in vented:
        # the block's corners lie over 10 mm (vent_spacing / 2) from the
        # opening above: a vent for each, all through both sheets
        circles = [c for _, cs in p.profile.flat.pieces for c in cs]
        assert len(circles) == len(m.vents) >= 1
        assert all(r == pytest.approx(m.vents[0]["diameter"] / 2) for x, y, r in circles)


def test_flat_solids_are_the_exact_prisms(mold):
    m, o = mold
    for p in m.by_kind("sheet", "prop"):
        assert S.is_closed_solid(p.shape), p.id
        assert S.volume(p.shape) == pytest.approx(p.profile.flat.area * p.profile.thickness, rel=1e-9), p.id
        # the vent is a true circle in the solid's face
        if any(cs for _, cs in p.profile.flat.pieces):
            assert any(seg[0] == "circle" for loop in S.face_loops(p.profile.face) for seg in loop)
    for p in m.by_kind("bracket", "box_base", "box_wall"):
        assert S.is_closed_solid(p.shape), p.id
        assert S.volume(p.shape) == pytest.approx(p.profile.geom.area * p.profile.thickness, rel=1e-6), p.id


def test_flat_and_face_give_the_same_laser_paths(mold):
    m, o = mold
    for p in m.laser_parts():
        a = nesting.part_paths(p, o.kerf)
        via_face = type("Part", (), {"profile": Profile(p.profile.geom, p.profile.face, p.profile.engrave,
                                                        p.profile.perforate, p.profile.thickness)})
        b = nesting.part_paths(via_face, o.kerf)
        assert len(a.cut) == len(b.cut), p.id
        areas = sorted(abs(nesting._loop_area(lp)) for lp in a.cut)
        assert areas == pytest.approx(sorted(abs(nesting._loop_area(lp)) for lp in b.cut), rel=1e-9), p.id
        assert sum(s[0] == "circle" for lp in a.cut for s in lp) == \
            sum(s[0] == "circle" for lp in b.cut for s in lp), p.id


def test_flat_face_area_counts_round_holes():
    from shapely.geometry import box as sbox
    f = FlatFace.of(sbox(0, 0, 10, 10), [(5, 5, 1)])
    assert f.area == pytest.approx(100 - math.pi)
    assert S.area(f.face()) == pytest.approx(100 - math.pi, rel=1e-12)


def test_laser_build_from_a_mesh_never_loads_occt(tmp_path):
    write_stl(tmp_path / "base.stl", *BASE)
    write_stl(tmp_path / "top.stl", *TOP)
    out = tmp_path / "mold"
    code = ("import sys, json; from StackMold import cli; "
            f"rc = cli.main(['build', {str(tmp_path / 'base.stl') + ':resin_white'!r}, "
            f"{str(tmp_path / 'top.stl') + ':resin_white'!r}, '--thickness', '3', '--no-step', "
            f"'--out', {str(out)!r}]); "
            "print(json.dumps({'rc': rc, 'ocp': sorted(m for m in sys.modules if m.split('.')[0] == 'OCP')}))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got == {"rc": 0, "ocp": []}
    svg = (out / "laser" / "sheet_01.svg").read_text()
    # every vent (rule 3 puts one within 10 mm of every ceiling point) a true
    # circle in both sheets it crosses
    vents = json.loads((out / "report.json").read_text())["counts"]["vents"]
    assert vents >= 1 and svg.count("<circle") == 2 * vents
    assert (out / "laser" / "sheet_01.dxf").is_file() and (out / "manual" / "index.html").is_file()
