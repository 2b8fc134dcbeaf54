"""Bad inputs, one table: every case runs the real `stackmold` command in a
child process with a time and memory limit and must end in a clear answer:
no traceback, exit 2 with a message naming the cause for refusals, exit 0
for valid inputs (with the warnings listed), and no file outside the output
folder touched."""

import json
import os
import resource
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from meshes import box, write_stl

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TIME_LIMIT = 120            # s per case: generous for a loaded 2-core machine; a hang is far longer
MEMORY_LIMIT = 3 << 30      # bytes of address space per case


def _limits():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run(argv, cwd):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "StackMold", *argv], cwd=cwd, capture_output=True, text=True,
                          timeout=TIME_LIMIT, preexec_fn=_limits, env=env)


def _stl_ascii(path, V, F, upper=False, nan=False):
    lines = ["solid t"]
    for j, t in enumerate(F):
        lines += ["facet normal 0 0 0", "outer loop"]
        for i in t:
            x, y, z = V[i]
            if nan and j == 0:
                x = float("nan")
            lines.append(f"vertex {x} {y} {z}")
        lines += ["endloop", "endfacet"]
    lines.append("endsolid t")
    text = "\n".join(lines)
    path.write_text(text.upper() if upper else text)


def _obj(path, V, F):
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in V) + "".join(f"f {a+1} {b+1} {c+1}\n" for a, b, c in F))


def _3mf_components(path, V, F):
    verts = "".join(f'<vertex x="{x}" y="{y}" z="{z}"/>' for x, y, z in V)
    tris = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in F)
    model = ('<?xml version="1.0"?><model unit="millimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/'
             'core/2015/02"><resources><object id="1" type="model"><mesh><vertices>' + verts + '</vertices>'
             '<triangles>' + tris + '</triangles></mesh></object><object id="2" type="model"><components>'
             '<component objectid="1" transform="1 0 0 0 1 0 0 0 1 5 5 0"/></components></object></resources>'
             '<build><item objectid="2"/></build></model>')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("3D/3dmodel.model", model)


def _double_sided(path):
    V, F = box(0, 0, 0, 20, 20, 20)
    write_stl(path, V, np.vstack([F, F[:, ::-1]]))


def _materials(path, body):
    path.write_text(json.dumps(body))


def _plan_with(tmp, edit):
    """A valid plan of a built-in example, then `edit` applied to its JSON."""
    src = tmp / "ok.json"
    r = run(["plan", "--example", "four-layer-ab", "--json", str(src)], tmp)
    assert r.returncode == 0, r.stderr
    d = json.loads(src.read_text())
    edit(d)
    src.unlink()
    return d


def _set(path, value):
    def edit(d):
        x = d
        for k in path[:-1]:
            x = x[k]
        x[path[-1]] = value
    return edit


def _first_cast(key, value):
    def edit(d):
        next(s for s in d["steps"] if s["op"] == "cast")[key] = value
    return edit


def _shift_layer(d):
    d["layers"][2]["z0"] += 1.0
    d["layers"][2]["z1"] += 1.0


def _bound_above(d):
    d["summary"]["lower_bound_casts"] = d["summary"]["casts"] + 2
    d["summary"]["optimal"] = True


def _overlapping_elements(d):
    d["layers"][1]["elements"][1]["polygon"] = d["layers"][1]["elements"][0]["polygon"]
    d.pop("steps")
    d.pop("summary")


