"""The public models end to end (load_parts -> make_instance -> plan ->
verify -> make_parts -> laser files and manual) at 3 mm: each one gives a
complete, verified mold or a clear StackMoldError
naming the cause and a fix, never a traceback; with one material, a second
brushed on (a cap, or split by height), and a third on the small models.
Also brushes given on the command line as selectors."""

from pathlib import Path

import numpy as np
import pytest

from StackMold import cli
from StackMold.core import brushes, pipeline
from StackMold.core.errors import MeshError, ParameterError, StackMoldError
from StackMold.core.pipeline import Brush, Options, PartSpec

from public_models import MODELS  # tests/data/models; tests/core is on sys.path
pytestmark = pytest.mark.skipif(not MODELS.is_dir(), reason="shared models folder not present")

TIME_LIMIT = 3.0
UP = {"bunny.ply": (0.0, 1.0, 0.0)}     # the scan is Y-up
SMALL = ["teapot.stl", "multibody.stl", "20mm-xyz-cube.stl", "featuretype.STEP"]
ALL = ["20mm-xyz-cube.stl", "bunny.ply", "busted.STL", "featuretype.STEP", "multibody.stl", "soup.stl",
       "suzanne.ply", "teapot.stl"]


def extent(model):
    if model.kind == "mesh":
        return float(np.ptp(model.mesh.vertices, axis=0).max())
    from StackMold.core.occ import shapes
    lo, hi = shapes.bounds(model.shape)
    return float(max(np.asarray(hi) - np.asarray(lo)))


_LOADED = {}


def load(name):
    """(options, parts): repaired, and scaled to 100 mm when under 60 mm
    (mesh files carry no units). Loaded once per test run."""
    if name not in _LOADED:
        path = MODELS / name
        opts = Options(repair=True, time_limit=TIME_LIMIT, direction=UP.get(name, (0.0, 0.0, 1.0)))
        try:
            parts = pipeline.load_parts([PartSpec(str(path), "resin_black")], opts)
            if parts[0].kind == "mesh" and extent(parts[0]) < 60:
                opts = opts.with_(scale=100.0 / extent(parts[0]))
                parts = pipeline.load_parts([PartSpec(str(path), "resin_black")], opts)
            _LOADED[name] = (opts, parts)
        except StackMoldError as exc:
            _LOADED[name] = exc
    got = _LOADED[name]
    if isinstance(got, StackMoldError):
        raise got
    return got


def plan_of(name, paint):
    opts, parts = load(name)
    bs = [Brush(0, brushes.parse(sel), mat, 2.0) for sel, mat in paint]
    layered = pipeline.make_instance(parts, bs, (), opts)
    plan = pipeline.plan(layered.instance, opts)
    result = pipeline.verify(plan)
    assert result.ok, f"{name}: {result.reason}"
    s = plan.summary
    assert s["lower_bound_casts"] <= s["casts"]
    return layered, plan


def assert_clear(exc):
    """A user's error: cause and fix, no internals."""
    assert isinstance(exc, StackMoldError)
    assert exc.cause and exc.fix, str(exc)
    assert "Traceback" not in str(exc) and "object at 0x" not in str(exc)


def case(name, paint):
    try:
        return plan_of(name, paint)
    except StackMoldError as exc:
        assert_clear(exc)
        return exc


@pytest.mark.parametrize("name", ALL)
def test_one_and_two_materials(name, tmp_path):
    one = case(name, [])
    two = case(name, [("top:30", "silicone_red")])
    if name == "soup.stl":
        # Loose triangles are no solid: a clear refusal, whatever the options.
        assert isinstance(one, MeshError) and "soup" in str(one) and isinstance(two, MeshError)
        return
    for got in (one, two):
        assert not isinstance(got, StackMoldError), f"{name}: {got}"
    layered, plan = two
    mats = {e.material for l in layered.instance.layers for e in l.elements}
    assert {"resin_black", "silicone_red"} <= mats
    assert any("top:30" in w for w in layered.warnings)
    # and the whole mold: every sheet, prop, bracket and box panel on the
    # laser sheets, the manual and a plan that still verifies once written
    for got in (one, two):
        build(name, *got, tmp_path / ("one" if got is one else "two"))


