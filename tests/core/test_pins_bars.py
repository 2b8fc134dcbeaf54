"""Pins and hold-down bars in the files (castability rule 5): each pin is a
steel cylinder in the STEP, each bar a pin hangs from is cut with the
sheets, labelled, in the catalog and the manual, and `stackmold verify
DIR` reads both back."""

import json
import os
import shutil

import pytest
from shapely import wkt
from shapely.geometry import Point, box

from StackMold import cli
from StackMold.core import planner, readback as RB
from StackMold.core.fabrication import parts as P, outputs
from StackMold.core.materials import DEFAULT
from StackMold.core.model import Element, Instance, Layer, Layered
from StackMold.core.occ import export
from StackMold.core.pipeline import Options

A, T = "resin_black", 3.0


def _blind_hole_plan():
    # a blind hole from the top: the discs of sheets 2 and 3 stand in the
    # resin around them on the block's layer 1, held by a pin from a bar
    hole = Point(15, 10).buffer(4, 32)
    layers = [Layer(k, k * T, (k + 1) * T,
                    [Element(f"b{k}", k, A, box(0, 0, 30, 20) if k < 2 else box(0, 0, 30, 20).difference(hole))])
              for k in range(4)]
    inst = Instance(T, box(-15, -15, 45, 35), {A: DEFAULT[A]}, layers)
    plan = planner.plan(inst, 2.0)
    assert [p["anchor"] for p in inst.extra["pins"]] == ["bar"]
    return plan, Layered(inst)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    plan, lay = _blind_hole_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    out = tmp_path_factory.mktemp("pins") / "mold"
    outputs.write_outputs(mold, plan, o, out)
    return str(out), mold, plan


@pytest.fixture
def copy(built, tmp_path):
    src, mold, plan = built
    dst = tmp_path / "mold"
    shutil.copytree(src, dst)
    return str(dst), mold


def _verify(folder, capsys):
    code = cli.main(["verify", folder])
    cap = capsys.readouterr()
    return code, cap.out + cap.err


def test_the_bar_is_a_laser_part_resting_on_the_frame(built):
    folder, mold, plan = built
    (pin,) = plan.instance.extra["pins"]
    (bar,) = mold.by_kind("bar")
    assert bar.laser and bar.label == "BAR1" and bar.layer == 3
    # the plan's strip less the pin's hole, out to the outline of the sheets
    want = wkt.loads(pin["bar"]).difference(Point(*pin["xy"]).buffer(1.0, 32))
    assert bar.profile.geom.symmetric_difference(want).area < 0.05
    assert bar.profile.geom.distance(plan.instance.outline.exterior) < 1e-6
    assert bar.extra["rests_mm2"] >= 64.0            # a bar-width square on the sheet's frame
    # on top of the top sheet of its cast, stock thick
    b = export_bbox(bar.shape)
    assert b[2] == pytest.approx(plan.instance.layers[3].z1) and b[5] - b[2] == pytest.approx(T)
    # labelled, in the laser files, the catalog and the pin's step of the manual
    for ext in ("svg", "dxf"):
        assert any(bar.id in open(os.path.join(folder, "laser", f), encoding="utf-8").read()
                   for f in os.listdir(os.path.join(folder, "laser")) if f.endswith(ext))
    assert "BAR1" in open(os.path.join(folder, "small_parts.svg"), encoding="utf-8").read()
    html = open(os.path.join(folder, "manual", "index.html"), encoding="utf-8").read()
    step = html[html.index("Place pin pin_1"):]
    step = step[:step.index("</section>")]
    assert "hold-down bar <b>BAR1</b>" in step and "weigh it down" in step


def export_bbox(shape):
    from StackMold.core.occ import solids as S
    return S.bbox(shape)


def test_pins_are_steel_cylinders_in_the_step(built):
    folder, mold, plan = built
    (pin,) = plan.instance.extra["pins"]
    got = {name: (shape, color) for name, shape, color in export.read_step_parts(os.path.join(folder, "mold.step"))}
    shape, color = got["PIN_1"]
    assert color.lower() == P.KIND_COLORS["pin"]
    from StackMold.core.occ import solids as S
    b = S.bbox(shape)
    assert b[5] - b[2] == pytest.approx(pin["length"], abs=1e-3)
    # through the bar, flush with its top
    assert b[5] == pytest.approx(plan.instance.layers[3].z1 + T, abs=1e-3)
    assert 0.5 * (b[0] + b[3]) == pytest.approx(pin["xy"][0], abs=1e-3)
    assert "BAR_1" in got


def test_a_good_build_with_a_pin_and_a_bar_reads_back_clean(built, capsys):
    folder, mold, plan = built
    code, text = _verify(folder, capsys)
    assert code == 0, text


def test_a_bar_cut_other_than_the_plan_says_is_named(copy, capsys):
    folder, mold = copy
    path = os.path.join(folder, "plan.json")
    d = json.load(open(path, encoding="utf-8"))
    pins = d.get("pins") or d["instance"].get("pins")
    # the plan's bar runs the other way: the cut one no longer matches it
    pins[0]["bar"] = box(-15, 6, 15, 14).wkt
    json.dump(d, open(path, "w", encoding="utf-8"))
    code, text = _verify(folder, capsys)
    assert code == 1 and "BAR_1" in text and "hold-down bar" in text


def test_a_pin_of_the_wrong_length_is_named(copy, capsys):
    folder, mold = copy
    path = os.path.join(folder, "report.json")
    d = json.load(open(path, encoding="utf-8"))
    rec = next(r for r in d["parts"] if r["id"] == "PIN_1")
    rec["length_mm"] = rec["length_mm"] + 3.0
    json.dump(d, open(path, "w", encoding="utf-8"))
    code, text = _verify(folder, capsys)
    assert code == 1 and "PIN_1" in text and "steel pin" in text


def test_a_pin_missing_from_the_build_is_named(copy, capsys):
    folder, mold = copy
    path = os.path.join(folder, "report.json")
    d = json.load(open(path, encoding="utf-8"))
    d["parts"] = [r for r in d["parts"] if r["id"] not in ("PIN_1", "BAR_1")]
    json.dump(d, open(path, "w", encoding="utf-8"))
    code, text = _verify(folder, capsys)
    assert code == 1 and "pin_1" in text
