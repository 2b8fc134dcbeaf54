"""report.json: what the mold takes (stock, cut length, laser time,
material per cast) and how long the whole job is expected to take.

The time model is deliberately simple and stated here once: a vector cut
speed for sheet stock, a pierce time per closed contour, an engrave
speed, and minutes per handling step at the bench.
"""

import json
import math

from ..model import RULES
from .nesting import cut_length

CUT_SPEED = 10.0          # mm/s, 3 mm plywood/acrylic at full power
ENGRAVE_SPEED = 80.0      # mm/s, vector engraving
PIERCE_S = 0.5            # s per closed contour (and per perforation dash)
MINUTES = {               # minutes at the bench per step
    "add_sheet": 1.0, "remove_sheet": 1.0, "insert_prop": 1.0, "remove_prop": 1.5,
    "cast": 10.0, "insert_component": 3.0, "insert_fixture": 3.0, "demold": 20.0,
    "seal": 40.0,           # brush a barrier coat on, two coats, let it dry
}
DIGITS = 3
# plan.extra key of the advisor's chart when --direction auto chose the
# direction: written as orientation.svg, kept out of plan.json
ORIENTATION_CHART = "orientation_chart_svg"
ORIENTATION_FILE = "orientation.svg"


def _round(x):
    if isinstance(x, float):
        if not math.isfinite(x):
            return None
        v = round(x, DIGITS)
        return 0.0 if v == 0 else v
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v) for v in x]
    return x


def laser_stats(stock_sheets, t):
    per = []
    total_cut = total_eng = 0.0
    total_s = 0.0
    for st in stock_sheets:
        cut = eng = 0.0
        contours = 0
        for pid in sorted(st.paths):
            c, e = cut_length(st.paths[pid])
            cut += c
            eng += e
            contours += len(st.paths[pid].cut) + len(st.paths[pid].perforate)
        seconds = cut / CUT_SPEED + eng / ENGRAVE_SPEED + contours * PIERCE_S
        per.append({"sheet": st.index + 1, "parts": len(st.placements),
                    "cut_length_mm": cut, "engrave_length_mm": eng, "contours": contours,
                    "used_area_mm2": st.used_area,
                    "utilisation": st.used_area / (st.width * st.height),
                    "estimated_minutes": seconds / 60.0})
        total_cut += cut
        total_eng += eng
        total_s += seconds
    return per, total_cut, total_eng, total_s / 60.0


def bench_minutes(plan):
    m = 0.0
    h = 0
    for s in plan.steps:
        op = s.get("op")
        if op == "add_sheets":
            m += MINUTES["add_sheet"] * max(0, int(s.get("to", h)) - h)
            h = int(s.get("to", h))
        elif op == "remove_sheets":
            m += MINUTES["remove_sheet"] * max(0, h - int(s.get("to", h)))
            h = int(s.get("to", h))
        else:
            m += MINUTES.get(op, 0.0)
    return m


def cure_minutes(plan, casts=None):
    """Minutes of curing: each cure step's own minutes, else the slowest
    material standing liquid at that cure."""
    inst = plan.instance
    total = 0.0
    liquid = []
    for s in plan.steps:
        op = s.get("op")
        if op == "cast":
            liquid.append(s.get("material"))
        elif op == "cure":
            if isinstance(s.get("minutes"), (int, float)):
                total += float(s["minutes"])
            else:
                total += max((inst.materials[m].cure_minutes for m in liquid if m in inst.materials),
                             default=0.0)
            liquid = []
    return total


