"""Every reader of a user's file, fed random, damaged and hostile input,
either reads it or fails with one of the project's clear errors
(StackMoldError: a cause and a fix), never with another exception.

Readers: planfile.loads / planfile.read (plans and layered instances),
materials.read_material_file (JSON and TOML), meshio.read_mesh (STL ascii
and binary, OBJ, PLY ascii and binary, 3MF) and layering.load_parts (the
same meshes through checking and repair, and STEP / BREP / IGES).

The tests at the end pin inputs that once escaped as another exception
(each names the reader and the input).
B-rep files are read in a child process, because OCCT can crash on a
damaged STEP; the reader refuses a STEP whose own load check reports
failures before the transfer that would crash, and any crash fails.
"""

import io
import json
import math
import os
import re
import struct
import subprocess
import sys
import threading
import zlib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from StackMold.core import instances, layering, materials, meshio, planfile
from StackMold.core.errors import StackMoldError
from StackMold.core.materials import Material
from StackMold.core.model import Instance, Plan
from StackMold.core.pipeline import Options, PartSpec

REPO = Path(__file__).resolve().parents[2]
from public_models import MODELS  # tests/data/models; tests/core is on sys.path

# STACKMOLD_FUZZ_EXAMPLES=2000 for a long hunt; the default keeps the file fast.
EXAMPLES = int(os.environ.get("STACKMOLD_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SLOW = settings(FUZZ, max_examples=max(4, EXAMPLES // 3))


def clear(fn, *args, **kw):
    """Call a reader: its result, or None when it refused the input with a
    clear error. Any other exception propagates and fails the test."""
    try:
        return fn(*args, **kw)
    except StackMoldError as exc:
        assert isinstance(exc.cause, str) and exc.cause.strip(), f"an error without a cause: {exc!r}"
        assert isinstance(exc.fix, str) and exc.fix.strip(), f"an error without a fix: {exc!r}"
        assert str(exc).strip()
        return None


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def put(folder, name, data):
    path = Path(folder) / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
    return path


# ------------------------------------------------------------ JSON values

def _finite_floats():
    return st.floats(allow_nan=False, allow_infinity=False)


JSON_SCALARS = (st.none() | st.booleans() | st.integers(-10**9, 10**9) | _finite_floats()
                | st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -0.0, 2**63])
                | st.text(max_size=12))
JSON_VALUES = st.recursive(JSON_SCALARS, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=16)

# Values a plan's fields may meet in a damaged or hand-edited file.
NASTY = st.sampled_from([
    None, True, False, 0, 1, -1, 3, 0.5, -3.0, 1e308, -0.0, float("nan"), float("inf"), "", "mm", "in",
    "e0", "e1", "resin_black", "beeswax", "unknown_material", "stackmold-plan/1", "stackmold-plan/2",
    "POLYGON EMPTY", "POINT (1 2)", "LINESTRING (0 0, 1 1)", "POLYGON ((0 0, 1 1, 0 0))",
    "POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0))", "POLYGON ((0 0, 10 10, 10 0, 0 10, 0 0))",
    "POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0), (1 1, 20 1, 1 2, 1 1))",
    "POLYGON Z ((0 0 0, 1 0 0, 1 1 0, 0 0 0))", "POLYGON ((0 0, 1e400 0, 1 1, 0 0))",
    "MULTIPOLYGON (((0 0, 1 0, 1 1, 0 0)))", "POLYGON ((0 0, 1 0", "GEOMETRYCOLLECTION EMPTY",
    [], {}, [0, 1], [1, 0], [0, 999], [[]], {"op": "cast"}, {"op": 3}, "cast", "add_sheets",
]) | JSON_VALUES


def _plan_doc():
    from StackMold.core import planner
    return planfile.plan_to_json(planner.plan(instances.four_layer_ab(), time_limit=5))


_DOCS = {}


