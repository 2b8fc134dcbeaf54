"""The plan verifier against hand-written plans: the worked examples of the
mold model, and one broken plan per rule, each rejected at the right step
for the right reason."""

import json

import pytest
from hypothesis import given, settings, strategies as st, HealthCheck
from shapely import affinity
from shapely.geometry import box

from StackMold.core import instances, planfile
from StackMold.core.materials import DEFAULT
from StackMold.core.model import Plan, Instance, Layer, Element, Component
from StackMold.core.verify import verify, verify_file, main, Simulator, VerifyResult, count_steps

A, B = instances.A, instances.B
WAX = "beeswax"


# -- step builders, in the plan format's own words
def add(k):
    return {"op": "add_sheets", "to": k}


def lift(k):
    return {"op": "remove_sheets", "to": k}


def prop(e):
    return {"op": "insert_prop", "element": e}


def pull(e):
    return {"op": "remove_prop", "element": e}


def cast(m, *els):
    return {"op": "cast", "material": m, "elements": list(els)}


def cure():
    return {"op": "cure", "minutes": 240}


def demold():
    return {"op": "demold"}


# four_layer_ab: e0 = A1 | e1 = A2, e2 = B2 | e3 = A3, e4 = B3 | e5 = A4
FOUR_OPTIMUM = [
    add(1), cast(A, "e0"), cure(),
    add(3), prop("e1"), prop("e3"), cast(B, "e2", "e4"), cure(),
    pull("e3"), pull("e1"), add(4), cast(A, "e1", "e3", "e5"), cure(),
    demold(),
]

# figurine: feet e0 (A) e1 (B); body e2/e3, e4/e5; neck e6/e7; head e8/e9, e10/e11
FIGURINE_3 = [
    add(3), prop("e1"), prop("e3"), prop("e5"), cast(A, "e0", "e2", "e4"), cure(),
    pull("e5"), pull("e3"), pull("e1"),
    add(6), prop("e6"), prop("e8"), prop("e10"), cast(B, "e1", "e3", "e5", "e7", "e9", "e11"), cure(),
    pull("e10"), pull("e8"), pull("e6"), cast(A, "e6", "e8", "e10"), cure(),
    demold(),
]


def check(inst, steps, summary=None):
    return verify(Plan(inst, [dict(s) if isinstance(s, dict) else s for s in steps], dict(summary or {})))


def rejected(inst, steps, at, *words):
    r = check(inst, steps)
    assert not r.ok and not r, r
    assert r.step == at, (r.step, r.reason)
    assert r.op == (steps[at]["op"] if at is not None else r.op)
    for w in words:
        assert w in r.reason, (w, r.reason)
    return r


# ------------------------------------------------------------ worked examples

def test_four_layer_optimum_is_valid(four_layer):
    r = check(four_layer, FOUR_OPTIMUM)
    assert r.ok and bool(r) and r.step is None, r.reason
    assert r.counts == {"casts": 3, "cures": 3, "sheet_ops": 3, "prop_ops": 4, "steps": 14}


def test_four_layer_all_a_first_fails_at_the_b2_prop(four_layer):
    steps = [add(2), prop("e2"), add(3), prop("e4"), add(4), cast(A, "e0", "e1", "e3", "e5"), cure(),
             pull("e4"), pull("e2"), cast(B, "e2", "e4"), cure(), demold()]
    r = rejected(four_layer, steps, 1, "e2", "not supported", "e0", "layer 0")
    assert "hangs over the empty compartment e0" in r.reason


def test_four_layer_all_a_first_with_every_sheet_placed_names_both_faults(four_layer):
    steps = [add(4), prop("e2"), prop("e4"), cast(A, "e0", "e1", "e3", "e5"), cure(),
             pull("e4"), pull("e2"), cast(B, "e2", "e4"), cure(), demold()]
    rejected(four_layer, steps, 1, "not supported", "e0", "sheet 2")


def test_four_layer_trap_pulling_the_prop_under_cured_b2(four_layer):
    steps = [add(1), prop("e0"), add(3), prop("e1"), prop("e3"), cast(B, "e2", "e4"), cure(),
             pull("e3"), pull("e1"), lift(1), pull("e0"), cast(A, "e0"), cure(),
             add(4), cast(A, "e1", "e3", "e5"), cure(), demold()]
    r = rejected(four_layer, steps, 10, "prop e0", "e2", "stands on it")
    assert "sheet" not in r.reason          # the sheets were lifted: only B2 holds it


