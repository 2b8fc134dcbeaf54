"""Pins over several casts (castability rule 5): a pin hanging from a
hold-down bar is out again after its cure, so a later cast at the same
stack height needs the island pinned again, and a new pin keeps clear of
the pins standing in the sheets it crosses. A real part with a painted
patch (featuretype.STEP, a sphere of silicone) has both: many loose discs
over three stack heights."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "benchmarks"))


@pytest.fixture(scope="module")
def plan():
    import gap_instances
    from StackMold.core import planner
    inst = gap_instances.build("featuretype-sphere")
    return planner.plan(inst, time_limit=2.0)


def test_the_plan_verifies_under_mold_model_2(plan):
    from StackMold.core import verify
    r = verify.verify(plan)
    assert r.ok, r.reason
    assert r.rules == "mold-model/2"


def test_no_two_standing_pins_share_a_sheet_hole(plan):
    """Pins present at once never overlap in a sheet both cross (the
    verifier checks it at each insert too; this checks the pin list)."""
    from shapely.geometry import Point
    pins = plan.instance.extra.get("pins") or []
    assert len(pins) > 4
    by_id = {p["id"]: p for p in pins}
    standing = set()
    for st in plan.steps:
        if st["op"] == "insert_pin":
            new = by_id[st["id"]]
            a = Point(*new["xy"]).buffer(0.5 * new["diameter"])
            for oid in standing:
                o = by_id[oid]
                if max(o["layers"][0], new["layers"][0]) <= min(o["layers"][1], new["layers"][1]):
                    assert a.intersection(Point(*o["xy"]).buffer(0.5 * o["diameter"])).area < 1e-6, (oid, new["id"])
            standing.add(st["id"])
        elif st["op"] == "remove_pin":
            standing.discard(st["id"])


def test_a_recast_at_the_same_height_pins_the_island_again(plan):
    """Some island is pinned by two different bar pins: its first pin came
    out after its cure, and a later cast floods it again."""
    pins = plan.instance.extra.get("pins") or []
    spots = {}
    for p in pins:
        if p.get("anchor") == "bar":
            spots.setdefault((round(p["xy"][0], 1), round(p["xy"][1], 1)), []).append(p["id"])
    assert any(len(v) > 1 for v in spots.values())
