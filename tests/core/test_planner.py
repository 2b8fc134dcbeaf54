"""The planner: worked examples, validity under the independent verifier,
optimality against a brute force on tiny instances, determinism."""

import importlib.util

import pytest
from hypothesis import given, settings, assume, HealthCheck, strategies as st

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
    # one cast per colour would pour one colour whole first, with nothing
    # else cured, and neither can be: the bound sees it
    assert s["lower_bound_casts"] == 3 and s["gap"] == 0
    mats = [st_["material"] for st_ in p.steps if st_["op"] == "cast"]
    assert len(set(mats)) == 2      # one colour twice: one cast per colour is impossible
    rel = Relations(figurine)
    for m in rel.materials:
        ph, _ = planner.Search(rel, float("inf")).phase(0, rel.mat_mask[m], 0, m)
        assert ph is None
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

def _invalid(inst, steps, summary=None):
    return not _verify.verify(Plan(inst, steps, dict(summary or {}))).ok


@pytest.mark.parametrize("name", sorted(instances.LAYERED_EXAMPLES))
def test_mutated_plans_are_rejected(name):
    if not HAVE_VERIFY:
        pytest.skip("StackMold/core/verify.py does not exist yet")
    inst = instances.LAYERED_EXAMPLES[name]()
    p = planner.plan(inst)
    steps = p.steps
    # the rules the plan claims (and the seals it was checked for), not its counts
    claims = {k: p.summary[k] for k in ("rules", "seals") if k in p.summary}
    for i in range(len(steps)):
        assert _invalid(inst, steps[:i] + steps[i + 1:], claims), f"dropping step {i} {steps[i]} went unnoticed"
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
    opt = exhaustive.min_casts(inst)
    assert p.summary["casts"] == opt
    assert p.summary["lower_bound_casts"] <= opt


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
        p.summary["search_ms"] = p.summary["best_found_ms"] = 0.0
    assert planfile.dumps(a) == planfile.dumps(b)


def test_deterministic_worked_examples():
    for f in instances.LAYERED_EXAMPLES.values():
        a, b = planner.plan(f()), planner.plan(f())
        a.summary["search_ms"] = b.summary["search_ms"] = 0.0
        a.summary["best_found_ms"] = b.summary["best_found_ms"] = 0.0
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
        opt = exhaustive.min_casts(inst)
        assert p.summary["casts"] == opt
        assert p.summary["lower_bound_casts"] <= opt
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
            # capped: some element of another material in layer k+1 rests on
            # i alone (no sheet under it, nothing else of layer k overlapping)
            on_i_alone = [j for j in range(rel.n) if rel.layer[j] == k + 1
                          and rel.material[j] != rel.material[i]
                          and P.intersection(rel.polys[j]).area > rel.eps_area
                          and rel.polys[j].difference(rel.cavities[k]).area <= rel.eps_area
                          and not any(rel.layer[g] == k and g != i
                                      and rel.polys[g].intersection(rel.polys[j]).area > rel.eps_area
                                      for g in range(rel.n))]
            assert bool(rel.capped >> i & 1) == bool(on_i_alone)


# ---------------------------------------------------------------- scale and bounds

def _capped_instance():
    # layer 0: a0 | a1 side by side; layer 1: b exactly on a0 (nothing else
    # under it), a2 on a1. b can only be propped on a cured a0, so a0 is
    # cast before layer 1 is placed: material a needs two casts although
    # all of it is one connected group
    A, B = instances.A, instances.B
    return instances.from_boxes([[(A, 0, 0, 10, 10), (A, 10, 0, 20, 10)],
                                 [(B, 0, 0, 10, 10), (A, 10, 0, 20, 10)]])


def test_capped_element_tightens_the_bound():
    inst = _capped_instance()
    rel = Relations(inst)
    assert rel.capped == 1 << rel.index["e0"]
    assert planner.Search(rel, float("inf")).lower_bound(0) == 3
    p = planner.plan(inst)
    check_valid(p)
    assert p.summary["casts"] == 3 == exhaustive.min_casts(inst)
    assert p.summary["optimal"] is True and p.summary["gap"] == 0


def test_capped_element_strands_once_covered():
    # the capped instance and, on sheet 1, a separate piece c of layer 2:
    # once c is cured the stack cannot come down below 2, so a0 could only
    # be cast with b propped on an empty a0. Its group of material a still
    # reaches layer 1, so only the capped rule sees the dead end
    A, B = instances.A, instances.B
    inst = instances.from_boxes([[(A, 0, 0, 10, 10), (A, 10, 0, 20, 10)],
                                 [(B, 0, 0, 10, 10), (A, 10, 0, 20, 10)],
                                 [(A, 25, 0, 35, 10)]])
    rel = Relations(inst)
    s = planner.Search(rel, float("inf"))
    c = 1 << rel.index["e4"]
    assert rel.hb[rel.index["e4"]] == 2
    assert s.stranded(c, 2, rel.full)
    assert not s.stranded(0, 0, rel.full)
    ph = s.phase(0, c, 0, A)[0]
    assert ph is not None and ph.hmin == 2
    assert all(not (m.X & c) for m in s.moves(0, 0, rel.full, None))
    p = planner.plan(inst)
    check_valid(p)
    assert p.summary["casts"] == exhaustive.min_casts(inst) == p.summary["lower_bound_casts"]
    # c is cast after a0
    order = [st_["elements"] for st_ in p.steps if st_["op"] == "cast"]
    assert next(i for i, x in enumerate(order) if "e0" in x) < next(i for i, x in enumerate(order) if "e4" in x)