def test_four_layer_trap_with_sheets_still_placed(four_layer):
    steps = [add(1), prop("e0"), add(3), prop("e1"), prop("e3"), cast(B, "e2", "e4"), cure(),
             pull("e3"), pull("e1"), pull("e0")]
    rejected(four_layer, steps, 9, "e2", "stands on it", "e4", "sheet 2")


def test_figurine_three_casts_is_valid(figurine):
    r = check(figurine, FIGURINE_3)
    assert r.ok, r.reason
    assert r.counts["casts"] == 3 and r.counts["cures"] == 3
    assert r.counts["prop_ops"] == 12 and r.counts["sheet_ops"] == 2


def test_figurine_one_cast_per_colour_is_blocked_by_the_head(figurine):
    # all of A at once, on props for B; the B props of the body cannot come out
    steps = [add(1), prop("e1"), add(2), prop("e3"), add(3), prop("e5"), add(4), prop("e7"),
             add(5), prop("e9"), add(6), prop("e11"), cast(A, "e0", "e2", "e4", "e6", "e8", "e10"), cure(),
        pull("e11"), pull("e9"), pull("e7"), lift(3)]
    rejected(figurine, steps, len(steps) - 1, "sheet 3 cannot be lifted", "e8", "rests on it")
    steps[-1] = pull("e5")
    rejected(figurine, steps, len(steps) - 1, "prop e5", "sheet 3", "without a hole")


# ------------------------------------------------------------ cast rules

def test_cast_leaking_into_a_neighbour(four_layer):
    steps = [add(2), cast(A, "e0", "e1"), cure(), demold()]
    rejected(four_layer, steps, 1, "leak", "e2", "silicone_blue")


def test_cast_into_liquid_of_another_material_mixes(four_layer):
    steps = [add(1), cast(A, "e0"), cast(B, "e0"), cure(), demold()]
    rejected(four_layer, steps, 2, "e0", "already liquid", "mix")


def test_cast_whose_compartment_meets_other_liquid_mixes(four_layer):
    # a state no legal sequence reaches: liquid A1 next to an empty B2
    sim = Simulator(four_layer)
    sim.set_state(sheets=2, statuses={"e0": "liquid", "e1": "prop"})
    reason = sim.apply(cast(B, "e2"))
    assert reason and "mix" in reason and "e0" in reason
    assert sim.state()["e2"] == "empty"      # a refused step changes nothing


def test_cast_closed_at_the_top_by_a_sheet(figurine):
    # the A foot under propped body halves: sheet 1 is its lid
    steps = [add(2), prop("e1"), prop("e2"), prop("e3"), cast(A, "e0"), cure()]
    rejected(figurine, steps, 4, "cannot be poured", "sheet 1", "e0")


def test_cast_closed_at_the_top_by_props_left_standing(figurine):
    # lifting sheet 1 leaves its props standing on the foot's compartment
    steps = [add(2), prop("e1"), prop("e2"), prop("e3"), lift(1), cast(A, "e0"), cure()]
    rejected(figurine, steps, 5, "entirely covered", "e0", "e2")


def test_prop_on_the_sheet_below_walls_off_a_cast(figurine):
    # the B body half sits on sheet 0 between the feet: A foot + A body fill alone
    sim = Simulator(figurine)
    for i, s in enumerate([add(2), prop("e3"), cast(A, "e0", "e2"), cure()]):
        assert sim.apply(s, i) is None, s
    assert sim.state()["e2"] == "solid" and sim.state()["e1"] == "empty"


def _propped_lid(lid):
    """Layer 0: A base; layer 1: A left (e1), B right (e2); layer 2: B lid (e3)."""
    return instances.from_boxes([[(A, 0, 0, 20, 10)], [(A, 0, 0, 10, 10), (B, 10, 0, 20, 10)],
                                 [(B,) + lid]])


@pytest.mark.parametrize("lid, open_", [((5, 0, 20, 10), True), ((0, 0, 20, 10), False)])
def test_cast_under_a_standing_prop_needs_some_open_top(lid, open_):
    # the lid prop stands on the B prop after sheet 2 is lifted, over part or all of e1
    steps = [add(1), cast(A, "e0"), cure(), add(3), prop("e2"), prop("e3"), lift(2), cast(A, "e1"), cure()]
    r = check(_propped_lid(lid), steps)
    if open_:
        assert r.step is None and "demold" in r.reason, r.reason
    else:
        assert r.step == 7 and "entirely covered" in r.reason and "e3" in r.reason, r.reason