def build_report(mold, plan, options, stock_sheets, files):
    inst = plan.instance
    per, cut, eng, laser_min = laser_stats(stock_sheets, mold.thickness)
    bench = bench_minutes(plan)
    cure = cure_minutes(plan)
    kinds = {}
    for p in mold.parts:
        kinds[p.kind] = kinds.get(p.kind, 0) + 1
    mats = {}
    for c in mold.casts:
        m = mats.setdefault(c["material"], {"volume_ml": 0.0, "mix_ml": 0.0, "mix_g": 0.0, "casts": 0})
        m["volume_ml"] += c["volume_ml"]
        m["mix_ml"] += c["mix_ml"]
        m["mix_g"] += c["mix_g"]
        m["casts"] += 1
    dissolvable = {}
    for p in mold.by_kind("dissolvable"):
        dissolvable[p.material] = dissolvable.get(p.material, 0.0) + p.extra["volume_ml"]
    stock_area = sum(st.width * st.height for st in stock_sheets)
    parts_area = sum(p.profile.geom.area for p in mold.laser_parts())
    total = laser_min + bench + cure
    report = {
        "format": "stackmold-report/1",
        "rules": RULES,
        "counts": {
            "layers": len(inst.layers),
            "sheets": len(inst.layers),
            "sheet_pieces": kinds.get("sheet", 0),
            "props": kinds.get("prop", 0),
            "brackets": kinds.get("bracket", 0),
            "box_panels": kinds.get("box_base", 0) + kinds.get("box_wall", 0),
            "fixtures": kinds.get("fixture", 0),
            "inserts": kinds.get("insert", 0),
            "dissolvable_fills": kinds.get("dissolvable", 0),
            "small_parts": sum(1 for p in mold.laser_parts() if p.small),
            "vents": len(mold.vents),
            "steps": len(plan.steps),
            "casts": plan.count("cast"),
            "cures": plan.count("cure"),
            "sheet_ops": plan.count("add_sheets", "remove_sheets"),
            "prop_ops": plan.count("insert_prop", "remove_prop"),
        },
        "laser": {
            "stock_sheets": len(stock_sheets),
            "bed_mm": [float(options.bed[0]), float(options.bed[1])],
            "stock_thickness_mm": float(mold.thickness),
            "kerf_mm": float(options.kerf),
            "stock_area_mm2": stock_area,
            "parts_area_mm2": parts_area,
            "material_used": parts_area / stock_area if stock_area else 0.0,
            "cut_length_mm": cut,
            "engrave_length_mm": eng,
            "estimated_minutes": laser_min,
            "per_sheet": per,
        },
        "casts": [{k: c[k] for k in ("cast", "material", "elements", "stack_height", "volume_ml",
                                      "mix_ml", "mix_g", "pot_life_minutes", "cure_minutes", "vents")}
                  for c in mold.casts],
        "materials": {k: mats[k] for k in sorted(mats)},
        "dissolvable_ml": {k: dissolvable[k] for k in sorted(dissolvable)},
        "spillage": float(options.spillage),
        "time": {
            "laser_minutes": laser_min,
            "bench_minutes": bench,
            "cure_minutes": cure,
            "total_minutes": total,
            "total_hours": total / 60.0,
        },
        "summary": _steady(plan.summary),
        **orientation_block(plan, files),
        "warnings": list(mold.warnings),
        "files": sorted(files),
        "parts": part_records(mold, stock_sheets),
    }
    return _round(report)


def part_records(mold, stock_sheets):
    """One record per part, what a read-back of the files needs: where its
    laser paths lie on which stock sheet (turn by 90 degrees if `rotated`,
    then shift by dx, dy), its cut area and colour, the face engraved."""
    where = {pl.part_id: pl for st in stock_sheets for pl in st.placements}
    out = []
    for p in mold.parts:
        rec = {"id": p.id, "kind": p.kind, "layer": p.layer, "color": p.color}
        pl = where.get(p.id)
        if pl is not None:
            rec.update({"stock": pl.stock + 1, "rotated": bool(pl.rotated), "dx": float(pl.dx), "dy": float(pl.dy),
                        "area_mm2": float(p.profile.geom.area)})
            holes = (p.extra or {}).get("holes_area")
            if holes:
                rec["holes_mm2"] = float(holes)    # the layer's vents, slots and cut-outs
            face = (p.extra or {}).get("engraved_face")
            if face:
                rec["engraved_face"] = face
        if p.kind in ("pin", "bar"):
            rec["pin"] = p.extra.get("pin")      # the plan's pin it is, for the read-back
        if p.kind == "pin":
            rec.update({"diameter_mm": p.extra["diameter_mm"], "length_mm": p.extra["length_mm"],
                        "xy": list(p.extra["xy"]), "z0": p.extra["z0"]})
        out.append(rec)
    return out


def _timing(key):
    return key.endswith(("_ms", "_s", "_seconds")) or key in ("elapsed", "seconds")


def _steady(summary):
    """The plan summary without how long the search took: a build is the
    same file whether the plan came quickly or slowly."""
    return {k: v for k, v in sorted((summary or {}).items()) if not _timing(k)}


def without_timings(plan):
    """The plan as plan.json holds it: no search times, and no chart (that is orientation.svg)."""
    from dataclasses import replace
    return replace(plan, summary=_steady(plan.summary),
                   extra={k: v for k, v in plan.extra.items() if k != ORIENTATION_CHART})


def orientation_block(plan, files=()):
    """{"orientation": ...} when the advisor chose the cast direction: the
    direction, its casts and cures, the candidates tried, what +Z would need
    and the chart's file; else {}."""
    o = (plan.summary or {}).get("orientation")
    if not o:
        return {}
    o = dict(o)
    if ORIENTATION_FILE in files:
        o["chart"] = ORIENTATION_FILE
    return {"orientation": o}


def dumps(report):
    return json.dumps(report, indent=1, sort_keys=False, allow_nan=False) + "\n"
