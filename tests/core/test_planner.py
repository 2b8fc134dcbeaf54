"""The planner: worked examples, validity under the independent verifier,
optimality against a brute force on tiny instances, determinism."""

import importlib.util
import random

import pytest
from hypothesis import given, settings, assume, HealthCheck, strategies as st
from shapely.geometry import box

from StackMold.core import planner, planfile, instances, progress, random_instances
from StackMold.core.model import Plan, Component, RULES
from StackMold.core.relations import Relations, bits

import exhaustive  # tests/core is on sys.path (rootdir-relative test modules)

HAVE_VERIFY = importlib.util.find_spec("StackMold.core.verify") is not None
if HAVE_VERIFY:
    from StackMold.core import verify as _verify


def check_valid(plan):
    if not HAVE_VERIFY:
        pytest.skip("StackMold/core/verify.py does not exist yet: cannot check the plan")
    r = _verify.verify(plan)
    assert r.ok, r.describe()
    return r


def counts(plan):
    c = {"casts": 0, "cures": 0, "sheet_ops": 0, "prop_ops": 0}
    for s in plan.steps:
        op = s["op"]
        if op == "cast":
            c["casts"] += 1
        elif op == "cure":
            c["cures"] += 1
        elif op in ("add_sheets", "remove_sheets"):
            c["sheet_ops"] += 1
        elif op in ("insert_prop", "remove_prop"):
            c["prop_ops"] += 1
    return c


def cast_sets(plan):
    return [set(s["elements"]) for s in plan.steps if s["op"] == "cast"]


# ---------------------------------------------------------------- worked examples

def test_four_layer_optimum(four_layer):
    p = planner.plan(four_layer)
    s = p.summary
    assert s["casts"] == 3 and s["optimal"] is True
    assert s["lower_bound_casts"] == 3 and s["gap"] == 0
    assert s["rules"] == RULES and s["fallback"] is False
    casts = cast_sets(p)
    assert casts == [{"e0"}, {"e2", "e4"}, {"e1", "e3", "e5"}]
    # the all-A-first trap (A1..A4 in one batch, then B) is never produced
    assert not any({"e0", "e5"} <= c for c in casts)
    check_valid(p)


def test_figurine_optimum(figurine):
    p = planner.plan(figurine)
    s = p.summary
    assert s["casts"] == 3 and s["optimal"] is True
    assert s["lower_bound_casts"] == 2 and s["gap"] == 1
    mats = [st_["material"] for st_ in p.steps if st_["op"] == "cast"]
    assert len(set(mats)) == 2      # one colour twice: one cast per colour is impossible
    check_valid(p)


def test_summary_matches_steps(four_layer, figurine):
    for inst in (four_layer, figurine):
        p = planner.plan(inst)
        c = counts(p)
        for k, v in c.items():
            assert p.summary[k] == v
        assert p.steps[-1] == {"op": "demold"}
        assert p.summary["states_explored"] > 0
        assert p.summary["search_ms"] >= 0


def test_volumes_and_cure_minutes(four_layer):
    p = planner.plan(four_layer)
    first = next(s for s in p.steps if s["op"] == "cast")
    # A1 is 20 x 10 mm, 3 mm thick
    assert first["volume_ml"] == pytest.approx(0.6)
    cures = [s["minutes"] for s in p.steps if s["op"] == "cure"]
    assert cures == [240, 240, 240]


def test_lower_bound_chain(four_layer):
    rel = Relations(four_layer)
    s = planner.Search(rel, float("inf"))
    # A1 under B2 under B3 under A4: two casts of A, one of B
    assert s.lower_bound(0) == 3
    # once A1 is cured, B2 + B3 then A2..A4 remain: B under A
    assert s.lower_bound(1 << rel.index["e0"]) == 2


def test_baseline_is_valid(figurine):
    rel = Relations(figurine)
    phases = planner.baseline(rel)
    steps = planner.build_steps(rel, planner.group_cures(rel, phases))
    check_valid(Plan(figurine, steps, {}))
    assert sum(1 for s in steps if s["op"] == "cast") == 12


def test_relations_corner_contact_is_not_touching():
    inst = instances.from_boxes([[("resin_black", 0, 0, 5, 5), ("silicone_blue", 5, 5, 10, 10),
                                  ("silicone_blue", 5, 0, 10, 5)]])
    rel = Relations(inst)
    a, b, c = (rel.index[i] for i in ("e0", "e1", "e2"))
    assert not rel.touch[a] >> b & 1          # corner only
    assert rel.touch[a] >> c & 1 and rel.touch[b] >> c & 1