def test_cast_of_wrong_material(four_layer):
    steps = [add(1), cast(B, "e0"), cure(), demold()]
    rejected(four_layer, steps, 1, "e0", "resin_black, not silicone_blue")


def test_cast_above_the_placed_sheets(four_layer):
    rejected(four_layer, [add(1), cast(A, "e0", "e1")], 1, "e1", "above the placed sheets")


def test_cast_into_a_prop_or_a_cured_element(four_layer):
    rejected(four_layer, [add(1), prop("e0"), cast(A, "e0")], 2, "holds a prop")
    rejected(four_layer, [add(1), cast(A, "e0"), cure(), cast(A, "e0")], 3, "already cast")


def test_cast_listing_nothing_or_twice(four_layer):
    rejected(four_layer, [add(1), cast(A)], 1, "lists no elements")
    rejected(four_layer, [add(1), cast(A, "e0", "e0")], 1, "twice")


def test_two_casts_may_stand_liquid_when_apart(figurine):
    steps = [add(1), cast(A, "e0"), cast(B, "e1"), cure()]
    sim = Simulator(figurine)
    for i, s in enumerate(steps):
        assert sim.apply(s, i) is None, s


def test_cure_needs_liquid(four_layer):
    rejected(four_layer, [add(1), cure()], 1, "nothing is liquid")


# ------------------------------------------------------------ no liquid except cast/cure

@pytest.mark.parametrize("step", [add(2), prop("e1"), demold(), lift(0)])
def test_any_other_op_while_liquid(four_layer, step):
    steps = [add(1), cast(A, "e0"), step]
    rejected(four_layer, steps, 2, "e0", "still liquid", "step 2")


# ------------------------------------------------------------ sheets

def test_add_sheets_through_standing_material(four_layer):
    # unreachable by legal steps (lifting sheet 2 under A4 is refused), so set the state
    sim = Simulator(four_layer)
    sim.set_state(sheets=2, statuses={"e0": "solid", "e1": "solid", "e2": "solid", "e5": "solid"})
    reason = sim.apply(add(4))
    assert reason and "sheet 2 cannot be placed" in reason and "e5" in reason
    assert sim.H == 2


def test_add_sheets_must_add_within_the_box(four_layer):
    rejected(four_layer, [add(2), add(2)], 1, "adds nothing")
    rejected(four_layer, [add(5)], 0, "only 4 sheets")


def test_remove_sheets_blocked_by_material_above(four_layer):
    steps = FOUR_OPTIMUM[:-1] + [lift(2), demold()]
    rejected(four_layer, steps, 13, "sheet 2 cannot be lifted", "e5", "rests on it")


def test_remove_sheets_blocked_by_a_prop_above(four_layer):
    steps = [add(1), cast(A, "e0"), cure(), add(4), prop("e1"), prop("e3"), prop("e5"), lift(2)]
    rejected(four_layer, steps, 7, "sheet 2 cannot be lifted", "e5", "prop")


def test_remove_sheets_must_lift_something(four_layer):
    rejected(four_layer, [add(2), lift(2)], 1, "lifts nothing")
    rejected(four_layer, [add(2), lift(-1)], 1, "below 0")


def test_props_stay_when_their_sheet_is_lifted(figurine):
    sim = Simulator(figurine)
    for s in (add(2), prop("e1"), prop("e3"), lift(1)):
        assert sim.apply(s) is None, s
    assert sim.state()["e3"] == "prop" and sim.H == 1
    assert "e3" in sim.apply(pull("e1"))
    assert sim.apply(pull("e3")) is None and sim.apply(pull("e1")) is None


# ------------------------------------------------------------ props

def test_prop_through_a_placed_sheet_without_a_hole(four_layer):
    steps = [add(1), cast(A, "e0"), cure(), add(3), prop("e2")]
    r = rejected(four_layer, steps, 4, "prop e2", "sheet 2", "without a hole")
    assert "not supported" not in r.reason


def test_prop_must_sit_in_a_placed_sheet(four_layer):
    rejected(four_layer, [add(1), prop("e1")], 1, "e1", "add sheets up to 2")