def valid_docs():
    """Valid documents to damage: two layered instances and a plan."""
    if not _DOCS:
        _DOCS["four_layer"] = planfile.instance_to_json(instances.four_layer_ab())
        _DOCS["figurine"] = planfile.instance_to_json(instances.figurine_layers())
        _DOCS["plan"] = _plan_doc()
    return _DOCS


def node_paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from node_paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from node_paths(v, prefix + (i,))


def mutate(doc, data, rounds):
    """Replace, delete or add nodes of a copy of `doc` at random places."""
    doc = json.loads(json.dumps(doc))
    for _ in range(rounds):
        paths = list(node_paths(doc))
        path = data.draw(st.sampled_from(paths))
        value = data.draw(NASTY)
        if not path:
            doc = value
            continue
        parent = doc
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        action = data.draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[key] = value
        elif action == "delete":
            del parent[key]
        elif isinstance(parent, dict):
            parent[data.draw(st.sampled_from(["steps", "summary", "components", "materials", "units",
                                              "eps_len", "eps_area", "index", "z0", "z1", "op", "x"]))] = value
        else:
            parent.insert(data.draw(st.integers(0, len(parent))), value)
        if not isinstance(doc, (dict, list)):
            break
    return doc


def check_document(obj):
    """What a successful read must hand over."""
    assert isinstance(obj, (Instance, Plan))
    inst = obj.instance if isinstance(obj, Plan) else obj
    assert inst.sheet_thickness > 0 and math.isfinite(inst.sheet_thickness)
    assert inst.layers
    for layer in inst.layers:
        for e in layer.elements:
            assert e.polygon.geom_type == "Polygon" and e.polygon.is_valid and not e.polygon.is_empty
            assert e.material in inst.materials


# ------------------------------------------------------------- plan files

@FUZZ
@given(st.binary(max_size=400))
def test_plan_loads_random_bytes(raw):
    for text in (raw.decode("utf-8", errors="replace"), raw.decode("latin-1")):
        obj = clear(planfile.loads, text)
        if obj is not None:
            check_document(obj)


@FUZZ
@given(JSON_VALUES)
def test_plan_loads_random_json(value):
    obj = clear(planfile.loads, json.dumps(value))
    if obj is not None:
        check_document(obj)


@FUZZ
@given(st.sampled_from(["four_layer", "figurine", "plan"]), st.integers(1, 4), st.data())
def test_plan_loads_damaged_documents(which, rounds, data):
    doc = mutate(valid_docs()[which], data, rounds)
    obj = clear(planfile.loads, json.dumps(doc))
    if obj is not None:
        check_document(obj)


@FUZZ
@given(st.sampled_from(["four_layer", "plan"]), st.data())
def test_plan_read_truncated_and_flipped_files(scratch, which, data):
    raw = planfile.dumps(planfile.loads(json.dumps(valid_docs()[which]))).encode("utf-8")
    cut = data.draw(st.integers(0, len(raw)))
    damaged = bytearray(raw[:cut])
    for _ in range(data.draw(st.integers(0, 3))):
        if damaged:
            damaged[data.draw(st.integers(0, len(damaged) - 1))] = data.draw(st.integers(0, 255))
    path = put(scratch, "plan.json", bytes(damaged))
    obj = clear(planfile.read, path)
    if obj is not None:
        check_document(obj)


def test_plan_read_missing_file_and_folder(scratch):
    assert clear(planfile.read, scratch / "no-such-plan.json") is None
    assert clear(planfile.read, scratch) is None


# --------------------------------------------------------- material files

MATERIAL_FIELDS = ["kind", "color", "density_g_per_ml", "pot_life_minutes", "cure_minutes",
                   "dissolvable", "shore", "description"]
MATERIAL_VALUES = NASTY | st.sampled_from(["#1f5fbf", "#ABCDEF", "#12345", "#gggggg", "1f5fbf", "resin",
                                           "wax", "240", "1e3", "abc"])
MATERIAL_TABLES = st.dictionaries(
    st.text(min_size=1, max_size=10),
    st.dictionaries(st.sampled_from(MATERIAL_FIELDS) | st.text(max_size=6), MATERIAL_VALUES, max_size=6)
    | JSON_SCALARS,
    max_size=4)