# name: (setup(tmp) -> argv, expected exit code, words the output must hold)
CASES = {
    # options
    "nan normal": (lambda t: ["plan", "--example", "figurine", "--component", "led5:0,0,44:nan,0,1"], 2,
                   ["normal", "not a finite number"]),
    "nan component point": (lambda t: ["plan", "--example", "figurine", "--component", "led5:nan,0,44:0,0,1"], 2,
                            ["point", "not a finite number"]),
    "two components at one point": (
        lambda t: ["plan", "--example", "figurine", "--component", "led5:0,0,44:0,0,1",
                   "--component", "led5:0,0,44:0,0,1"], 2, ["same point"]),
    "margin nan": (lambda t: ["plan", "--example", "figurine", "--margin", "nan"], 2, ["--margin", "finite"]),
    "time limit nan": (lambda t: ["plan", "--example", "figurine", "--time-limit", "nan"], 2, ["--time-limit"]),
    "bed inf": (lambda t: ["build", "--example", "figurine", "--bed", "infxinf", "--out", str(t / "o")], 2,
                ["bed", "finite"]),
    "thickness inf": (lambda t: ["plan", "--example", "figurine", "--thickness", "inf"], 2, ["--thickness"]),
    "brush depth inf": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--brush", "0:top:10:silicone_red:inf"],
                        2, ["depth", "finite"]),
    "brush huge range": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--brush",
                                    "0:0-999999999:silicone_red"], 2, ["more faces"]),
    "negative direction without =": (lambda t: ["plan", str(t / "box.stl") + ":resin_black",
                                                "--direction", "-1,0,0"], 0, ["layers of 3 mm"]),
    "tiny direction": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--direction", "1e-13,0,0"], 0,
                       ["layers of 3 mm"]),
    "component axis into the model": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--component",
                                                 "led5:15,15,30:0,0,-1"], 2, ["points into the model", "0,0,1"]),
    "brush that paints nothing": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--brush",
                                             "0:z>100:silicone_red"], 2, ["picks no triangles"]),
    "outlier vertex at 1e12": (lambda t: (write_stl(t / "far.stl", np.vstack([box(0, 0, 0, 30, 30, 30)[0], [[1e12, 0, 0]]]),
                                                    np.vstack([box(0, 0, 0, 30, 30, 30)[1], [[0, 1, 8]]])),
                                          ["plan", str(t / "far.stl") + ":resin_black"])[1], 2, ["not watertight"]),
    "plan --json names a folder": (lambda t: (os.mkdir(t / "o"), ["plan", str(t / "box.stl") + ":resin_black",
                                                                  "--json", str(t / "o")])[1], 2, ["is a folder"]),
    "plan --json in a missing folder": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--json",
                                                   str(t / "o" / "deep" / "plan.json")], 2, ["does not exist"]),
    "--out inside a read-only place": (lambda t: ["build", str(t / "box.stl") + ":resin_black", "--out", "/proc/o"],
                                       2, ["read-only"]),
    "--out overlong": (lambda t: ["build", str(t / "box.stl") + ":resin_black", "--out", str(t / ("x" * 300))],
                       2, ["more than the 255"]),
    # sizes: refused before the slow stages
    "huge cube with force": (lambda t: ["plan", str(t / "cube.stl") + ":resin_black", "--force"], 2,
                             ["GiB", "available"]),
    "thin sheets with force": (lambda t: ["plan", str(t / "box.stl") + ":resin_black", "--thickness", "0.001",
                                          "--force"], 2, ["GiB"]),
    "slab larger than the bed": (lambda t: ["build", str(t / "slab.stl") + ":resin_black", "--out", str(t / "o")],
                                 2, ["do not fit the laser bed"]),
    # files
    "fifo": (lambda t: (os.mkfifo(t / "pipe.stl"), ["plan", str(t / "pipe.stl") + ":resin_black"])[1], 2,
             ["named pipe"]),
    "symlink to /dev/zero": (lambda t: (os.symlink("/dev/zero", t / "zero.stl"),
                                        ["plan", str(t / "zero.stl") + ":resin_black"])[1], 2, ["device"]),
    "folder as model": (lambda t: (os.mkdir(t / "dir.stl"), ["plan", str(t / "dir.stl") + ":resin_black"])[1], 2,
                        ["folder"]),
    "ascii stl with a nan vertex": (lambda t: (_stl_ascii(t / "nan.stl", *box(0, 0, 0, 10, 10, 10), nan=True),
                                               ["plan", str(t / "nan.stl") + ":resin_black"])[1], 2,
                                    ["not finite"]),
    "upper-case ascii stl": (lambda t: (_stl_ascii(t / "up.stl", *box(0, 0, 0, 10, 10, 10), upper=True),
                                        ["plan", str(t / "up.stl") + ":resin_black"])[1], 0, ["layers of 3 mm"]),
    "obj named .stl": (lambda t: (_obj(t / "obj.stl", *box(0, 0, 0, 10, 10, 10)),
                                  ["plan", str(t / "obj.stl") + ":resin_black"])[1], 2, ["OBJ file", "rename"]),
    "3mf assembly of components": (lambda t: (_3mf_components(t / "a.3mf", *box(0, 0, 0, 10, 10, 10)),
                                              ["plan", str(t / "a.3mf") + ":resin_black"])[1], 0,
                                   ["layers of 3 mm"]),
    "double-sided mesh repaired": (lambda t: (_double_sided(t / "two.stl"),
                                              ["plan", str(t / "two.stl") + ":resin_black", "--repair"])[1], 0,
                                   ["kept one copy", "layers of 3 mm"]),
    "plate 26 % too thick": (lambda t: (write_stl(t / "plate.stl", *box(0, 0, 0, 50, 50, 4.76)),
                                        ["plan", str(t / "plate.stl") + ":resin_black"])[1], 0,
                             ["26% taller", "2.38 mm"]),
    # material files
    "materials nan and negatives": (
        lambda t: (_materials(t / "m.json", {"wx": {"kind": "wax", "color": "#ffffff", "density_g_per_ml": -1,
                                                    "cure_minutes": float("nan"), "dissolvable": "false"}}),
                   ["materials", "--materials", str(t / "m.json")])[1], 2,
        ["density_g_per_ml", "cure_minutes", "dissolvable", "true or false"]),
    "materials empty table": (lambda t: (_materials(t / "m.json", {"x": {}}),
                                         ["materials", "--materials", str(t / "m.json")])[1], 2,
                              ["'kind' is missing", "'cure_minutes' is missing"]),
    "materials huge number": (lambda t: ((t / "m.json").write_text('{"x": {"kind": "resin", "color": "#000000", '
                                                                   '"density_g_per_ml": 1e999, "cure_minutes": 5}}'),
                                         ["materials", "--materials", str(t / "m.json")])[1], 2,
                              ["density_g_per_ml"]),
    "materials typo": (lambda t: (_materials(t / "m.json", {"x": {"kind": "resin", "color": "#000000",
                                                                  "densty_g_per_ml": 1.1, "cure_minutes": 5}}),
                                  ["materials", "--materials", str(t / "m.json")])[1], 2,
                       ["unknown field 'densty_g_per_ml'"]),
    # plan files
    "verify: negative volume": (lambda t: ["verify", _write(t, _plan_with(t, _first_cast("volume_ml", -3.0)))], 1,
                                ["volume_ml"]),
    "verify: layer gap": (lambda t: ["verify", _write(t, _plan_with(t, _shift_layer))], 1, ["layer 2"]),
    "verify: bound above the plan": (lambda t: ["verify", _write(t, _plan_with(t, _bound_above))], 1,
                                     ["lower_bound_casts"]),
    "verify: thickness contradicts z": (lambda t: ["verify", _write(t, _plan_with(t, _set(["sheet_thickness"], 2.0)))],
                                        1, ["sheets are 2 mm thick"]),
    "plan refuses an invalid instance": (lambda t: ["plan", _write(t, _plan_with(t, _overlapping_elements))], 2,
                                         ["overlap"]),
    "build refuses an invalid instance": (lambda t: ["build", _write(t, _plan_with(t, _overlapping_elements)),
                                                     "--out", str(t / "o")], 2, ["overlap"]),
}


