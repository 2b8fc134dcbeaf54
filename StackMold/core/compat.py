"""Materials that do not mix (castability rule 8).

A cast of M that touches cured N, where N is in M's `inhibited_by` (by
name, kind or cure system: platinum silicone against polyurethane, for
one), does not cure at the interface: the plan needs a `seal` step on that
interface, a barrier coat whose product the library names. A `no_bond`
interface is legal; it is reported with the manual's advice.

Touching means: elements of one layer sharing an edge, or elements of
adjacent layers overlapping. Everything here is a pure function of the
plan: `with_seals(plan) -> plan` for the planner, `seal_problem` for the
verifier's `seal` step and `contact_problem` for its check of the casts.
"""

from dataclasses import replace

from shapely.strtree import STRtree

from .materials import matches

SEAL = "seal"
EDGE = 1e-3        # mm of shared edge below which two elements only meet at a point
AREA = 1e-3        # mm^2 of overlap below which adjacent-layer elements do not touch
NO_BOND_ADVICE = ("the two do not stick together: brush the cured surface with the primer its maker sells for "
                  "this pair, or key the joint mechanically (an undercut or holes the next cast flows through)")


def _casts(steps):
    return [(i, s) for i, s in enumerate(steps) if s.get("op") == "cast"]


def contacts(plan):
    """[{"cast": step index, "material": M, "cured": N, "pairs": [(a, b)]}]:
    for each cast, the cured materials its elements touch (elements cast
    earlier in the plan), with the element pairs that touch."""
    inst = plan.instance
    emap = inst.element_map()
    by_layer = {}
    for e in inst.elements():
        by_layer.setdefault(e.layer, []).append(e)
    trees = {k: (STRtree([e.polygon for e in es]), es) for k, es in by_layer.items()}
    cured, liquid = {}, {}      # element id -> step index of its cast
    out = []
    for i, s in enumerate(plan.steps or []):
        if s.get("op") == "cure":
            cured.update(liquid)
            liquid = {}
        if s.get("op") != "cast":
            continue
        mat = s.get("material")
        found = {}
        for eid in s.get("elements", []):
            a = emap.get(eid)
            if a is None:
                continue
            for k in (a.layer - 1, a.layer, a.layer + 1):
                if k not in trees:
                    continue
                tree, es = trees[k]
                for j in tree.query(a.polygon):
                    b = es[int(j)]
                    if b.id not in cured or b.id == a.id:
                        continue
                    if k == a.layer:
                        shared = a.polygon.boundary.intersection(b.polygon.boundary.buffer(1e-6)).length
                        if shared < EDGE:
                            continue
                    elif a.polygon.intersection(b.polygon).area < AREA:
                        continue
                    found.setdefault(b.material, []).append((a.id, b.id))
        for n in sorted(found):
            out.append({"cast": i, "material": mat, "cured": n, "pairs": found[n]})
        for eid in s.get("elements", []):
            liquid[eid] = i
    return out


def _material(inst, name):
    return inst.materials.get(name)


def inhibits(inst, cured, cast):
    """Whether cured material `cured` stops `cast` curing where they touch."""
    m, n = _material(inst, cast), _material(inst, cured)
    return bool(m and n and matches(n, m.inhibited_by))


def no_bond(inst, cured, cast):
    m, n = _material(inst, cast), _material(inst, cured)
    if not (m and n) or inst.is_dissolvable(m.name) or inst.is_dissolvable(n.name):
        return False      # a dissolvable fill is meant to come away
    return matches(n, m.no_bond) or matches(m, n.no_bond)


def _cast_of(steps, eid):
    for i, s in _casts(steps):
        if eid in s.get("elements", []):
            return i
    return None