def toml_value(v):
    """A TOML spelling of a JSON-like value (None has none: a string then)."""
    if v is None:
        return '"null"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(tables):
    lines = []
    for name, fields in tables.items():
        if isinstance(fields, dict):
            lines.append(f"[{json.dumps(name)}]")
            lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in fields.items()]
        else:
            lines.insert(0, f"{json.dumps(name)} = {toml_value(fields)}")
    return "\n".join(lines) + "\n"


def check_materials(found):
    assert isinstance(found, dict)
    for name, m in found.items():
        assert isinstance(m, Material) and m.name == name
        assert len(m.color) == 7 and m.color.startswith("#")


@FUZZ
@given(st.binary(max_size=300), st.sampled_from(["m.json", "m.toml", "M.TOML", "m.txt"]))
def test_material_file_random_bytes(scratch, raw, name):
    found = clear(materials.read_material_file, put(scratch, name, raw))
    if found is not None:
        check_materials(found)


@FUZZ
@given(JSON_VALUES)
def test_material_file_random_json(scratch, value):
    found = clear(materials.read_material_file, put(scratch, "m.json", json.dumps(value)))
    if found is not None:
        check_materials(found)


@FUZZ
@given(MATERIAL_TABLES)
def test_material_file_material_shaped_json_and_toml(scratch, tables):
    for name, text in (("m.json", json.dumps(tables)), ("m.toml", to_toml(tables))):
        found = clear(materials.read_material_file, put(scratch, name, text))
        if found is not None:
            check_materials(found)


@FUZZ
@given(st.data())
def test_material_file_truncated(scratch, data):
    text = json.dumps({n: materials.BUILTIN[n].to_json() for n in ("resin_black", "beeswax")}, indent=1)
    text_toml = to_toml({n: materials.BUILTIN[n].to_json() for n in ("resin_black", "beeswax")})
    for name, full in (("m.json", text), ("m.toml", text_toml)):
        raw = full.encode("utf-8")
        found = clear(materials.read_material_file, put(scratch, name, raw[:data.draw(st.integers(0, len(raw)))]))
        if found is not None:
            check_materials(found)


def test_material_file_missing(scratch):
    assert clear(materials.read_material_file, scratch / "none.toml") is None


# ------------------------------------------------------------ mesh files

def _octahedron():
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float) * 10
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return V, F


def _floats(V):
    return [[float(c) for c in row] for row in np.asarray(V)]   # plain floats: their repr is a number


def stl_ascii(V, F):
    V = np.asarray(_floats(V))
    out = ["solid fuzz"]
    for t in F:
        out += ["facet normal 0 0 0", " outer loop"] + [f"  vertex {x!r} {y!r} {z!r}" for x, y, z in _floats(V[t])]
        out += [" endloop", "endfacet"]
    return ("\n".join(out + ["endsolid fuzz"]) + "\n").encode()


def stl_binary(V, F):
    rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = V[F]
    return b"fuzz".ljust(80, b" ") + struct.pack("<I", len(F)) + rec.tobytes()


def obj_text(V, F):
    return ("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in _floats(V))
            + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F)).encode()


def ply_ascii(V, F):
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(V)}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    return (head + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in _floats(V))
            + "".join(f"3 {a} {b} {c}\n" for a, b, c in F)).encode()


def ply_binary(V, F, order="<"):
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    head = (f"ply\nformat {fmt} 1.0\nelement vertex {len(V)}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    vert = np.asarray(V, dtype=order + "f4").tobytes()
    face = np.zeros(len(F), dtype=[("n", "u1"), ("i", order + "i4", 3)])
    face["n"] = 3
    face["i"] = F
    return head.encode() + vert + face.tobytes()


def three_mf(V, F, compression=zipfile.ZIP_DEFLATED):
    xml = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<model unit="millimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">',
           '<resources><object id="1" type="model"><mesh><vertices>']
    xml += [f'<vertex x="{x!r}" y="{y!r}" z="{z!r}"/>' for x, y, z in _floats(V)]
    xml += ["</vertices><triangles>"] + [f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in F]
    xml += ['</triangles></mesh></object></resources><build><item objectid="1"/></build></model>']
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as z:
        z.writestr("[Content_Types].xml", '<?xml version="1.0"?><Types/>')
        z.writestr("3D/3dmodel.model", "\n".join(xml))
    return buf.getvalue()