def test_prop_only_in_an_empty_compartment(four_layer):
    rejected(four_layer, [add(1), prop("e0"), prop("e0")], 2, "not empty")
    rejected(four_layer, [add(1), pull("e0")], 1, "holds no prop")


def test_prop_supported_by_a_prop_below(four_layer):
    sim = Simulator(four_layer)
    for s in (add(2), prop("e0"), prop("e2")):
        assert sim.apply(s) is None, s


# ------------------------------------------------------------ components

def _with_led(inst):
    inst.components = [Component("led1", "led5", (1, 2))]
    return inst


def test_component_needs_its_layers_placed(four_layer):
    inst = _with_led(four_layer)
    rejected(inst, [add(2), {"op": "insert_component", "id": "led1"}], 1, "led1", "layers 1..2")
    steps = FOUR_OPTIMUM[:4] + [{"op": "insert_fixture", "id": "led1"}] + FOUR_OPTIMUM[4:]
    assert check(inst, steps).ok


def test_unknown_component(four_layer):
    inst = _with_led(four_layer)
    rejected(inst, [add(3), {"op": "insert_component", "id": "led9"}], 1,
             "component led9", "another instance")


# ------------------------------------------------------------ demold

def test_demold_with_props_left(four_layer):
    steps = FOUR_OPTIMUM[:8] + [demold()]
    rejected(four_layer, steps, 8, "e1 and e3", "props")


def test_demold_with_elements_never_cast(four_layer):
    rejected(four_layer, FOUR_OPTIMUM[:3] + [demold()], 3, "still empty", "e5")


def _ring(with_wax):
    """Layer 0: a ring of A around a square island of sheet (or of wax);
    layer 1: a lid of A over the whole ring."""
    ring = box(0, 0, 30, 30).difference(box(10, 10, 20, 20))
    l0 = [Element("ring", 0, A, ring)]
    if with_wax:
        l0.append(Element("wax", 0, WAX, box(10, 10, 20, 20)))
    layers = [Layer(0, 0.0, 3.0, l0), Layer(1, 3.0, 6.0, [Element("lid", 1, A, box(0, 0, 30, 30))])]
    mats = {A: DEFAULT[A], WAX: DEFAULT[WAX]}
    return Instance(3.0, box(-10, -10, 40, 40), mats, layers)


def test_trapped_island_is_rejected_at_demold():
    steps = [add(2), cast(A, "ring", "lid"), cure(), demold()]
    rejected(_ring(False), steps, 3, "sheet 0", "trapped", "lid", "dissolvable")


def test_dissolvable_island_frees_the_sheet():
    steps = [add(1), prop("wax"), cast(A, "ring"), cure(), pull("wax"), cast(WAX, "wax"), cure(),
             add(2), cast(A, "lid"), cure(), demold()]
    r = check(_ring(True), steps)
    assert r.ok, r.reason
    assert r.counts["casts"] == 3


def test_island_with_nothing_above_is_not_trapped():
    inst = _ring(False)
    inst.layers[1].elements[0].polygon = box(0, 0, 30, 30).difference(box(9, 9, 21, 21))
    steps = [add(2), cast(A, "ring", "lid"), cure(), demold()]
    assert check(inst, steps).ok


# ------------------------------------------------------------ plan as a whole

def test_unknown_element(four_layer):
    steps = [dict(s) for s in FOUR_OPTIMUM]
    steps[5] = prop("e99")
    r = rejected(four_layer, steps, 5)
    assert r.reason == ("plan refers to element e99 which is not in this instance: "
                        "is the plan for another instance?")


def test_unknown_element_in_a_cast_is_found_before_simulating(four_layer):
    steps = [add(1), cast(B, "e0")] + [cast(A, "e0", "x7")]
    rejected(four_layer, steps, 2, "x7", "another instance")


def test_unknown_op(four_layer):
    rejected(four_layer, [add(1), {"op": "pour", "material": A}], 1, "unknown operation 'pour'")


