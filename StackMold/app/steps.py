"""What the mold looks like at each step of a plan: sheets in the box, props
in place, what is liquid, what has cured. Used by the step player. Plain
Python over a model.Plan (the verifier checks legality; this only replays)."""

from dataclasses import dataclass, field


@dataclass
class StepState:
    index: int                  # step index in plan.steps (-1 = before the first step)
    op: str
    height: int                 # H: sheets 0..H-1 are in the box
    props: frozenset            # element ids propped
    liquid: frozenset           # cast, not cured
    solid: frozenset            # cured
    casting: frozenset = field(default_factory=frozenset)   # cast in this very step
    components: frozenset = field(default_factory=frozenset)
    demolded: bool = False


def replay(plan):
    """[StepState] after each step, preceded by the empty box (index -1)."""
    H = 0
    props, liquid, solid, comps = set(), set(), set(), set()
    demolded = False
    out = [StepState(-1, "start", 0, frozenset(), frozenset(), frozenset())]
    for i, s in enumerate(plan.steps):
        op = s.get("op")
        casting = frozenset()
        if op in ("add_sheets", "remove_sheets"):
            H = int(s["to"])
        elif op == "insert_prop":
            props.add(s["element"])
        elif op == "remove_prop":
            props.discard(s["element"])
        elif op == "cast":
            casting = frozenset(s.get("elements", []))
            liquid |= casting
        elif op == "cure":
            solid |= liquid
            liquid = set()
        elif op in ("insert_component", "insert_fixture"):
            # a fixture step names the fixture (an occupant of the plan): show its component
            occ = {o.id: o.component for o in getattr(plan.instance, "occupants", []) or []}
            comps.add(occ.get(s.get("id")) or s.get("id"))
        elif op == "demold":
            demolded = True
            H = 0
        out.append(StepState(i, op, H, frozenset(props), frozenset(liquid), frozenset(solid),
                             casting, frozenset(comps), demolded))
    return out


def middle_cast(plan):
    """Index of the cast step nearest the middle of the plan (for previews)."""
    casts = [i for i, s in enumerate(plan.steps) if s.get("op") == "cast"]
    if not casts:
        return len(plan.steps) // 2
    return casts[len(casts) // 2]