def test_relations_sheet_cover(four_layer):
    rel = Relations(four_layer)
    i = rel.index
    # B2's right half lies under sheet 2; A4 overhangs sheet 2
    assert rel.blocker(i["e2"]) == 2 and rel.blocker(i["e0"]) == 2 and rel.blocker(i["e5"]) == 5
    assert rel.hb[i["e5"]] == 3
    assert rel.sheet_support[i["e5"]] and not rel.sheet_support[i["e2"]]
    assert rel.above(i["e0"], rel.full) == (1 << i["e1"]) | (1 << i["e2"]) | (1 << i["e3"]) | (1 << i["e4"]) | (1 << i["e5"])


def test_components_booked_when_layers_placed(figurine):
    figurine.components = [Component("led1", "led5", (3, 4))]
    p = planner.plan(figurine)
    check_valid(p)
    k = next(j for j, s in enumerate(p.steps) if s["op"] == "insert_component")
    H = 0
    for s in p.steps[:k]:
        if s["op"] in ("add_sheets", "remove_sheets"):
            H = s["to"]
    assert H > 4
    assert sum(1 for s in p.steps if s["op"] == "insert_component") == 1


def test_cancel_returns_a_valid_plan():
    class Stop(progress.Progress):
        def report(self, done, message=""):
            return False

    inst = random_instances.sized(3, 14, 3, 4)
    p = planner.plan(inst, time_limit=5, progress=Stop())
    check_valid(p)
    assert p.summary["casts"] >= p.summary["lower_bound_casts"]


def test_time_limit_still_gives_valid_plan():
    inst = random_instances.sized(5, 30, 4, 5)
    p = planner.plan(inst, time_limit=0.3)
    check_valid(p)
    assert p.summary["casts"] >= p.summary["lower_bound_casts"]
    assert p.summary["gap"] == p.summary["casts"] - p.summary["lower_bound_casts"]


# ---------------------------------------------------------------- mutations

def _invalid(inst, steps):
    return not _verify.verify(Plan(inst, steps, {})).ok


@pytest.mark.parametrize("name", sorted(instances.LAYERED_EXAMPLES))
def test_mutated_plans_are_rejected(name):
    if not HAVE_VERIFY:
        pytest.skip("StackMold/core/verify.py does not exist yet")
    inst = instances.LAYERED_EXAMPLES[name]()
    p = planner.plan(inst)
    steps = p.steps
    for i in range(len(steps)):
        assert _invalid(inst, steps[:i] + steps[i + 1:]), f"dropping step {i} {steps[i]} went unnoticed"
    rel = Relations(inst)
    for i, s in enumerate(steps):
        if s["op"] != "cast":
            continue
        if i > 0:
            swapped = list(steps)
            swapped[i - 1], swapped[i] = swapped[i], swapped[i - 1]
            assert _invalid(inst, swapped), f"cast {i} swapped with the step before went unnoticed"
        # list a neighbour's element in the cast
        X = 0
        for eid in s["elements"]:
            X |= 1 << rel.index[eid]
        near = 0
        for x in bits(X):
            near |= rel.adj[x]
        near &= ~X
        for j in bits(near):
            bad = dict(s, elements=s["elements"] + [rel.ids[j]])
            assert _invalid(inst, steps[:i] + [bad] + steps[i + 1:])


# ---------------------------------------------------------------- properties

def small_instances(max_layers=5, max_side=3, max_materials=3):
    return st.builds(
        lambda seed, layers, nx, ny, m, fill, coh, dis: random_instances.random_instance(
            seed=seed, layers=layers, grid=(nx, ny), materials=m, fill=fill, coherence=coh,
            dissolvable=dis),
        st.integers(0, 10 ** 6), st.integers(1, max_layers), st.integers(1, max_side),
        st.integers(1, max_side), st.integers(1, max_materials), st.floats(0.3, 1.0),
        st.floats(0.0, 0.9), st.booleans())


def n_elements(inst):
    return sum(len(l.elements) for l in inst.layers)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_instances())