def with_seals(plan):
    """The plan with a `seal` step wherever a cast touches a cured material
    that inhibits it: right after the cure that hardened that material's
    touching elements (its surface is then open to the brush), once per
    interface. The summary counts the seals and lists the no-bond
    interfaces. A plan that already has its seals is returned unchanged."""
    inst = plan.instance
    steps = list(plan.steps or [])
    found = contacts(plan)
    inserts = {}      # insert before this index -> [seal steps]
    bonds = []
    for c in found:
        n, m = c["cured"], c["material"]
        if no_bond(inst, n, m):
            bonds.append({"cured": n, "cast": m, "cast_step": c["cast"],
                          "elements": sorted({b for _, b in c["pairs"]})})
        if not inhibits(inst, n, m):
            continue
        last = max(_cast_of(steps, b) for _, b in c["pairs"])
        if _sealed(steps, n, m, last, c["cast"]):
            continue
        at = next((j + 1 for j in range(last + 1, c["cast"]) if steps[j].get("op") == "cure"), c["cast"])
        pending = inserts.setdefault(at, [])
        if any(p["interface"] == [n, m] for p in pending):
            continue
        pending.append({"op": SEAL, "interface": [n, m], "product": inst.materials[m].seal or
                        "a barrier coat recommended by the maker of " + m,
                        "elements": sorted({b for _, b in c["pairs"]})})
    if not inserts and not bonds and "seals" in (plan.summary or {}):
        return plan
    new = []
    for j, s in enumerate(steps):
        new.extend(inserts.get(j, []))
        new.append(s)
    new.extend(inserts.get(len(steps), []))
    summary = dict(plan.summary or {})
    summary["seals"] = sum(1 for s in new if s.get("op") == SEAL)
    if bonds:
        summary["no_bond"] = [{"cured": b["cured"], "cast": b["cast"], "elements": b["elements"]} for b in bonds]
    return replace(plan, steps=new, summary=summary)


def _sealed(steps, cured, cast, after, before):
    return any(s.get("op") == SEAL and list(s.get("interface") or []) == [cured, cast]
               for s in steps[after + 1:before])


def seal_problem(inst, step, solid_materials):
    """Why a `seal` step is malformed or pointless, or None.
    solid_materials: materials that are cured in the mold at that step."""
    itf = step.get("interface")
    if not (isinstance(itf, list) and len(itf) == 2 and all(isinstance(x, str) for x in itf)):
        return "seal needs 'interface': [cured material, material cast next]"
    for name in itf:
        if name not in inst.materials:
            return f"seal names material {name}, which this instance does not use"
    if itf[0] not in solid_materials:
        return f"seal on cured {itf[0]}, but nothing of {itf[0]} is cured in the mold yet: seal after its cure"
    return None


def contact_problem(plan):
    """(step index, reason) of the first cast that touches a cured material
    inhibiting it with no seal on that interface since that material was
    cast; None when every such contact is sealed."""
    inst = plan.instance
    steps = list(plan.steps or [])
    for c in contacts(plan):
        n, m = c["cured"], c["material"]
        if not inhibits(inst, n, m):
            continue
        last = max(_cast_of(steps, b) for _, b in c["pairs"])
        if _sealed(steps, n, m, last, c["cast"]):
            continue
        a, b = c["pairs"][0]
        why = inst.materials[m].cure_system or m
        product = inst.materials[m].seal or "a barrier coat"
        return c["cast"], (f"{m} is poured against cured {n} ({a} touches {b}); {n} inhibits the {why} cure "
                           f"of {m}, which stays tacky there: seal that surface first, with a step "
                           f"{{\"op\": \"seal\", \"interface\": [\"{n}\", \"{m}\"]}} after {n} has cured "
                           f"({product})")
    return None


def no_bond_interfaces(plan):
    """[(cured, cast, advice)] of the no-bond interfaces in the plan."""
    seen = []
    for c in contacts(plan):
        key = (c["cured"], c["material"])
        if key not in seen and no_bond(plan.instance, *key):
            seen.append(key)
    return [(n, m, NO_BOND_ADVICE) for n, m in seen]