@pytest.mark.parametrize("step, words", [
    ({"op": "add_sheets"}, "needs 'to'"),
    ({"op": "add_sheets", "to": True}, "needs 'to'"),
    ({"op": "insert_prop", "elements": ["e1"]}, "needs 'element'"),
    ({"op": "cast", "elements": ["e0"]}, "needs 'material'"),
    ({"op": "cast", "material": A, "elements": "e0"}, "needs 'elements'"),
    ({"op": "insert_component"}, "needs 'id'"),
    ("cure", "an object"),
])
def test_malformed_steps(four_layer, step, words):
    r = check(four_layer, [add(1), step])
    assert not r.ok and r.step == 1 and words in r.reason, r.reason


def test_missing_demold(four_layer):
    r = check(four_layer, FOUR_OPTIMUM[:-1])
    assert not r.ok and r.step is None and r.op == "demold"
    assert "does not end with demold" in r.reason


def test_missing_demold_and_unfinished(four_layer):
    r = check(four_layer, FOUR_OPTIMUM[:3])
    assert not r.ok and r.step is None and "e5" in r.reason


def test_empty_plan(four_layer):
    r = check(four_layer, [])
    assert not r.ok and r.step is None and "demold" in r.reason


def test_steps_after_demold(four_layer):
    rejected(four_layer, FOUR_OPTIMUM + [lift(0)], 14, "already ended with demold at step 14")


def test_summary_counts_must_match(four_layer):
    good = {"casts": 3, "cures": 3, "sheet_ops": 3, "prop_ops": 4, "lower_bound_casts": 2,
            "optimal": True, "rules": "mold-model/1"}
    assert check(four_layer, FOUR_OPTIMUM, good).ok
    for key, value in (("casts", 2), ("prop_ops", 5), ("sheet_ops", "3"), ("steps", 13)):
        r = check(four_layer, FOUR_OPTIMUM, dict(good, **{key: value}))
        assert not r.ok and r.step is None and r.op == "summary" and key in r.reason


def test_counts_are_given_even_when_invalid(four_layer):
    r = check(four_layer, FOUR_OPTIMUM[:8] + [demold()])
    assert r.counts == count_steps(FOUR_OPTIMUM[:8] + [demold()])
    assert r.counts["casts"] == 2 and r.counts["steps"] == 9


def test_overlapping_elements_make_the_instance_unusable(four_layer):
    four_layer.layers[1].elements[1].polygon = box(9, 0, 20, 10)
    r = check(four_layer, FOUR_OPTIMUM)
    assert not r.ok and r.step is None and r.op == "instance" and "overlap" in r.reason


def test_element_outside_the_outline(four_layer):
    four_layer.layers[0].elements[0].polygon = box(0, 0, 40, 10)
    r = check(four_layer, FOUR_OPTIMUM)
    assert not r.ok and r.op == "instance" and "outside" in r.reason


def test_result_text():
    r = VerifyResult(False, 4, "cast", "it leaks", {"steps": 9})
    assert r.describe() == "invalid at step 5 of 9 (steps[4], cast): it leaks"
    assert not r and VerifyResult(True)


# ------------------------------------------------------------ tolerances

def _pair(second):
    layers = [Layer(0, 0.0, 3.0, [Element("a", 0, A, box(0, 0, 10, 10)), Element("b", 0, B, second)])]
    return Instance(3.0, box(-10, -10, 40, 40), {A: DEFAULT[A], B: DEFAULT[B]}, layers)


@pytest.mark.parametrize("second, leaks", [
    (box(10, 0, 20, 10), True),            # shared edge
    (box(10.0004, 0, 20, 10), True),       # edges closer than eps_len count as shared
    (box(10, 10, 20, 20), False),          # only a corner in common
    (box(10, 9.9995, 20, 20), False),      # corner with a sliver of overlap along eps
    (box(10.01, 0, 20, 10), False),        # a real gap of wall between them
    (box(10, 9.99, 20, 20), True),         # 10 µm of shared edge: liquid gets through
])
def test_touching_by_shared_boundary_length(second, leaks):
    steps = [add(1), cast(A, "a"), cure(), prop("b"), demold()]
    r = check(_pair(second), steps)
    if leaks:
        assert not r.ok and r.step == 1 and "leak" in r.reason, r.reason
    else:
        assert r.ok or r.step != 1, r.reason


@pytest.mark.parametrize("x1, leaks", [(10, False), (10.1, True)])
def test_stacked_needs_area_not_an_edge(x1, leaks):
    # B in layer 1 meets A of layer 0 only along an edge: not stacked
    inst = instances.from_boxes([[(A, 0, 0, x1, 10)], [(B, 10, 0, 20, 10)]])
    r = Simulator(inst)
    assert r.apply(add(2)) is None
    reason = r.apply(cast(B, "e1"))
    assert (reason is not None and "leak" in reason) if leaks else reason is None, reason