def test_random_plans_pass_the_verifier(inst):
    p = planner.plan(inst, time_limit=2.0)
    r = check_valid(p)
    s = p.summary
    assert s["casts"] >= s["lower_bound_casts"] >= len(inst.used_materials())
    assert s["casts"] == r.counts["casts"] and s["cures"] == r.counts["cures"]
    # every element is cast exactly once
    cast = [e for c in cast_sets(p) for e in c]
    assert sorted(cast) == sorted(e.id for e in inst.elements())
    if s["optimal"]:
        assert s["casts"] <= s["lower_bound_casts"] or s["fallback"] is False


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(small_instances(max_layers=4, max_side=2, max_materials=3))
def test_tiny_instances_match_brute_force(inst):
    assume(n_elements(inst) <= 6)
    p = planner.plan(inst, time_limit=5.0)
    assert p.summary["optimal"] is True
    assert p.summary["casts"] == exhaustive.min_casts(inst)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_instances(max_layers=4, max_side=3, max_materials=3), st.randoms(use_true_random=False))
def test_random_mutations_are_rejected(inst, rnd):
    if not HAVE_VERIFY:
        pytest.skip("StackMold/core/verify.py does not exist yet")
    p = planner.plan(inst, time_limit=2.0)
    steps = p.steps
    # a cast, a cure or an inserted prop left out can never go unnoticed
    for op in ("cast", "cure", "insert_prop"):
        idx = [i for i, s in enumerate(steps) if s["op"] == op]
        if idx:
            i = rnd.choice(idx)
            assert _invalid(inst, steps[:i] + steps[i + 1:]), f"dropped {steps[i]}"
    # a cure moved before its cast
    idx = [i for i, s in enumerate(steps) if s["op"] == "cure"]
    i = rnd.choice(idx)
    swapped = list(steps)
    swapped[i - 1], swapped[i] = swapped[i], swapped[i - 1]
    assert _invalid(inst, swapped)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_instances())
def test_deterministic(inst):
    a = planner.plan(inst, time_limit=5.0)
    b = planner.plan(inst, time_limit=5.0)
    if not (a.summary["optimal"] and b.summary["optimal"]):
        return      # only a finished search is byte-for-byte reproducible
    for p in (a, b):
        p.summary["search_ms"] = 0.0
    assert planfile.dumps(a) == planfile.dumps(b)


def test_deterministic_worked_examples():
    for f in instances.LAYERED_EXAMPLES.values():
        a, b = planner.plan(f()), planner.plan(f())
        a.summary["search_ms"] = b.summary["search_ms"] = 0.0
        assert planfile.dumps(a) == planfile.dumps(b)


def test_plan_round_trips_through_json(figurine):
    p = planner.plan(figurine)
    q = planfile.loads(planfile.dumps(p))
    assert q.steps == p.steps
    check_valid(q)


def _seeded_instances(count, lo, hi):
    out = []
    seed = 0
    while len(out) < count:
        inst = random_instances.random_instance(
            seed=seed, layers=2 + seed % 4, grid=(1 + seed % 3, 2 + (seed // 3) % 2),
            materials=2 + seed % 3, fill=0.8)
        if lo <= n_elements(inst) <= hi:
            out.append(inst)
        seed += 1
    return out


def test_small_instances_match_brute_force_sweep():
    # beyond what hypothesis draws: 7 to 9 elements, 2 to 4 materials
    for inst in _seeded_instances(12, 7, 9):
        p = planner.plan(inst, time_limit=5.0)
        assert p.summary["optimal"] is True
        assert p.summary["casts"] == exhaustive.min_casts(inst)
        check_valid(p)


def test_medium_instances_valid_sweep():
    for seed in range(4):
        inst = random_instances.sized(seed, 12 + 4 * seed, 2 + seed % 3, 4)
        p = planner.plan(inst, time_limit=0.5)
        check_valid(p)
        s = p.summary
        assert s["casts"] >= s["lower_bound_casts"]
        assert s["optimal"] is False or s["fallback"] is False


def test_relations_match_their_definitions():
    # hb, blocker, sheet support and stacking straight from mold-model.md
    for seed in range(12):
        inst = random_instances.random_instance(seed=seed, layers=7, grid=(3, 3), materials=3)
        rel = Relations(inst)
        for i in range(rel.n):
            k, P = rel.layer[i], rel.polys[i]
            outs = [j for j in range(rel.n_layers)
                    if j != k and P.difference(rel.cavities[j]).area > rel.eps_area]
            assert rel.hb[i] == 1 + max([j for j in outs if j < k], default=-1)
            assert rel.blocker(i) == min([j for j in outs if j > k], default=rel.n_layers + 1)
            assert rel.sheet_support[i] == (k == 0 or (k - 1) in outs)
            for j in range(rel.n):
                over = P.intersection(rel.polys[j]).area > rel.eps_area
                stacked = over and rel.layer[j] == k + 1
                assert bool(rel.up[i] >> j & 1) == stacked
                if rel.layer[j] > k:
                    assert bool(rel.above(i, 1 << j)) == over
