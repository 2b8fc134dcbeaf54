"""Lower bounds on the cast count (core/bounds.py): never above the fewest
casts found by the brute force (tests/core/exhaustive.py), tight on most
tiny instances (so a bound made one too high fails here), and what the
planner reports with them."""

import random

import pytest

from StackMold.core import bounds, instances, planner, random_instances, validate
from StackMold.core.relations import Relations

import exhaustive  # tests/core is on sys.path


def n_elements(inst):
    return sum(len(l.elements) for l in inst.layers)


def _sweep_instance(seed):
    """Tiny random instances, mixed shapes (no fill: quick brute force)."""
    r = random.Random(seed)
    return random_instances.random_instance(
        seed=seed, layers=r.randint(3, 6), grid=(r.randint(1, 2), r.randint(2, 3)),
        materials=r.randint(2, 3), fill=r.uniform(0.5, 0.9), coherence=r.uniform(0.4, 0.9),
        dissolvable=False)


def _overhang_instance(seed):
    """Taller, sparser ones (with fill), where elements overhang sheets."""
    r = random.Random(seed - 1)
    return random_instances.random_instance(
        seed=seed, layers=r.randint(3, 7), grid=(r.randint(1, 3), r.randint(2, 3)),
        materials=r.randint(2, 3), fill=r.uniform(0.4, 0.9), coherence=r.uniform(0.3, 0.9),
        dissolvable=r.random() < 0.5)


_CASES = None


def _cases():
    """(seed, instance, optimum) for 60 tiny instances, computed once."""
    global _CASES
    if _CASES is None:
        out = []
        seed = 0
        while len(out) < 60:
            inst = _sweep_instance(seed)
            if 4 <= n_elements(inst) <= 8:
                out.append((seed, inst, exhaustive.min_casts(inst)))
            seed += 1
        _CASES = out
    return _CASES


def _check(name, f):
    """f(rel, opt) is never above the optimum, and meets it on most."""
    tight = 0
    for seed, inst, opt in _cases():
        got = f(Relations(inst), opt)
        assert got <= opt, f"{name} {got} above the optimum {opt} (seed {seed})"
        tight += got == opt
    # tight on most: one too many anywhere would fail above
    assert tight >= 0.8 * len(_cases()), (name, tight)
    return tight


def test_chain_bound_never_above_optimum():
    _check("chain", lambda rel, opt: bounds.chain_bound(rel)[0])


def test_window_bound_never_above_optimum():
    _check("window", lambda rel, opt: bounds.window_bound(rel)[0])


def test_combined_bound_never_above_optimum():
    _check("combined", lambda rel, opt: bounds.combined_bound(rel))


def test_slot_model_never_above_optimum():
    # with room to spare (K above the optimum) and with too few slots
    # (K below: it must not claim more than K + 1)
    def f(rel, opt):
        got = [bounds.mip_bound(rel, K, 5.0)[0] for K in (opt + 2, opt - 1)]
        assert got[1] is None or got[1] <= opt
        return got[0]
    _check("slot model", f)


def test_root_bound_never_above_optimum():
    _check("root", lambda rel, opt: bounds.root_bound(rel, 0, 5.0)[0])


def test_slot_model_proves_one_more_when_too_few_slots():
    # with one slot fewer than the optimum there is no assignment, on the
    # instances where the relaxation is exact (most)
    proved = 0
    for seed, inst, opt in _cases()[:20]:
        rel = Relations(inst)
        got, status = bounds.mip_bound(rel, opt - 1, 5.0)
        if status == "infeasible":
            assert got == opt
            proved += 1
    assert proved >= 15


@pytest.mark.parametrize("seed", [196])
def test_window_tightening_beats_the_search_bound(seed):
    # a capped column of silicone carries a resin element; the silicone
    # beside that element, stacked on the column, belongs to its group, but
    # the column is cast alone first, so its top cannot reach higher than
    # its own layer: three tops of silicone (the search's bound sees two)
    inst = _overhang_instance(seed)
    rel = Relations(inst)
    opt = exhaustive.min_casts(inst)
    old = planner.Search(rel, float("inf")).lower_bound(0)
    st = bounds.Structure(rel)
    assert bounds.window_bound(rel, st)[0] == bounds.combined_bound(rel, st) == opt == old + 1


def test_hmin_orders_elements():
    # a on layer 0 alone (its group ends at layer 0) and c on layer 2 lying
    # on sheet 1: once c is cured the stack never comes below 2, so a is
    # cast first (c and everything stacked on it after)
    A, B = instances.A, instances.B
    inst = instances.from_boxes([[(A, 0, 0, 10, 10), (B, 20, 0, 30, 10)],
                                 [(B, 20, 0, 30, 10)],
                                 [(B, 15, 0, 30, 10)],
                                 [(A, 15, 0, 30, 10)]])
    rel = Relations(inst)
    st = bounds.Structure(rel)
    a, c, top = rel.index["e0"], rel.index["e3"], rel.index["e4"]
    assert rel.hb[c] == 2 and st.reach[a] == 0
    assert st.before[c] >> a & 1 and st.after[a] >> top & 1
    assert bounds.chain_bound(rel, st)[1][A] == 2
    assert bounds.root_bound(rel, 0, 5.0)[0] <= exhaustive.min_casts(inst)


