"""stackmold-plan/1 files: deterministic round trips, and readers that turn
every broken file into a PlanFileError naming what is wrong."""

import copy
import json

import pytest
from hypothesis import given, settings, strategies as st, HealthCheck

from StackMold.core import instances, planfile
from StackMold.core.errors import PlanFileError
from StackMold.core.model import Plan, Instance

A, B = instances.A, instances.B

STEPS = [
    {"op": "add_sheets", "to": 1},
    {"op": "cast", "material": A, "elements": ["e0"], "volume_ml": 0.6},
    {"op": "cure", "minutes": 240},
    {"op": "demold"},
]


@pytest.fixture(params=sorted(instances.LAYERED_EXAMPLES))
def example(request):
    return instances.LAYERED_EXAMPLES[request.param]()


def _doc(inst=None, steps=None):
    d = json.loads(planfile.dumps(inst or instances.four_layer_ab()))
    if steps is not None:
        d["steps"] = copy.deepcopy(steps)
        d["summary"] = {"casts": 1}
    return d


def _load(d):
    return planfile.loads(json.dumps(d))


# ------------------------------------------------------------ round trips

def test_instance_round_trip_is_byte_identical(example):
    text = planfile.dumps(example)
    back = planfile.loads(text)
    assert isinstance(back, Instance)
    assert planfile.dumps(back) == text
    assert [e.id for e in back.elements()] == [e.id for e in example.elements()]
    for a, b in zip(back.elements(), example.elements()):
        assert a.layer == b.layer and a.material == b.material
        assert a.polygon.symmetric_difference(b.polygon).area < 1e-9


def test_plan_round_trip_is_byte_identical(example):
    plan = Plan(example, [dict(s) for s in STEPS], {"casts": 1, "optimal": False, "search_ms": 1.5})
    text = planfile.dumps(plan)
    back = planfile.loads(text)
    assert isinstance(back, Plan)
    assert planfile.dumps(back) == text
    assert back.steps == STEPS and back.summary["search_ms"] == 1.5


def test_unknown_keys_survive(tmp_path):
    d = _doc(steps=STEPS)
    d["workbench"] = {"label": "Mold"}
    d["layers"][1]["elements"][0]["label"] = "left body"
    d["layers"][1]["note"] = "sheet 1"
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(d))
    plan = planfile.read(str(path))
    assert plan.instance.extra["workbench"] == {"label": "Mold"}
    assert plan.instance.layers[1].elements[0].extra["label"] == "left body"
    again = json.loads(planfile.dumps(plan))
    assert again["workbench"] == {"label": "Mold"} and again["layers"][1]["note"] == "sheet 1"


def test_write_is_atomic_and_readable(tmp_path, example):
    path = tmp_path / "inst.json"
    planfile.write(example, str(path))
    assert planfile.read(str(path)).layers[0].elements[0].id == "e0"
    assert [p.name for p in tmp_path.iterdir()] == ["inst.json"]


# ------------------------------------------------------------ broken files

def _set(path, value):
    def mutate(d):
        x = d
        for p in path[:-1]:
            x = x[p]
        x[path[-1]] = value
    return mutate


def _drop_element_id(d):
    del d["layers"][0]["elements"][0]["id"]


def _duplicate_id(d):
    d["layers"][1]["elements"][1]["id"] = "e0"


def _component_reuses_id(d):
    d["components"] = [{"id": "e3", "kind": "led5", "layers": [1, 2]}]


POLY = ["layers", 0, "elements", 0, "polygon"]

BROKEN = {
    "wrong format tag": _set(["format"], "stackmold-plan/0"),
    "format missing": lambda d: d.pop("format"),
    "inches": _set(["units"], "in"),
    "thickness zero": _set(["sheet_thickness"], 0),
    "thickness text": _set(["sheet_thickness"], "3"),
    "thickness bool": _set(["sheet_thickness"], True),
    "broken WKT": _set(POLY, "POLYGON ((0 0, 10 0, 10"),
    "WKT of a point": _set(POLY, "POINT (1 2)"),
    "WKT multipolygon": _set(POLY, "MULTIPOLYGON (((0 0, 1 0, 1 1, 0 0)), ((5 5, 6 5, 6 6, 5 5)))"),
    "WKT empty": _set(POLY, "POLYGON EMPTY"),
    "WKT self-intersecting": _set(POLY, "POLYGON ((0 0, 10 10, 10 0, 0 10, 0 0))"),
    "WKT non-finite": _set(POLY, "POLYGON ((0 0, 1e400 0, 1 1, 0 0))"),
    "WKT not text": _set(POLY, [[0, 0], [1, 0], [1, 1]]),
    "outline broken": _set(["outline"], "POLYGON ((("),
    "duplicate ids": _duplicate_id,
    "missing id": _drop_element_id,
    "unknown material": _set(["layers", 0, "elements", 0, "material"], "unobtainium"),
    "layers empty": _set(["layers"], []),
    "layers not a list": _set(["layers"], {"0": {}}),
    "layer out of order": _set(["layers", 1, "index"], 3),
    "layer upside down": _set(["layers", 0, "z1"], -1.0),
    "elements not a list": _set(["layers", 0, "elements"], "e0"),
    "component layers reversed": _set(["components"], [{"id": "led1", "layers": [2, 1]}]),
    "component layers beyond": _set(["components"], [{"id": "led1", "layers": [1, 9]}]),
    "component without id": _set(["components"], [{"kind": "led5", "layers": [1, 2]}]),
    "component layers text": _set(["components"], [{"id": "led1", "layers": "1-2"}]),
    "component reuses an id": _component_reuses_id,
    "eps negative": _set(["eps_area"], -1e-3),
}