# ------------------------------------------------------------ file entry point

def test_verify_file_exit_codes(tmp_path, four_layer, capsys):
    good = tmp_path / "good.json"
    planfile.write(Plan(four_layer, FOUR_OPTIMUM, {"casts": 3}), str(good))
    code, text = verify_file(str(good))
    assert code == 0 and "3 casts" in text and "4 prop ops" in text and "3 sheet ops" in text

    bad = tmp_path / "bad.json"
    planfile.write(Plan(four_layer, [add(2), prop("e2")]), str(bad))
    code, text = verify_file(str(bad))
    assert code == 1 and "step 2" in text and "insert_prop" in text and "not supported" in text

    broken = tmp_path / "broken.json"
    broken.write_text(good.read_text()[:200])
    code, text = verify_file(str(broken))
    assert code == 2 and "JSON" in text

    inst = tmp_path / "instance.json"
    planfile.write(four_layer, str(inst))
    code, text = verify_file(str(inst))
    assert code == 2 and "layered instance" in text

    code, text = verify_file(str(tmp_path / "missing.json"))
    assert code == 2

    assert main([str(good), str(bad)]) == 1
    out = capsys.readouterr()
    assert "valid" in out.out and "not supported" in out.err


def test_plan_survives_the_file_round_trip(four_layer, tmp_path):
    text = planfile.dumps(Plan(four_layer, FOUR_OPTIMUM))
    plan = planfile.loads(text)
    assert verify(plan).ok
    assert json.loads(text)["steps"][1]["elements"] == ["e0"]


# ------------------------------------------------------------ against the planner

@pytest.mark.parametrize("name, casts", [("four-layer-ab", 3), ("figurine-layers", 3)])
def test_planner_plans_verify(name, casts):
    planner = pytest.importorskip("StackMold.core.planner")
    plan = planner.plan(instances.LAYERED_EXAMPLES[name](), time_limit=20.0)
    r = verify(plan)
    assert r.ok, r.describe()
    assert r.counts["casts"] == casts


# ------------------------------------------------------------ random instances, both ways

@st.composite
def strip_instances(draw):
    """2..4 layers, each a row of strips across x in [0, 12], of two
    materials; neighbouring strips of one material are one element."""
    rows = []
    for _ in range(draw(st.integers(2, 4))):
        x0 = draw(st.integers(0, 4))
        x1 = draw(st.integers(x0 + 2, 12))
        cuts = sorted(draw(st.sets(st.integers(x0 + 1, x1 - 1), max_size=3)))
        xs = [x0] + cuts + [x1]
        row = []
        for a, b in zip(xs, xs[1:]):
            m = draw(st.sampled_from([A, B]))
            if row and row[-1][0] == m:
                row[-1] = (m, row[-1][1], 0, b, 10)
            else:
                row.append((m, a, 0, b, 10))
        rows.append(row)
    return instances.from_boxes(rows)


