"""The plan as a numbered list of instructions a mold maker follows."""

from . import occupants as _occupants
from .fabrication.labels import sheet_label
from .model import Plan


def _sheet_range(a, b):
    # the engraved ids, as on the sheets and in the manual
    return f"sheet {sheet_label(a)}" if a == b else f"sheets {sheet_label(a)}-{sheet_label(b)}"


def _fmt_min(minutes):
    minutes = float(minutes)
    if minutes >= 120:
        return f"{minutes / 60:g} h"
    return f"{minutes:g} min"


def step_lines(plan: Plan):
    """One human sentence per step, in order (same length as plan.steps)."""
    inst = plan.instance
    elements = inst.element_map()
    comps = {c.id: c for c in inst.components}
    H = 0
    out = []
    for s in plan.steps:
        op = s.get("op")
        if op == "add_sheets":
            to = int(s["to"])
            out.append(f"Add {_sheet_range(H, to - 1)} to the box (stack height {to})")
            H = to
        elif op == "remove_sheets":
            to = int(s["to"])
            out.append(f"Lift {_sheet_range(to, H - 1)} off the stack (stack height {to})")
            H = to
        elif op in ("insert_prop", "remove_prop"):
            e = elements.get(s.get("element"))
            where = f" into layer {e.layer}" if (e and op == "insert_prop") else (f" from layer {e.layer}" if e else "")
            verb = "Insert prop" if op == "insert_prop" else "Remove prop"
            out.append(f"{verb} {s.get('element')}{where}")
        elif op == "cast":
            ids = list(s.get("elements", []))
            mat = inst.materials.get(s.get("material"))
            layers = sorted({elements[i].layer for i in ids if i in elements})
            vol = s.get("volume_ml")
            if vol is None:
                vol = sum(elements[i].polygon.area * (inst.layers[elements[i].layer].z1 - inst.layers[elements[i].layer].z0)
                          for i in ids if i in elements) / 1000.0
            mass = f", {vol * mat.density_g_per_ml:.1f} g" if mat else ""
            span = (f"layer {layers[0]}" if len(layers) == 1 else f"layers {layers[0]}-{layers[-1]}") if layers else ""
            pot = f"; pot life {mat.pot_life_minutes:g} min" if mat else ""
            out.append(f"Cast {vol:.1f} ml{mass} of {s.get('material')} into {', '.join(ids)} ({span}){pot}")
        elif op == "cure":
            out.append(f"Let it cure {_fmt_min(s.get('minutes', 0))} before touching the mold")
        elif op in _occupants.OPS and _occupants.all_occupants(inst).get(s.get("id")) is not None:
            out.append(_occupants.describe_step(s, inst))
        elif op in ("insert_component", "insert_fixture"):
            c = comps.get(s.get("id"))
            kind = f" ({c.kind})" if c else ""
            out.append(f"Place component {s.get('id')}{kind} in its fixture")
        elif op == "demold":
            out.append("Demold: lift the stack out of the box and break the sheets away along the grid lines")
        elif op == "seal":
            itf = list(s.get("interface") or ["?", "?"]) + ["?", "?"]
            out.append(f"Seal the cured {itf[0]} where {itf[1]} will touch it: {s.get('product', 'a barrier coat')}")
        else:
            out.append(f"{op}")
    return out


def bound_text(summary):
    """How far the plan's cast count may be from the fewest possible:
    "proven optimal", or "not proven minimal: at least 9, gap 3" (the
    proven lower bound and casts - bound)."""
    sm = summary or {}
    if sm.get("optimal"):
        return "proven optimal"
    if sm.get("proven"):
        return "fewest casts proven, but not every castability rule is kept"
    casts, lb = sm.get("casts"), sm.get("lower_bound_casts")
    if isinstance(casts, int) and isinstance(lb, int) and not isinstance(lb, bool):
        return f"not proven minimal: at least {lb}, gap {casts - lb}"
    return "not proven optimal"


def describe_plan(plan: Plan):
    lines = [f"{i + 1:3d}. {t}" for i, t in enumerate(step_lines(plan))]
    sm = plan.summary
    if sm:
        lines.append("")
        lines.append(f"{sm.get('casts', plan.count('cast'))} casts ({bound_text(sm)}), "
                     f"{sm.get('cures', plan.count('cure'))} cures, "
                     f"{sm.get('sheet_ops', plan.count('add_sheets', 'remove_sheets'))} sheet operations, "
                     f"{sm.get('prop_ops', plan.count('insert_prop', 'remove_prop'))} prop operations"
                     + (f"; search {sm['search_ms']:.0f} ms" if isinstance(sm.get("search_ms"), (int, float)) else ""))
        if sm.get("fallback"):
            lines.append("The search did not finish: this is the layer-group fallback plan.")
        bonds = sorted({(b.get("cast"), b.get("cured")) for b in sm.get("no_bond") or [] if isinstance(b, dict)})
        if bonds:
            lines.append("Joints that do not bond (prime or key them, see the manual): "
                         + "; ".join(f"{m} on cured {n}" for m, n in bonds))
    return "\n".join(lines)