# found by the random tests below; the fixes are small (see each)
BROKEN_READER = {
    # Material.from_json raises InputError, which is not a PlanFileError
    "material not an object": _set(["materials", A], "black"),
    "material colour": _set(["materials", A, "color"], "black"),
    "material density text": _set(["materials", A, "density_g_per_ml"], "heavy"),
    # `for x, y in g.exterior.coords` fails on 3D WKT
    "WKT with z": _set(POLY, "POLYGON Z ((0 0 0, 10 0 0, 10 10 0, 0 0 0))"),
    "WKT with m": _set(POLY, "POLYGON M ((0 0 0, 10 0 0, 10 10 0, 0 0 0))"),
    # iterating an int
    "components a number": _set(["components"], 5),
}


@pytest.mark.parametrize("name", sorted(BROKEN) + sorted(BROKEN_READER))
def test_broken_file_is_a_plan_file_error(name):
    d = _doc(steps=STEPS)
    (BROKEN.get(name) or BROKEN_READER[name])(d)
    with pytest.raises(PlanFileError) as err:
        _load(d)
    assert err.value.cause and err.value.fix


@pytest.mark.parametrize("cut", [1, 10, 100, 0.5, -2])
def test_truncated_json(cut):
    text = planfile.dumps(Plan(instances.four_layer_ab(), STEPS))
    n = int(len(text) * cut) if isinstance(cut, float) else (cut if cut > 0 else len(text) + cut)
    with pytest.raises(PlanFileError, match="JSON"):
        planfile.loads(text[:n])


def test_bad_steps_are_plan_file_errors():
    for steps in ({"op": "cure"}, [1], [{"to": 3}], [{"op": 7}]):
        d = _doc(steps=STEPS)
        d["steps"] = steps
        with pytest.raises(PlanFileError):
            _load(d)


def test_reading_names_the_file(tmp_path):
    path = tmp_path / "p.json"
    path.write_bytes(b"\xff\xfe not text")
    with pytest.raises(PlanFileError, match="UTF-8"):
        planfile.read(str(path))
    with pytest.raises(PlanFileError, match="cannot read"):
        planfile.read(str(tmp_path / "nope.json"))


# ------------------------------------------------------------ random input

def _only_plan_file_errors(text):
    try:
        planfile.loads(text)
    except PlanFileError:
        pass


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
    | st.sampled_from(["POLYGON ((0 0, 1 0, 1 1, 0 0))", "POLYGON Z ((0 0 1, 1 0 1, 1 1 1, 0 0 1))",
                       "POLYGON ((0 0, nan 0, 1 1, 0 0))",
                       "POLYGON M ((0 0 1, 1 0 1, 1 1 1, 0 0 1))", "LINESTRING (0 0, 1 1)", "POLYGON ((0 0",
                       "stackmold-plan/1", "mm", "e0", "e1", A, B, "beeswax", "cast", "add_sheets"]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)

PATHS = [
    ["format"], ["units"], ["sheet_thickness"], ["eps_len"], ["eps_area"], ["outline"],
    ["materials"], ["materials", A], ["materials", A, "color"], ["materials", A, "dissolvable"],
    ["materials", "new"], ["layers"], ["layers", 0], ["layers", 0, "index"], ["layers", 0, "z0"],
    ["layers", 1, "z1"], ["layers", 0, "elements"], ["layers", 0, "elements", 0],
    ["layers", 0, "elements", 0, "id"], ["layers", 0, "elements", 0, "material"],
    ["layers", 1, "elements", 1, "polygon"], ["components"], ["steps"], ["steps", 0], ["steps", 1, "op"],
    ["summary"], ["summary", "casts"],
]


def _assign(d, path, value):
    x = d
    for p in path[:-1]:
        x = x[p]
    x[path[-1]] = value


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(PATHS), json_values), min_size=1, max_size=3))
def test_random_edits_give_plan_file_errors_only(edits):
    d = _doc(steps=STEPS)
    for path, value in edits:
        try:
            _assign(d, path, value)
        except (KeyError, IndexError, TypeError):
            pass          # an earlier edit removed the parent: fine, keep editing
    _only_plan_file_errors(json.dumps(d, allow_nan=True))


@settings(max_examples=150, deadline=None)
@given(json_values)
def test_random_documents_give_plan_file_errors_only(value):
    _only_plan_file_errors(json.dumps(value, allow_nan=True))
    if isinstance(value, dict):
        _only_plan_file_errors(json.dumps(dict(value, format="stackmold-plan/1"), allow_nan=True))


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_give_plan_file_errors_only(tmp_path_factory, raw):
    _only_plan_file_errors(raw.decode("utf-8", errors="replace"))
    path = tmp_path_factory.getbasetemp() / "random-bytes-plan.json"
    path.write_bytes(raw)
    try:
        planfile.read(str(path))
    except PlanFileError:
        pass


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 40))
def test_truncated_or_damaged_text(cut, junk):
    text = planfile.dumps(Plan(instances.figurine_layers(), STEPS))
    _only_plan_file_errors(text[: cut % len(text)])
    k = cut % len(text)
    _only_plan_file_errors(text[:k] + "\x00{]\"" * (junk % 3) + text[k + junk:])