def _write(tmp, d):
    p = tmp / "case.json"
    p.write_text(json.dumps(d))
    return str(p)


@pytest.fixture
def scratch(tmp_path):
    write_stl(tmp_path / "box.stl", *box(0, 0, 0, 30, 30, 30))
    write_stl(tmp_path / "cube.stl", *box(0, 0, 0, 1e6, 1e6, 1e6))
    write_stl(tmp_path / "slab.stl", *box(0, 0, 0, 1e5, 1e5, 9))
    return tmp_path


def _snapshot(folder):
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in filenames + dirnames:
            p = os.path.join(dirpath, name)
            st = os.lstat(p)
            out[os.path.relpath(p, folder)] = (st.st_size, st.st_mtime_ns)
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_input(scratch, name):
    setup, code, words = CASES[name]
    argv = setup(scratch)
    before = _snapshot(scratch)
    r = run(argv, scratch)
    text = r.stdout + r.stderr
    assert "Traceback" not in text, text[-3000:]
    assert r.returncode == code, f"exit {r.returncode}, expected {code}:\n{text[-3000:]}"
    for w in words:
        assert w in text, f"{w!r} not in:\n{text[-3000:]}"
    after = _snapshot(scratch)
    changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
    outside = {k for k in changed if not (k == "o" or k.startswith("o" + os.sep)) and k != "case.json"}
    assert not outside, f"files outside the output folder touched: {sorted(outside)}"