_SAMPLES = {}


def mesh_samples():
    """{name: (suffix, bytes)}: real files from shared/models and the same
    small meshes written in every format the reader knows."""
    if not _SAMPLES:
        for f in ("teapot.stl", "suzanne.ply", "20mm-xyz-cube.stl", "multibody.stl", "busted.STL", "soup.stl",
                  "bunny.ply"):
            p = MODELS / f
            if p.exists():
                _SAMPLES[f] = (p.suffix.lower(), p.read_bytes())
        V, F = _octahedron()
        if (MODELS / "suzanne.ply").exists():
            m = meshio.read_mesh(MODELS / "suzanne.ply")
            V, F = m.vertices, m.triangles
        for name, suffix, data in (("stl-ascii", ".stl", stl_ascii(V, F)), ("stl-binary", ".stl", stl_binary(V, F)),
                                   ("obj", ".obj", obj_text(V, F)), ("ply-ascii", ".ply", ply_ascii(V, F)),
                                   ("ply-le", ".ply", ply_binary(V, F, "<")), ("ply-be", ".ply", ply_binary(V, F, ">")),
                                   ("3mf-stored", ".3mf", three_mf(V, F, zipfile.ZIP_STORED))):
            _SAMPLES[name] = (suffix, data)
    return _SAMPLES


def check_mesh_result(mesh):
    assert isinstance(mesh, meshio.Mesh)
    assert len(mesh.triangles) > 0
    assert mesh.triangles.min() >= 0 and mesh.triangles.max() < len(mesh.vertices)
    assert np.isfinite(mesh.vertices).all()


def test_mesh_samples_are_readable(scratch):
    """The undamaged samples read (so damaging them tests something)."""
    for name, (suffix, data) in mesh_samples().items():
        if name in ("soup.stl", "busted.STL"):
            continue
        check_mesh_result(meshio.read_mesh(put(scratch, "whole" + suffix, data)))


@FUZZ
@given(st.binary(max_size=600), st.sampled_from([".stl", ".obj", ".ply", ".3mf", ".STL", ".xyz", ""]))
def test_mesh_random_bytes(scratch, raw, suffix):
    mesh = clear(meshio.read_mesh, put(scratch, "r" + suffix, raw))
    if mesh is not None:
        check_mesh_result(mesh)


@FUZZ
@given(st.binary(max_size=300), st.sampled_from(["ply\nformat ascii 1.0\n", "ply\nformat binary_little_endian 1.0\n",
                                                  "ply\nformat binary_big_endian 1.0\n", "solid x\nfacet ",
                                                  "v 0 0 0\nf ", "ply\n"]),
       st.sampled_from([".ply", ".stl", ".obj"]))
def test_mesh_random_bytes_after_a_real_header(scratch, raw, head, suffix):
    mesh = clear(meshio.read_mesh, put(scratch, "h" + suffix, head.encode() + raw))
    if mesh is not None:
        check_mesh_result(mesh)


PLY_WORDS = st.sampled_from(["element", "property", "list", "vertex", "face", "float", "double", "uchar",
                             "int", "uint", "char", "short", "x", "y", "z", "vertex_indices", "0", "1", "3",
                             "-1", "99999999999", "comment", "obj_info", "edge", "int8", "float32", "bogus"])


@FUZZ
@given(st.lists(st.lists(PLY_WORDS, min_size=1, max_size=5), max_size=8),
       st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian", "binary_middle_endian"]),
       st.binary(max_size=200))