@st.composite
def grid_instances(draw):
    """2..4 layers of a 3 x 3 grid of 4 mm cells, each empty, A or B; an
    element is one edge-connected region of one material. Sheets with
    enclosed pieces are left out (slicing would make those dissolvable)."""
    from shapely.ops import unary_union
    from hypothesis import assume
    layers, n = [], 0
    outline = box(-5, -5, 17, 17)
    for k in range(draw(st.integers(2, 4))):
        cells = draw(st.lists(st.sampled_from([None, A, B]), min_size=9, max_size=9))
        assume(any(cells))
        els = []
        for m in (A, B):
            region = unary_union([box(4 * (c % 3), 4 * (c // 3), 4 * (c % 3) + 4, 4 * (c // 3) + 4)
                                  for c in range(9) if cells[c] == m])
            for piece in getattr(region, "geoms", [region]):
                if not piece.is_empty:
                    els.append(Element(f"e{n}", k, m, piece))
                    n += 1
        sheet = outline.difference(unary_union([e.polygon for e in els]))
        assume(len(getattr(sheet, "geoms", [sheet])) == 1)
        layers.append(Layer(k, 3.0 * k, 3.0 * k + 3.0, els))
    return Instance(3.0, outline, {A: DEFAULT[A], B: DEFAULT[B]}, layers)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.one_of(strip_instances(), grid_instances()))
def test_planner_plans_of_random_instances_verify(inst):
    planner = pytest.importorskip("StackMold.core.planner")
    plan = planner.plan(inst, time_limit=2.0)
    r = verify(plan)
    assert r.ok, r.describe()
    assert r.counts["casts"] >= len(inst.used_materials())


def _moved(inst, f):
    layers = [Layer(l.index, l.z0, l.z1, [Element(e.id, e.layer, e.material, f(e.polygon)) for e in l.elements])
              for l in inst.layers]
    return Instance(inst.sheet_thickness, f(inst.outline), dict(inst.materials), layers)


@pytest.mark.parametrize("how", ["shift", "mirror", "turn"])
@pytest.mark.parametrize("steps, at", [(FOUR_OPTIMUM, None), ([add(2), prop("e2")], 1),
                                       (FOUR_OPTIMUM[:-1] + [lift(2)], 13), ([add(2), cast(A, "e0", "e1")], 1)])
def test_verdict_does_not_depend_on_placement(four_layer, how, steps, at):
    f = {"shift": lambda g: affinity.translate(g, 1234.5, -77.25),
         "mirror": lambda g: affinity.scale(g, -1, 1, origin=(0, 0)),
         "turn": lambda g: affinity.rotate(g, 90, origin=(3, 4))}[how]
    a, b = check(four_layer, steps), check(_moved(four_layer, f), steps)
    assert (a.ok, a.step) == (b.ok, b.step) and (a.ok or a.step == at)


def test_whole_number_written_as_float(four_layer):
    steps = [dict(s) for s in FOUR_OPTIMUM]
    steps[0] = {"op": "add_sheets", "to": 1.0}
    assert check(four_layer, steps).ok
    steps[0] = {"op": "add_sheets", "to": 1.5}
    rejected(four_layer, steps, 0, "needs 'to'")


def test_no_tolerance_still_sees_overlaps(four_layer):
    four_layer.eps_area = 0.0
    four_layer.eps_len = 0.0
    assert check(four_layer, FOUR_OPTIMUM).ok
    rejected(four_layer, [add(2), prop("e2")], 1, "not supported")


def test_polygons_on_a_precision_grid(four_layer):
    # slicing may hand over polygons that carry a fixed precision grid
    import shapely
    for e in four_layer.elements():
        e.polygon = shapely.set_precision(e.polygon, 1e-6)
    four_layer.outline = shapely.set_precision(four_layer.outline, 1e-6)
    assert check(four_layer, FOUR_OPTIMUM).ok
    rejected(four_layer, [add(2), prop("e2")], 1, "not supported", "e0")
    rejected(four_layer, [add(1), cast(A, "e0"), cure(), add(3), prop("e2")], 4, "sheet 2")


def fewest_casts_by_simulation(inst, limit=20000):
    """Fewest casts of any plan the simulator accepts: a 0-1 breadth-first
    search over mold states, trying every step on the simulator (each cast
    cured at once). None if no plan exists."""
    from collections import deque
    from itertools import combinations
    sim = Simulator(inst)
    g = sim.g
    n = len(g.els)
    ids = [e.id for e in g.els]

    def attempt(state, steps):
        sim.H, sim.status, sim.ended_at = state[0], list(state[1]), None
        for s in steps:
            if sim.apply(s) is not None:
                return None
        return sim.H, tuple(sim.status)

    start = (0, ("empty",) * n)
    dist = {start: 0}
    dq = deque([start])
    while dq:
        state = dq.popleft()
        d = dist[state]
        if attempt(state, [demold()]) is not None:
            return d
        if len(dist) > limit:
            raise RuntimeError("too many states")
        H, st = state
        moves = [(0, [add(K)]) for K in range(H + 1, g.n_layers + 1)]
        moves += [(0, [lift(K)]) for K in range(H)]
        moves += [(0, [prop(ids[i]) if st[i] == "empty" else pull(ids[i])]) for i in range(n)]
        for m in inst.used_materials():
            free = [ids[i] for i in range(n) if st[i] == "empty" and g.els[i].material == m and g.layer[i] < H]
            for r in range(1, len(free) + 1):
                moves += [(1, [cast(m, *pick), cure()]) for pick in combinations(free, r)]
        for cost, steps in moves:
            nxt = attempt(state, steps)
            if nxt is not None and d + cost < dist.get(nxt, 1 << 30):
                dist[nxt] = d + cost
                (dq.appendleft if cost == 0 else dq.append)(nxt)
    return None


def test_fewest_casts_of_the_worked_examples(four_layer):
    assert fewest_casts_by_simulation(four_layer) == 3


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.integers(0, 10 ** 6), st.integers(2, 4), st.integers(1, 3))
def test_planner_optimum_matches_search_on_the_simulator(seed, layers, materials):
    planner = pytest.importorskip("StackMold.core.planner")
    from hypothesis import assume
    from StackMold.core import random_instances
    inst = random_instances.random_instance(seed=seed, layers=layers, grid=(2, 2), materials=materials)
    assume(sum(1 for _ in inst.elements()) <= 6)
    plan = planner.plan(inst, time_limit=5.0)
    assert verify(plan).ok
    if plan.summary.get("optimal"):
        assert plan.summary["casts"] == fewest_casts_by_simulation(inst)