def test_scale_applies_to_brep_parts(tmp_path):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.BRepTools import BRepTools
    BRepTools.Write_s(BRepPrimAPI_MakeBox(30.0, 30.0, 30.0).Shape(), str(tmp_path / "box.brep"))
    full = run(["plan", str(tmp_path / "box.brep") + ":resin_black"], tmp_path)
    half = run(["plan", str(tmp_path / "box.brep") + ":resin_black", "--scale", "0.5"], tmp_path)
    assert full.returncode == half.returncode == 0, full.stderr + half.stderr
    assert full.stdout.startswith("10 layers of 3 mm"), full.stdout[:200]
    assert half.stdout.startswith("5 layers of 3 mm"), half.stdout[:200]


# --- fuzz: the numeric options, in process (each run is milliseconds) --------

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from StackMold import cli

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-10**30, 10**30),
    st.sampled_from([0, -0.0, 1e-300, 1e300, 5e-324, 0.01, 3, 0.5, 600]),
)


def _main(argv):
    """cli.main's exit code; argparse refuses a value with exit 2 and its usage line."""
    import resource as _r
    soft, hard = _r.getrlimit(_r.RLIMIT_AS)
    _r.setrlimit(_r.RLIMIT_AS, (MEMORY_LIMIT * 2, hard))   # a blow-up fails the case, not the machine
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return exc.code
    finally:
        _r.setrlimit(_r.RLIMIT_AS, (soft, hard))


def _num(x):
    return repr(x) if isinstance(x, float) else str(x)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(flag=st.sampled_from(["--thickness", "--offset", "--margin", "--time-limit", "--scale"]), value=NUMBERS)
def test_fuzz_plan_number_options(capsys, flag, value):
    code = _main(["plan", "--example", "four-layer-ab", "--time-limit", "2", flag, _num(value)])
    out = capsys.readouterr()
    assert code in (0, 2), out
    if code == 2:
        assert "stackmold plan:" in out.err or "error:" in out.err


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(xyz=st.tuples(NUMBERS, NUMBERS, NUMBERS))
def test_fuzz_direction(capsys, xyz):
    code = _main(["plan", "--example", "four-layer-ab", "--direction", ",".join(_num(v) for v in xyz)])
    out = capsys.readouterr()
    assert code in (0, 2), out


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(flag=st.sampled_from(["--kerf", "--spacing", "--grid", "--vent", "--bed"]), value=NUMBERS, other=NUMBERS)
def test_fuzz_build_number_options(tmp_path_factory, capsys, flag, value, other):
    out_dir = tmp_path_factory.mktemp("fuzz") / "o"
    text = f"{_num(value)}x{_num(other)}" if flag == "--bed" else _num(value)
    code = _main(["build", "--example", "four-layer-ab", "--no-step", "--out", str(out_dir), flag, text])
    out = capsys.readouterr()
    assert code in (0, 2), out