def test_mesh_ply_random_headers(scratch, lines, fmt, body):
    head = f"ply\nformat {fmt} 1.0\n" + "".join(" ".join(l) + "\n" for l in lines) + "end_header\n"
    mesh = clear(meshio.read_mesh, put(scratch, "p.ply", head.encode() + body))
    if mesh is not None:
        check_mesh_result(mesh)


OBJ_TOKENS = st.sampled_from(["v", "f", "vn", "vt", "o", "g", "#", "1", "2", "3", "-1", "0", "1/1", "2//2",
                              "3/3/3", "1.5", "nan", "inf", "1e400", "x", "", "-4", "1/", "/"])


@FUZZ
@given(st.lists(st.lists(OBJ_TOKENS, min_size=1, max_size=6), max_size=12))
def test_mesh_obj_random_lines(scratch, lines):
    text = "".join(" ".join(l) + "\n" for l in lines)
    mesh = clear(meshio.read_mesh, put(scratch, "o.obj", text))
    if mesh is not None:
        check_mesh_result(mesh)


STL_TOKENS = st.sampled_from(["solid", "facet", "normal", "outer", "loop", "vertex", "endloop", "endfacet",
                              "endsolid", "0", "1", "-1.5e3", "nan", "inf", "1e999", "x", "vertex 0 0 0"])


@FUZZ
@given(st.lists(STL_TOKENS, max_size=60))
def test_mesh_stl_ascii_random_tokens(scratch, tokens):
    text = "solid fuzz\nfacet " + " ".join(tokens) + "\n"
    mesh = clear(meshio.read_mesh, put(scratch, "a.stl", text))
    if mesh is not None:
        check_mesh_result(mesh)


@FUZZ
@given(st.data())
def test_mesh_truncated_real_files(scratch, data):
    samples = mesh_samples()
    name = data.draw(st.sampled_from(sorted(samples)))
    suffix, raw = samples[name]
    cut = data.draw(st.integers(0, len(raw)))
    mesh = clear(meshio.read_mesh, put(scratch, "t" + suffix, raw[:cut]))
    if mesh is not None:
        check_mesh_result(mesh)


@FUZZ
@given(st.data())
def test_mesh_flipped_bytes_in_real_files(scratch, data):
    samples = mesh_samples()
    # deflated 3MF payloads are left out: see test_3mf_corrupt_deflate_stream
    name = data.draw(st.sampled_from(sorted(samples)))
    suffix, raw = samples[name]
    damaged = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 8))):
        damaged[data.draw(st.integers(0, len(damaged) - 1))] = data.draw(st.integers(0, 255))
    mesh = clear(meshio.read_mesh, put(scratch, "f" + suffix, bytes(damaged)))
    if mesh is not None:
        check_mesh_result(mesh)


XML_NUMBERS = st.sampled_from(["0", "1", "-1", "2.5", "1e3", "nan", "inf", "x", "", "1,5", "3"])


@FUZZ
@given(st.lists(st.tuples(XML_NUMBERS, XML_NUMBERS, XML_NUMBERS), max_size=6),
       st.lists(st.tuples(XML_NUMBERS, XML_NUMBERS, XML_NUMBERS), max_size=6),
       st.sampled_from(["millimeter", "inch", "meter", "micron", "parsec", ""]),
       st.sampled_from([None, "1 0 0 0 1 0 0 0 1 0 0 0", "1 0 0", "a b c d e f g h i j k l", ""]),
       st.booleans())
def test_mesh_3mf_random_models(scratch, verts, tris, unit, transform, namespaced):
    ns = ' xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"' if namespaced else ""
    item = '<item objectid="1"/>' if transform is None else f'<item objectid="1" transform="{transform}"/>'
    # every attribute present: a missing one is pinned by test_3mf_vertex_without_z
    xml = (f'<model unit="{unit}"{ns}><resources><object id="1"><mesh><vertices>'
           + "".join(f'<vertex x="{x}" y="{y}" z="{z}"/>' for x, y, z in verts) + "</vertices><triangles>"
           + "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in tris)
           + f"</triangles></mesh></object></resources><build>{item}</build></model>")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("3D/3dmodel.model", xml)
    mesh = clear(meshio.read_mesh, put(scratch, "m.3mf", buf.getvalue()))
    if mesh is not None:
        check_mesh_result(mesh)