def build(name, layered, plan, out):
    from StackMold.core import planfile
    opts, _ = load(name)
    mold = pipeline.make_parts(plan, layered, opts)
    res = pipeline.write_outputs(mold, plan, opts, str(out), step=False)
    counts = res.report["counts"]
    assert counts["sheets"] == len(layered.instance.layers) and counts["casts"] == plan.summary["casts"]
    assert counts["props"] == len({s["element"] for s in plan.steps if s["op"] == "insert_prop"})
    svgs = sorted(out.glob("laser/sheet_*.svg"))
    assert svgs and len(svgs) == len(sorted(out.glob("laser/sheet_*.dxf"))) == res.report["laser"]["stock_sheets"]
    placed = sum(s["parts"] for s in res.report["laser"]["per_sheet"])
    assert placed == len(mold.laser_parts())
    assert all('<g id="cut"' in p.read_text() for p in svgs)
    assert (out / "manual" / "index.html").stat().st_size > 1000
    assert pipeline.verify(planfile.read(str(out / "plan.json"))).ok


def test_split_by_a_plane_at_half_height():
    opts, parts = load("teapot.stl")
    lo, hi = parts[0].mesh.bounds
    layered, plan = plan_of("teapot.stl", [(f"z>{(hi[2] - lo[2]) / 2:.3f}", "resin_white")])
    inst = layered.instance
    lower = {e.material for l in inst.layers[:len(inst.layers) // 2 - 1] for e in l.elements}
    upper = {e.material for l in inst.layers[len(inst.layers) // 2 + 1:] for e in l.elements}
    assert "resin_white" not in lower and "resin_white" in upper


@pytest.mark.parametrize("name", SMALL)
def test_three_materials(name):
    layered, plan = plan_of(name, [("top:30", "silicone_red"), ("bottom:25", "silicone_blue")])
    mats = {e.material for l in layered.instance.layers for e in l.elements}
    assert {"resin_black", "silicone_red", "silicone_blue"} <= mats


def test_unrepaired_and_unscaled_models_say_what_to_do():
    # As given (no repair, no scale): each one plans, or says why not and what to do.
    for name in ALL:
        try:
            o = Options(time_limit=1.0, direction=UP.get(name, (0.0, 0.0, 1.0)))
            parts = pipeline.load_parts([PartSpec(str(MODELS / name), "resin_black")], o)
            assert pipeline.verify(pipeline.plan(pipeline.make_instance(parts, (), (), o).instance, o)).ok
        except StackMoldError as exc:
            assert_clear(exc)
    with pytest.raises(MeshError) as err:
        pipeline.load_parts([PartSpec(str(MODELS / "teapot.stl"), "resin_black")], Options())
    assert_clear(err.value)
    assert "open edges" in err.value.cause and "--repair" in err.value.fix
    # The bunny is stored in metres: the thickness error names the scale to use.
    o = Options(repair=True)
    parts = pipeline.load_parts([PartSpec(str(MODELS / "bunny.ply"), "resin_black")], o)
    with pytest.raises(ParameterError) as err:
        pipeline.make_instance(parts, (), (), o)
    assert_clear(err.value)
    assert "--scale" in err.value.fix


def test_cli_brush_selectors(capsys):
    f = str(MODELS / "teapot.stl")
    # brush selectors, not batches: the painted regions are below a batch (--min-batch 0)
    rc = cli.main(["plan", f"{f}:resin_black", "--repair", "--time-limit", "2", "--min-batch", "0",
                   "--brush", "0:top:30:silicone_red", "--brush", "0:normal:+x:60:silicone_blue:1.5"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "silicone_red" in out and "silicone_blue" in out
    # Flat faces lie between the mid-planes: such a brush says it paints nothing.
    rc = cli.main(["plan", f"{f}:resin_black", "--repair", "--brush", "0:normal:-z:1:silicone_blue"])
    out, err = capsys.readouterr()
    assert rc == 0 and "paints nothing" in out + err
    # A patch around a surface point halfway up (the mold frame: base at z = 0).
    _, parts = load("teapot.stl")
    V = parts[0].mesh.vertices
    p = V[np.argmin(np.abs(V[:, 2] - (V[:, 2].min() + V[:, 2].max()) / 2))] - [0, 0, V[:, 2].min()]
    near = "near:" + ",".join(f"{c:.3f}" for c in p) + ":8"
    rc = cli.main(["plan", f"{f}:resin_black", "--repair", "--brush", f"0:{near}:resin_white:3:chord",
                   "--brush", "0:z>20:silicone_red", "--time-limit", "2", "--min-batch", "0"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "resin_white" in out
    for bad, what in [("0:top:silicone_red", "where a number belongs"), ("0:normal:+z:silicone_red", "number"),
                      ("0:top:30", "PART:FACES:MATERIAL"), ("0:z>900:silicone_red", "picks no triangles"),
                      ("3:top:30:silicone_red", "there are 1 parts"), ("0:1-5:silicone_red:2:paint", "mode")]:
        rc = cli.main(["plan", f"{f}:resin_black", "--repair", "--brush", bad])
        out, err = capsys.readouterr()
        assert rc == 2 and what in err and "Traceback" not in err, (bad, err)