def test_slot_windows_follow_the_chains():
    seed, inst, opt = next(c for c in _cases() if c[2] >= 3)
    rel = Relations(inst)
    st = bounds.Structure(rel)
    est, lst, longest = bounds.slot_windows(rel, st, opt)
    assert all(1 <= est[e] <= lst[e] <= opt for e in st.elems)
    # too few slots for the longest chain: no assignment at all
    assert bounds.slot_model(rel, st, longest - 1) is None


def test_root_bound_keeps_what_is_known_and_stays_below_a_plan():
    seed, inst, opt = _cases()[0]
    rel = Relations(inst)
    assert bounds.root_bound(rel, opt, 1.0)[0] == opt
    assert bounds.root_bound(rel, 0, 1.0, upper=opt)[0] <= opt


# ---------------------------------------------------------------- planner

def test_finished_search_reports_its_cast_count_as_bound():
    for seed, inst, opt in _cases()[:15]:
        p = planner.plan(inst, time_limit=5.0)
        s = p.summary
        assert s["proven"] is True and s["casts"] == opt
        assert s["lower_bound_casts"] == s["casts"] and s["gap"] == 0
        assert validate.summary_problem(s, s["casts"]) is None


def test_unproven_plan_keeps_the_bound_and_the_gap():
    inst = random_instances.sized(1, 40, 4, 4)
    p = planner.plan(inst, time_limit=0.5)
    s = p.summary
    assert s["lower_bound_casts"] <= s["casts"]
    assert s["gap"] == s["casts"] - s["lower_bound_casts"]
    assert s["proven"] is (s["gap"] == 0) or s["proven"] is True


def test_search_stops_at_its_target():
    # a target the search can reach: it stops at the first plan meeting it
    seed, inst, opt = next(c for c in _cases() if c[2] >= 3)
    rel = Relations(inst)
    s = planner.Search(rel, float("inf"))
    s.target = opt + 5
    assert s.run(incumbent=None) is False
    assert s.best_casts <= opt + 5
    full = planner.Search(rel, float("inf"))
    assert full.run() is True and full.best_casts == opt


def test_summary_checks_proven_bound():
    s = {"casts": 5, "lower_bound_casts": 4, "optimal": False, "proven": True, "gap": 1}
    assert "proven" in validate.summary_problem(s, 5)
    s.update(lower_bound_casts=5, gap=0)
    assert validate.summary_problem(s, 5) is None
    s.update(gap=2)
    assert "gap" in validate.summary_problem(s, 5)


def test_report_says_the_gap_unless_proven():
    from StackMold.core import describe
    assert describe.bound_text({"casts": 12, "lower_bound_casts": 9, "optimal": False}) == \
        "not proven minimal: at least 9, gap 3"
    assert describe.bound_text({"casts": 9, "lower_bound_casts": 9, "optimal": True, "proven": True}) == \
        "proven optimal"
    assert "proven" in describe.bound_text({"casts": 9, "lower_bound_casts": 9, "optimal": False, "proven": True})
    inst = random_instances.sized(1, 40, 4, 4)
    p = planner.plan(inst, time_limit=0.3)
    text = describe.describe_plan(p)
    s = p.summary
    if s["proven"]:
        assert f"{s['casts']} casts (" in text
    else:
        assert f"{s['casts']} casts (not proven minimal: at least {s['lower_bound_casts']}, gap {s['gap']})" in text


def test_props_have_to_come_out():
    # 12 elements, 5 layers: without the rule that a prop next to a cast
    # must come out again, four slots are not needed; with it the bound is
    # 4, what the planner's (verified) plan needs and what the brute force
    # finds (about 20 s, so not run here)
    r = random.Random(255)
    inst = random_instances.random_instance(
        seed=255, layers=r.randint(5, 9), grid=(r.randint(2, 4), r.randint(2, 4)), materials=r.randint(2, 3),
        fill=r.uniform(0.3, 0.7), coherence=r.uniform(0.5, 0.95), dissolvable=False)
    rel = Relations(inst)
    assert bounds.combined_bound(rel) == 3
    assert bounds.mip_bound(rel, 3, 5.0, props=False) == (3, "optimal")
    assert bounds.mip_bound(rel, 3, 5.0) == (4, "infeasible")
    p = planner.plan(inst, time_limit=5.0)
    from StackMold.core import verify
    assert verify.verify(p).ok
    assert p.summary["casts"] == 4 == p.summary["lower_bound_casts"]