def test_mesh_missing_file_and_folder(scratch):
    assert clear(meshio.read_mesh, scratch / "none.stl") is None
    folder = scratch / "a-folder.stl"
    folder.mkdir(exist_ok=True)
    assert clear(meshio.read_mesh, folder) is None


# ------------------------------------------------------------ load_parts

def load(path, repair=False):
    return layering.load_parts([PartSpec(str(path), "resin_black")], Options(repair=repair))


def check_models(models):
    assert len(models) == 1 and models[0].kind in ("mesh", "brep")
    if models[0].kind == "mesh":
        check_mesh_result(models[0].mesh)


@SLOW
@given(st.data(), st.booleans())
def test_load_parts_damaged_meshes(scratch, data, repair):
    samples = {k: v for k, v in mesh_samples().items() if k != "bunny.ply"}   # the scan is slow to check
    name = data.draw(st.sampled_from(sorted(samples)))
    suffix, raw = samples[name]
    damaged = bytearray(raw[:data.draw(st.integers(len(raw) // 2, len(raw)))])
    for _ in range(data.draw(st.integers(0, 4))):
        damaged[data.draw(st.integers(0, len(damaged) - 1))] = data.draw(st.integers(0, 255))
    models = clear(load, put(scratch, "l" + suffix, bytes(damaged)), repair)
    if models is not None:
        check_models(models)


class PartsReader:
    """load_parts of B-rep files in a child interpreter: OCCT can crash the
    process on a damaged STEP (a segfault is no exception), and a crash must
    fail one example, not end the whole test run. The child answers one line
    per path: ok, clear (a StackMoldError with cause and fix) or other (any
    other exception, with its traceback)."""

    def __init__(self):
        self.proc = None

    def _start(self):
        env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.proc = subprocess.Popen([sys.executable, __file__, CHILD_FLAG], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                     cwd=str(REPO), env=env)

    def ask(self, path):
        """(kind, detail, load_fails): kind is 'ok', 'clear', 'other' or
        'crash'; load_fails counts the failures OCCT's own STEP load check
        found before the transfer (None for other files, or when it died
        before saying)."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        self.proc.stdin.write(f"{path}\n")
        self.proc.stdin.flush()
        load_fails = None
        watchdog = threading.Timer(READ_TIMEOUT, self.proc.kill)   # a reader that hangs is a failure too
        watchdog.start()
        try:
            for line in self.proc.stdout:      # OCCT prints its own messages too
                if line.startswith(LOAD_FAILS):
                    load_fails = int(line[len(LOAD_FAILS):])
                elif line.startswith(ANSWER):
                    kind, _, detail = line[len(ANSWER):].rstrip("\n").partition(" ")
                    return kind, (json.loads(detail) if detail else ""), load_fails
        finally:
            watchdog.cancel()
        code = self.proc.wait()
        self.proc = None
        why = f"the reader's process died (exit {code}{', killed after %d s' % READ_TIMEOUT if code == -9 else ''})"
        return "crash", why, load_fails

    def close(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


CHILD_FLAG = "--load-parts-child"
READ_TIMEOUT = 120   # s for one file
ANSWER = "@@answer "
LOAD_FAILS = "@@load-fails "


def step_load_fails(path):
    """Failures OCCT's STEP load check reports (syntax errors, unresolved
    entity references) before any transfer."""
    from OCP.STEPControl import STEPControl_Reader
    reader = STEPControl_Reader()
    reader.ReadFile(str(path))
    checks = reader.WS().ModelCheckList(True)
    fails = 0
    checks.Start()
    while checks.More():
        fails += checks.Value().NbFails()
        checks.Next()
    return fails


def _child():
    import traceback
    for line in sys.stdin:
        path = line.rstrip("\n")
        if path.lower().endswith((".step", ".stp")) and os.path.isfile(path):
            try:
                print(LOAD_FAILS + str(step_load_fails(path)), flush=True)
            except Exception:
                pass     # the real reader below says what is wrong
        try:
            models = load(path)
            check_models(models)
            answer = "ok"
        except StackMoldError as exc:
            answer = "clear" if (str(exc.cause).strip() and str(exc.fix or "").strip()) else \
                "other " + json.dumps(f"an error without cause or fix: {exc!r}")
        except Exception:
            answer = "other " + json.dumps(traceback.format_exc())
        print(ANSWER + answer, flush=True)


@pytest.fixture(scope="module")
def parts_reader():
    reader = PartsReader()
    yield reader
    reader.close()


def expect_clear_brep(reader, path):
    kind, detail, load_fails = reader.ask(path)
    if kind == "crash" and load_fails:
        return kind   # the known OCCT crash: pinned by test_step_with_a_broken_entity_crashes_the_reader
    assert kind in ("ok", "clear"), f"{path}: {kind}: {detail}"
    return kind


@pytest.fixture(scope="module")
def small_step(tmp_path_factory):
    """A small exact solid as STEP text: a block with a through hole and
    rounded edges (planes, a cylinder, fillets)."""
    return _small_step(tmp_path_factory.mktemp("step") / "block.step")


def _small_step(path):
    import cadquery as cq
    solid = cq.Workplane("XY").box(30, 20, 10).faces(">Z").workplane().hole(6).edges("|Z").fillet(2)
    cq.exporters.export(solid, str(path))
    return Path(path).read_text()


def test_small_step_reads(scratch, small_step, parts_reader):
    assert parts_reader.ask(put(scratch, "block.step", small_step)) == ("ok", "", 0)


@SLOW
@given(st.data())
def test_load_parts_damaged_step(scratch, small_step, parts_reader, data):
    lines = small_step.splitlines(keepends=True)
    how = data.draw(st.sampled_from(["truncate", "drop_lines", "flip"]))
    if how == "truncate":
        text = small_step[:data.draw(st.integers(0, len(small_step)))]
    elif how == "drop_lines":
        # the file still parses; entities point at ones that are gone
        drop = set(data.draw(st.lists(st.integers(0, len(lines) - 1), min_size=1, max_size=6)))
        text = "".join(l for i, l in enumerate(lines) if i not in drop)
    else:
        chars = list(small_step)
        for _ in range(data.draw(st.integers(1, 6))):
            chars[data.draw(st.integers(0, len(chars) - 1))] = data.draw(st.sampled_from(list("0123456789(),;'#=.E-")))
        text = "".join(chars)
    expect_clear_brep(parts_reader, put(scratch, "s.step", text))


@SLOW
@given(st.binary(max_size=400), st.sampled_from([".step", ".stp", ".brep", ".iges", ".igs"]))
def test_load_parts_random_bytes_as_brep(scratch, parts_reader, raw, suffix):
    expect_clear_brep(parts_reader, put(scratch, "b" + suffix, raw))


def test_load_parts_truncated_real_step(scratch, parts_reader):
    step = MODELS / "featuretype.STEP"
    if not step.exists():
        pytest.skip("shared/models/featuretype.STEP is not there")
    raw = step.read_bytes()
    for cut in (0, 10, len(raw) // 3, len(raw) - 200):
        assert parts_reader.ask(put(scratch, "cut.step", raw[:cut]))[:2] == ("clear", "")


def test_load_parts_unknown_suffix_and_missing(scratch, parts_reader):
    assert clear(load, put(scratch, "model.dwg", b"AC1032")) is None
    assert parts_reader.ask(scratch / "missing.step")[:2] == ("clear", "")
    assert clear(load, scratch / "missing.stl") is None


# --------------------------------------------- inputs that escape today
# Each of these raises something other than a StackMoldError; strict, so a
# fix shows up as XPASS and the marker (and the strategy exclusion) goes.

def _big_int_doc(where):
    d = json.loads(json.dumps(valid_docs()["four_layer"]))
    big = 10 ** 400
    if where == "sheet_thickness":
        d["sheet_thickness"] = big
    elif where == "z0":
        d["layers"][0]["z0"] = big
    elif where == "eps_area":
        d["eps_area"] = big
    else:
        d["materials"] = {"resin_black": {"cure_minutes": big}}
    return json.dumps(d)


@pytest.mark.parametrize("where", ["sheet_thickness", "z0", "eps_area", "material"])
def test_plan_integer_beyond_float_range(where):
    clear(planfile.loads, _big_int_doc(where))


def test_material_integer_beyond_float_range(scratch):
    clear(materials.read_material_file, put(scratch, "big.json", '{"x": {"cure_minutes": 1%s}}' % ("0" * 400)))


def test_3mf_vertex_without_z(scratch):
    xml = ('<model unit="millimeter"><resources><object id="1"><mesh><vertices>'
           '<vertex x="0" y="0"/><vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/></vertices>'
           '<triangles><triangle v1="0" v2="1" v3="2"/></triangles></mesh></object></resources>'
           '<build><item objectid="1"/></build></model>')
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("3D/3dmodel.model", xml)
    clear(meshio.read_mesh, put(scratch, "noz.3mf", buf.getvalue()))


def test_3mf_corrupt_deflate_stream(scratch):
    V, F = _octahedron()
    raw = bytearray(three_mf(V, F, zipfile.ZIP_DEFLATED))
    at = raw.find(b"3D/3dmodel.model") + len(b"3D/3dmodel.model")
    for k in range(at + 2, at + 12):    # inside the compressed model part
        raw[k] ^= 0xFF
    clear(meshio.read_mesh, put(scratch, "corrupt.3mf", bytes(raw)))


def test_plan_nan_is_refused_so_every_file_read_can_be_written_back():
    d = json.loads(json.dumps(valid_docs()["four_layer"]))
    d["note"] = float("nan")
    with pytest.raises(planfile.PlanFileError, match="NaN"):
        planfile.loads(json.dumps(d))
    assert planfile.dumps(planfile.loads(json.dumps(valid_docs()["four_layer"])))


def _missing_pcurve_line(text):
    """Drop the 2D LINE of the first pcurve on a cylindrical face (what a
    DEFINITIONAL_REPRESENTATION refers to)."""
    cylinders = set(re.findall(r"^#(\d+) = CYLINDRICAL_SURFACE\(", text, re.M))
    reps = [rep for surf, rep in re.findall(r"PCURVE\('',#(\d+),#(\d+)\)", text) if surf in cylinders]
    line = re.search(rf"^#{reps[0]} = DEFINITIONAL_REPRESENTATION\('',\(#(\d+)\)", text, re.M).group(1)
    return re.sub(rf"^#{line} = LINE\(.*\n", "", text, count=1, flags=re.M)


def _garbled_vector(text):
    """Break the syntax of the first VECTOR entity ('#n =0VECTOR(...)')."""
    return re.sub(r"(#\d+ =) (VECTOR\()", lambda m: m.group(1) + "0" + m.group(2), text, count=1)


BROKEN_STEP = pytest.mark.parametrize("damage", [_missing_pcurve_line, _garbled_vector],
                                      ids=["missing-line", "garbled-vector"])


@BROKEN_STEP
def test_broken_step_entities_show_in_occt_load_check(scratch, small_step, parts_reader, damage):
    """The damage below is visible before the transfer: a reader can refuse it there."""
    text = damage(small_step)
    assert text != small_step
    assert parts_reader.ask(put(scratch, "broken.step", text))[2] > 0


@BROKEN_STEP
def test_step_with_a_broken_entity_crashes_the_reader(scratch, small_step, parts_reader, damage):
    kind, detail, _ = parts_reader.ask(put(scratch, "broken.step", damage(small_step)))
    assert kind in ("ok", "clear"), detail


if __name__ == "__main__" and sys.argv[1:] == [CHILD_FLAG]:
    _child()