# ------------------------------------------------------------ any plan gets an answer

_ids = st.sampled_from(["e0", "e1", "e2", "e3", "e4", "e5", "e99", "", "led1"])
_anything = st.one_of(st.none(), st.booleans(), st.integers(-3, 7), st.floats(allow_nan=True),
                      st.text(max_size=4), _ids, st.lists(_ids, max_size=4), st.dictionaries(st.text(max_size=3), _ids))
_random_step = st.one_of(
    st.builds(lambda k: {"op": "add_sheets", "to": k}, st.integers(-1, 5)),
    st.builds(lambda k: {"op": "remove_sheets", "to": k}, st.integers(-1, 5)),
    st.builds(lambda e: {"op": "insert_prop", "element": e}, _ids),
    st.builds(lambda e: {"op": "remove_prop", "element": e}, _ids),
    st.builds(lambda m, es: {"op": "cast", "material": m, "elements": es},
              st.sampled_from([A, B, "beeswax"]), st.lists(_ids, max_size=4)),
    st.just({"op": "cure"}), st.just({"op": "demold"}),
    st.builds(lambda c: {"op": "insert_component", "id": c}, _ids),
    st.builds(lambda op, k, v: {"op": op, k: v},
              st.sampled_from(["add_sheets", "cast", "insert_prop", "insert_fixture", "pour", ""]),
              st.sampled_from(["to", "element", "elements", "material", "id"]), _anything),
    _anything,
)


@settings(max_examples=300, deadline=None)
@given(st.lists(_random_step, max_size=14), st.dictionaries(st.sampled_from(["casts", "cures", "steps"]), _anything))
def test_any_plan_gets_a_verdict(steps, summary):
    inst = _with_led(instances.four_layer_ab())
    r = verify(Plan(inst, steps, summary))
    assert isinstance(r, VerifyResult) and isinstance(r.reason, str)
    assert r.ok or r.reason
    if r.ok:
        assert steps and steps[-1] == {"op": "demold"} and r.counts["casts"] >= 2
    elif r.step is not None:
        assert 0 <= r.step < len(steps)


def test_replay_gives_the_state_after_each_step(four_layer):
    from StackMold.core.verify import replay
    states = replay(Plan(four_layer, FOUR_OPTIMUM))
    assert len(states) == len(FOUR_OPTIMUM)
    after_b = states[7]                       # the cure of B2 + B3
    assert after_b["op"] == "cure" and after_b["sheets"] == 3
    assert after_b["status"] == {"e0": "solid", "e1": "prop", "e2": "solid", "e3": "prop",
                                 "e4": "solid", "e5": "empty"}
    assert all(v == "solid" for v in states[-1]["status"].values())
    assert len(replay(Plan(four_layer, [add(2), prop("e2"), cure()]))) == 1


@pytest.mark.parametrize("step", [{"op": "insert_fixture", "id": []}, {"op": "insert_component", "id": {}},
                                  {"op": "remove_fixture", "id": [1]}, {"op": "insert_pin", "id": None}])
def test_an_occupant_step_with_a_malformed_id_is_named_not_crashed_on(step):
    r = verify(Plan(_with_led(instances.four_layer_ab()), [step], {}))
    assert not r.ok and r.step == 0 and "needs 'id'" in r.reason
