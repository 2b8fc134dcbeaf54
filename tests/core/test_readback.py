"""`stackmold verify DIR`: a build folder read back as the laser, the CAD
tool and the printer see it. Each test corrupts one file of a good build
and expects exit 1 naming the part."""

import os
import shutil
import struct

import pytest

from StackMold import cli
from StackMold.core import readback as RB
from StackMold.core.fabrication import parts as P, outputs
from StackMold.core.pipeline import Options
from test_fabrication import hand_plan


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    plan, lay = hand_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    out = tmp_path_factory.mktemp("readback") / "mold"
    outputs.write_outputs(mold, plan, o, out, all_stl=True)
    return str(out), mold


@pytest.fixture
def copy(good, tmp_path):
    src, mold = good
    dst = tmp_path / "mold"
    shutil.copytree(src, dst)
    return str(dst), mold


def _verify(folder, capsys):
    code = cli.main(["verify", folder])
    cap = capsys.readouterr()
    return code, cap.out + cap.err


def test_a_good_build_reads_back_clean(good, capsys):
    folder, mold = good
    code, text = _verify(folder, capsys)
    assert code == 0, text
    res = RB.check_build(folder)
    laser = mold.laser_parts()
    assert res.checked["laser_parts"] == len(laser)
    assert res.checked["step_parts"] == len(mold.parts)
    assert res.checked["stl_files"] > 0


def test_a_truncated_dxf_path_is_named(copy, capsys):
    import ezdxf
    from StackMold.core.fabrication.dxf import APPID
    folder, mold = copy
    prop = next(p for p in mold.parts if p.kind == "prop")
    path = os.path.join(folder, "laser", "sheet_01.dxf")
    doc = ezdxf.readfile(path)
    hit = None
    for e in doc.modelspace().query("LWPOLYLINE[layer=='CUT']"):
        if [v for _, v in e.get_xdata(APPID)][:1] == [prop.id] and len(e) > 2:
            hit = e
            break
    assert hit is not None
    pts = list(hit.get_points("xyb"))
    hit.set_points(pts[:2], format="xyb")       # the outline cut short: a sliver
    doc.saveas(path)
    code, text = _verify(folder, capsys)
    assert code == 1
    assert prop.id in text and "sheet_01.dxf" in text


def test_an_svg_path_left_open_is_named(copy, capsys):
    folder, mold = copy
    prop = next(p for p in mold.parts if p.kind == "prop")
    path = os.path.join(folder, "laser", "sheet_01.svg")
    text = open(path, encoding="utf-8").read()
    tag = f'<path id="{prop.id}" d="'
    i = text.index(tag) + len(tag)
    j = text.index('"', i)
    d = text[i:j]
    # keep the move and two lines, drop the rest and the close: an open path
    parts = d.split(" L ")
    text = text[:i] + " L ".join(parts[:3]) + text[j:]
    open(path, "w", encoding="utf-8").write(text)
    code, out = _verify(folder, capsys)
    assert code == 1
    assert prop.id in out and "not closed" in out


def test_a_step_part_without_its_colour_is_named(copy, capsys):
    from StackMold.core.occ import export as X
    folder, mold = copy
    victim = mold.parts[1]
    items = [(p.id, p.shape, None if p is victim else p.color) for p in mold.parts]
    X.write_step(items, os.path.join(folder, "mold.step"))
    code, out = _verify(folder, capsys)
    assert code == 1
    assert f"{victim.id} (mold.step): carries no colour" in out


def test_a_step_colour_reads_back_as_written(good):
    """The library's sRGB colour comes back unchanged (OCCT's RGB is linear)."""
    from StackMold.core.occ import export as X
    folder, mold = good
    got = {n: c for n, _, c in X.read_step_parts(os.path.join(folder, "mold.step"))}
    for p in mold.parts:
        assert got[p.id] == p.color.lower(), p.id


def test_an_open_stl_is_named(copy, capsys):
    folder, mold = copy
    stls = sorted(os.listdir(os.path.join(folder, "print")))
    name = stls[0]
    path = os.path.join(folder, "print", name)
    data = open(path, "rb").read()
    n = struct.unpack_from("<I", data, 80)[0]
    # drop the last triangle: a hole in the surface
    data = data[:80] + struct.pack("<I", n - 1) + data[84:84 + 50 * (n - 1)]
    open(path, "wb").write(data)
    code, out = _verify(folder, capsys)
    assert code == 1
    assert os.path.splitext(name)[0] in out and "not watertight" in out


def test_not_a_build_folder(tmp_path, capsys):
    code, out = _verify(str(tmp_path), capsys)
    assert code == 2 and "not a build folder" in out


def test_a_step_part_that_is_not_its_laser_part_is_named(copy, capsys):
    from StackMold.core.occ import export as X
    folder, mold = copy
    from StackMold.core.occ import solids as S
    sheet = next(p for p in mold.parts if p.kind == "sheet")
    block = S.box_solid(0, 0, 0, 10, 10, 3)          # a valid solid, but not the sheet
    items = [(p.id, block if p is sheet else p.shape, p.color) for p in mold.parts]
    X.write_step(items, os.path.join(folder, "mold.step"))
    code, out = _verify(folder, capsys)
    assert code == 1
    assert f"{sheet.id} (mold.step): is " in out and "the laser part" in out
