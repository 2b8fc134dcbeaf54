"""The large-neighbourhood search over cast sequences (core/lns.py): every
sequence it returns is valid (the planner's phase check and the independent
verifier), never longer than the one it started from, the same for the
same seed, and shorter than a deliberately bad start."""

import pytest

from StackMold.core import instances, lns, planner, random_instances, verify
from StackMold.core.model import Plan
from StackMold.core.relations import Relations

import exhaustive  # tests/core is on sys.path


def _rel(inst):
    return Relations(inst)


def _verified(rel, phases):
    """The sequence written out as steps and checked by the verifier."""
    steps = planner.build_steps(rel, planner.group_cures(rel, phases))
    r = verify.verify(Plan(rel.instance, steps, {}))
    assert r.ok, r.describe()
    return sum(1 for s in steps if s["op"] == "cast")


def _casts(phases):
    return [(ph.material, ph.X) for ph in phases]


def _lb(rel):
    return planner.Search(rel, float("inf")).lower_bound(0)


def _random_cases():
    out = []
    for seed in range(6):
        out.append(random_instances.random_instance(seed=100 + seed, layers=4 + seed % 3, grid=(3, 3),
                                                    materials=2 + seed % 2, fill=0.8))
    for seed in range(3):
        out.append(random_instances.sized(seed, 10 + 3 * seed, 2 + seed % 2, 4))
    return out


def test_lns_plans_verify_and_are_never_worse():
    improved = 0
    for inst in _random_cases():
        rel = _rel(inst)
        base = planner.baseline(rel)
        out, states, found, cancelled = lns.search(rel, base, float("inf"), _lb(rel), seed=3, max_rounds=300)
        assert not cancelled
        assert lns.is_valid(rel, out)
        assert len(out) <= len(base)
        _verified(rel, out)
        improved += len(out) < len(base)
    assert improved >= 5        # the layer-by-layer start is rarely the best


def test_same_seed_same_plan():
    inst = random_instances.sized(2, 16, 3, 4)
    rel = _rel(inst)
    runs = []
    for _ in range(2):
        out, _, _, _ = lns.search(Relations(inst), planner.baseline(rel), float("inf"), 0, seed=7,
                                  max_rounds=250)
        runs.append(_casts(out))
    assert runs[0] == runs[1]


def test_lns_improves_the_layer_by_layer_start_to_the_optimum():
    # figurine: layer by layer casts each material once per layer; the
    # LNS alone (no whole-instance search) reaches the proven optimum
    inst = instances.figurine_layers()
    rel = _rel(inst)
    base = planner.baseline(rel)
    opt = 3         # proven by the brute force (test_planner: test_figurine_optimum)
    assert len(base) > opt
    s = lns.LNS(rel, base, float("inf"), lower_bound=opt, seed=0, max_rounds=5000)
    out = s.run()
    assert len(out) == opt
    assert s.rounds < 5000              # it stopped at the bound, not at the round limit
    assert _verified(rel, out) == opt


def test_random_instances_reach_the_brute_force_optimum():
    # small instances: started layer by layer, the LNS finds the optimum
    # of the reference search on most (it is a heuristic: not on all)
    hit = tried = 0
    seed = 0
    while tried < 8:
        inst = random_instances.random_instance(seed=300 + seed, layers=3 + seed % 2, grid=(2, 2),
                                                materials=2, fill=0.9)
        seed += 1
        n = sum(len(l.elements) for l in inst.layers)
        if not 5 <= n <= 8:
            continue
        tried += 1
        rel = _rel(inst)
        opt = exhaustive.min_casts(inst)
        out, _, _, _ = lns.search(rel, planner.baseline(rel), float("inf"), opt, seed=1, max_rounds=400)
        assert len(out) >= opt
        hit += len(out) == opt
        _verified(rel, out)
    assert hit >= 6


def test_moves_keep_the_sequence_valid():
    inst = random_instances.sized(1, 12, 3, 4)
    rel = _rel(inst)
    s = lns.LNS(rel, planner.baseline(rel), float("inf"), 0, seed=0)
    seq = s.best
    got = []
    for a in range(len(seq)):
        for b in range(a + 1, min(len(seq), a + 4)):
            if seq[a].material == seq[b].material:
                got.append(s.merge(seq, a, b))
    for c in range(0, len(seq), 3):
        got.append((s.dissolve(seq, c) or (None,))[0])
    got.append(s.window(seq, 2, 8, 2000))
    got.append(s.pull(seq, 1, 4, 2000))
    got.append(s.restart(seq, len(seq) // 2, 2000))
    got = [g for g in got if g is not None]
    assert len(got) > 5
    for g in got:
        assert lns.is_valid(rel, g)
        assert len(g) <= len(seq)
    _verified(rel, min(got, key=len))


def test_invalid_sequences_are_refused():
    # the check every move's result goes through: casting a layer before
    # the one under it, or an element twice, is refused
    inst = instances.figurine_layers()
    rel = _rel(inst)
    base = planner.baseline(rel)
    assert lns.is_valid(rel, base)
    assert not lns.is_valid(rel, list(reversed(base)))
    assert not lns.is_valid(rel, base[:-1])
    checker = planner.Search(rel, float("inf"))
    swapped = _casts(base)
    swapped[0], swapped[-1] = swapped[-1], swapped[0]
    assert lns.replay(rel, checker, swapped) is None
    # an invalid start is returned as it is, not searched from
    bad = list(reversed(base))
    out, states, found, _ = lns.search(rel, bad, float("inf"), 0, max_rounds=50)
    assert out == bad and states == 0 and found is None


def test_sub_searches_stop_at_their_state_budget():
    inst = random_instances.sized(3, 20, 3, 4)
    rel = _rel(inst)
    s = lns.BudgetSearch(rel, float("inf"), complete=True, max_states=50)
    assert s.run(incumbent=planner.baseline(rel)) is False
    assert s.timed_out and s.states <= 52


def test_plan_records_when_the_best_was_found():
    for inst in (instances.figurine_layers(), random_instances.sized(2, 14, 3, 4)):
        p = planner.plan(inst, time_limit=1.0)
        s = p.summary
        assert 0.0 <= s["best_found_ms"] <= s["search_ms"]
        assert verify.verify(p).ok


def test_plan_uses_the_lns_on_a_large_instance():
    # beyond COMPLETE_UP_TO the plan comes from the chunked descent and
    # the LNS: valid, and never worse than the descent alone
    inst = random_instances.sized(1, 40, 4, 4)
    rel = _rel(inst)
    assert rel.n > planner.COMPLETE_UP_TO
    p = planner.plan(inst, time_limit=1.0)
    assert verify.verify(p).ok
    assert p.summary["casts"] < len(planner.baseline(rel))