def _closed_naive(rel, ready):
    idx = bits(ready)
    out = []
    for pick in range(1, 1 << len(idx)):
        X = 0
        for j, e in enumerate(idx):
            if pick >> j & 1:
                X |= 1 << e
        if all(not (rel.down[e] & ready & ~X) for e in bits(X)):
            out.append(X)
    return sorted(out)


def test_closed_sets_match_enumeration():
    tried = 0
    for seed in range(30):
        inst = random_instances.random_instance(seed=seed, layers=4, grid=(2, 3), materials=2, coherence=0.8)
        rel = Relations(inst)
        s = planner.Search(rel, float("inf"))
        for m in rel.materials:
            ready = s._ready(0, m, rel.full)
            if not ready or _popcount(ready) > 12:
                continue
            want = _closed_naive(rel, ready)
            assert sorted(s._closed_sets(ready, 10 ** 6)) == want
            # the cap: None exactly when there are more sets than it allows
            for cap in (len(want) - 1, len(want)):
                got = s._closed_sets(ready, cap)
                assert (got is None) == (len(want) > cap)
            tried += 1
    assert tried > 10


def _popcount(x):
    return bin(x).count("1")


def _covers_once(rel, phases):
    seen = 0
    for ph in phases:
        assert not (seen & ph.X)
        seen |= ph.X
    assert seen == rel.full


def test_chunked_dive_is_valid():
    inst = random_instances.sized(2, 30, 3, 4)
    rel = Relations(inst)
    phases, states, fell, cancelled = planner.chunked_dive(rel, float("inf"), 7)
    assert fell == 0 and not cancelled and states > 0
    _covers_once(rel, phases)
    assert len(phases) < len(planner.baseline(rel))
    steps = planner.build_steps(rel, planner.group_cures(rel, phases))
    check_valid(Plan(inst, steps, {}))
    # out of time from the start: every chunk goes layer by layer, still valid
    phases, _, fell, _ = planner.chunked_dive(rel, 0.0, 7)
    assert fell == 5
    _covers_once(rel, phases)
    check_valid(Plan(inst, planner.build_steps(rel, planner.group_cures(rel, phases)), {}))


def test_large_instance_plan():
    # beyond COMPLETE_UP_TO: the chunked descent, then stretches re-planned
    inst = random_instances.sized(1, 40, 4, 4)
    assert n_elements(inst) > planner.COMPLETE_UP_TO
    p = planner.plan(inst, time_limit=2.0)   # a loaded machine still gets past the first descent
    check_valid(p)
    s = p.summary
    rel = Relations(inst)
    assert s["lower_bound_casts"] <= s["casts"] < len(planner.baseline(rel))
    assert s["gap"] == s["casts"] - s["lower_bound_casts"]


def test_no_time_still_gives_a_plan():
    for inst in (random_instances.sized(4, 12, 3, 4), random_instances.sized(1, 40, 4, 4)):
        p = planner.plan(inst, time_limit=0.0)
        check_valid(p)
        assert p.summary["casts"] >= p.summary["lower_bound_casts"]


def test_relations_on_gridded_sections():
    # sliced sections carry a fixed precision grid: the relations are the
    # same as on the plain geometry, and the plan is too
    import shapely
    from StackMold.core.model import Element, Layer, Instance
    inst = random_instances.random_instance(seed=7, layers=6, grid=(3, 3), materials=3)
    grid = Instance(inst.sheet_thickness, inst.outline, inst.materials, [
        Layer(l.index, l.z0, l.z1, [Element(e.id, e.layer, e.material, shapely.set_precision(e.polygon, 1e-6))
                                    for e in l.elements]) for l in inst.layers])
    a, b = Relations(inst), Relations(grid)
    assert shapely.get_precision(b.polys).max() == 0.0
    for name in ("touch", "up", "down", "hb", "sheet_support", "capped"):
        assert getattr(a, name) == getattr(b, name)
    pa, pb = planner.plan(inst), planner.plan(grid)
    assert pa.steps == pb.steps
    check_valid(pb)


def test_cancel_large_instance_returns_a_valid_plan():
    class Stop(progress.Progress):
        def report(self, done, message=""):
            return False

    inst = random_instances.sized(1, 40, 4, 4)
    p = planner.plan(inst, time_limit=5, progress=Stop())
    check_valid(p)
    assert p.summary["casts"] >= p.summary["lower_bound_casts"]


def test_bound_never_above_brute_force_wide_sweep():
    # the bound's one-pour-each rule (figurine) must not claim more casts
    # than exist: 150 more tiny instances against the reference
    seed, checked = 0, 0
    while checked < 150:
        inst = random_instances.random_instance(seed=5000 + seed, layers=2 + seed % 4,
                                                grid=(1 + seed % 3, 2 + (seed // 3) % 2),
                                                materials=2 + seed % 3, fill=0.8)
        seed += 1
        if not 3 <= n_elements(inst) <= 9:
            continue
        checked += 1
        opt = exhaustive.min_casts(inst)
        assert planner.Search(Relations(inst), float("inf")).lower_bound(0) <= opt, 5000 + seed - 1
        assert planner.plan(inst, time_limit=5.0).summary["casts"] == opt, 5000 + seed - 1
