"""manual/index.html: the casting procedure for the bench, one page with
everything inline (no scripts, no external files).

One section per plan step: what to do by engraved id, a drawing of the
stack after the step (a top view, layers painted bottom to top so the top
sheet hides what it covers, and a side section through the layers), the
amounts to mix for casts, and a checklist. Then the cut list, the
small-part catalog and the time estimate.
"""

import math
from .. import occupants as _occupants
from html import escape

from shapely.geometry import box, LineString, Polygon
from shapely.ops import unary_union

from . import labels as L
from .svg import drawing_svg, num

SHEET_FILL = "#e8d9b5"
PROP_FILL = "#9aa0a8"
EMPTY_FILL = "#ffffff"
CAST_STROKE = "#d00000"
FIXTURE_FILL = "#3a9a4a"

CSS = """
body{font-family:sans-serif;max-width:60em;margin:1em auto;padding:0 1em;color:#222}
h1{font-size:1.6em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em}
section.step{margin:1.5em 0;padding:.5em 1em;border:1px solid #ddd;border-radius:6px;page-break-inside:avoid}
section.step.cast{border-color:#d00000}
.drawings{display:flex;gap:1em;flex-wrap:wrap;align-items:flex-start}
.drawings figure{margin:0}.drawings svg{width:22em;height:auto;border:1px solid #eee;background:#fafafa}
figcaption{font-size:.8em;color:#555}
table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}
ul.checklist{list-style:none;padding-left:.5em}ul.checklist li::before{content:"\\2610  "}
.mix{background:#fff4f0;padding:.4em .8em;border-left:4px solid #d00000}
.warn{background:#fff8d0;padding:.4em .8em;border-left:4px solid #c0a000}
.catalog svg{width:100%;height:auto;border:1px solid #eee}
"""


def _h(x):
    return escape(str(x))


def _fmt(x, digits=1):
    return num(round(float(x), digits))


class _Stack:
    def __init__(self, mold, plan):
        self.mold = mold
        self.plan = plan
        self.inst = plan.instance
        self.emap = self.inst.element_map()
        self.sheet_labels = {}
        self._sheet_region = {}     # layer -> outline minus its cavity
        self._spans = {}            # (element id, section y) -> [(x0, x1)]
        for p in mold.by_kind("sheet"):
            self.sheet_labels.setdefault(p.layer, []).append(p.label)

    def color(self, material):
        m = self.inst.materials.get(material)
        return m.color if m else "#888888"

    def fixtures_in(self, step_index):
        """Fixtures whose component went in at or before this step."""
        done = {s.get("id") for s in self.plan.steps[:step_index + 1]
                if s.get("op") in ("insert_component", "insert_fixture")}
        occ = _occupants.all_occupants(self.inst)
        done |= {occ[i].component for i in list(done) if i in occ and occ[i].component}
        return [fx for cid, fx in sorted(self.mold.fixtures.items()) if cid in done]

    def top_view(self, h, state, highlight, title, fixtures=(), vent_cast=None):
        """What you see looking down into the box: each layer only where
        every sheet and filled compartment above it leaves it open."""
        inst = self.inst
        R = inst.outline
        items = [(R, EMPTY_FILL, "#999999", 1.0, "base")]
        open_ = R
        for k in range(min(h, len(inst.layers)) - 1, -1, -1):
            if open_.is_empty:
                break
            layer = inst.layers[k]
            if k not in self._sheet_region:    # the same for every step's drawing
                self._sheet_region[k] = R.difference(inst.cavity(k))
            sheet = _clip(self._sheet_region[k], open_, R)
            if not sheet.is_empty and sheet.area > 1e-6:
                items.append((sheet, SHEET_FILL, "#a08850", 1.0, "sheet"))
            see_through = []
            for e in layer.elements:
                vis = _clip(e.polygon, open_, R)
                if vis.is_empty or vis.area <= 1e-6:
                    continue
                s = state.get(e.id, "empty")
                if s == "prop":
                    items.append((vis, PROP_FILL, "#555555", 1.0, "prop"))
                elif s == "solid":
                    items.append((vis, self.color(e.material), "#333333", 0.55, "solid"))
                elif s == "liquid":
                    items.append((vis, self.color(e.material), "#333333", 0.9, "liquid"))
                else:
                    see_through.append(vis)
            open_ = unary_union(see_through) if see_through else Polygon()
        for fx in fixtures:
            foot = unary_union([p for k, p in fx.cutouts.items() if k < h])
            if not foot.is_empty:
                items.append((foot, FIXTURE_FILL, "#1a5a2a", 0.8, "fixture"))
        for eid in highlight:
            e = self.emap.get(eid)
            if e is not None:
                items.append((e.polygon.boundary, "none", CAST_STROKE, 1.0, "highlight"))
        from shapely.geometry import Point
        for v in self.mold.vents:
            # only the vents of the cast this step is for (rule 9): the others
            # are not open at this height, or not yet
            if vent_cast is not None and v["cast"] != vent_cast:
                continue
            if "blocked_by" not in v and v["layer"] + 1 < h:
                items.append((Point(v["x"], v["y"]).buffer(v["diameter"] / 2, quad_segs=8),
                              "#000000", "#000000", 0.8, "vent"))
        return drawing_svg(items, stroke=0.25, title=title)

    def side_view(self, h, state, highlight, title):
        """Section through the layers at the height of the highlighted
        elements (else the outline's middle), seen from the front."""
        inst = self.inst
        R = inst.outline
        minx, miny, maxx, maxy = R.bounds
        ys = [self.emap[e].polygon.representative_point().y for e in highlight if e in self.emap]
        y = sum(ys) / len(ys) if ys else 0.5 * (miny + maxy)
        cut = LineString([(minx - 1, y), (maxx + 1, y)])
        items = []
        t_draw = max(inst.sheet_thickness, (maxx - minx) / (3.0 * max(1, len(inst.layers))))
        for k, layer in enumerate(inst.layers):
            z0 = k * t_draw
            row = box(minx, z0, maxx, z0 + t_draw)
            placed = k < h
            items.append((row, SHEET_FILL if placed else "#ffffff", "#a08850" if placed else "#cccccc",
                          1.0 if placed else 0.4, "sheet" if placed else "absent"))
            for e in layer.elements:
                key = (e.id, y)
                if key not in self._spans:     # steps with the same section line share it
                    seg = e.polygon.intersection(cut)
                    self._spans[key] = [] if seg.is_empty else \
                        [(part.bounds[0], part.bounds[2]) for part in getattr(seg, "geoms", [seg]) if part.length > 0]
                for x0, x1 in self._spans[key]:
                    r = box(x0, z0, x1, z0 + t_draw)
                    s = state.get(e.id, "empty")
                    if not placed and s == "empty":
                        items.append((r, "#ffffff", "#dddddd", 0.3, "absent"))
                    elif s == "prop":
                        items.append((r, PROP_FILL, "#555555", 1.0, "prop"))
                    elif s in ("solid", "liquid"):
                        items.append((r, self.color(e.material), "#333333", 0.55 if s == "solid" else 0.9, s))
                    else:
                        items.append((r, EMPTY_FILL, "#777777", 1.0, "empty"))
                    if e.id in highlight:
                        items.append((r.boundary, "none", CAST_STROKE, 1.0, "highlight"))
            items.append(("text", maxx + 1.0, z0 + 0.15 * t_draw, 0.7 * t_draw, L.sheet_label(k)))
        return drawing_svg(items, stroke=0.2, title=title)


def _clip(geom, window, outline):
    """geom ∩ window, without the overlay when the window is the whole
    outline (nothing above) or their boxes are apart."""
    if window is outline:
        return geom
    a, b = geom.bounds, window.bounds
    if a[0] > b[2] or b[0] > a[2] or a[1] > b[3] or b[1] > a[3]:
        return Polygon()
    return geom.intersection(window)


def _sheet_list(stack, layers):
    out = []
    for k in layers:
        out.extend(stack.sheet_labels.get(k, [L.sheet_label(k)]))
    return out


def _step_text(stack, st, mold, casts_by_step, fixtures_by_comp):
    """(title, html paragraphs, checklist items) for one step."""
    op = st.step.get("op")
    s = st.step
    inst = stack.inst
    paras, checks = [], []
    if op == "add_sheets":
        ks = list(range(st.h_before, st.h_after))
        names = _sheet_list(stack, ks)
        title = f"Add sheet{'s' if len(ks) > 1 else ''} {', '.join(L.sheet_label(k) for k in ks)}"
        paras.append(f"Place {len(names)} piece{'s' if len(names) > 1 else ''} on top of the stack, "
                     f"engraved side up, bottom one first: <b>{_h(', '.join(names))}</b>.")
        paras += _face_down_note(mold, ks)
        islands = [n for n in names if "." in n]
        if islands:
            paras.append(f"Islands {_h(', '.join(islands))} are loose: set each into its hole in the sheet of the same number.")
        for cid, fx in fixtures_by_comp.items():
            if any(fx.layers[0] <= k <= fx.layers[1] for k in ks):
                paras.append(f"Sheets over fixture {_h(L.fixture_label(cid))} have its cut-out; lower them around it.")
        checks = [f"{n} placed, flush with the box" for n in names]
    elif op == "remove_sheets":
        ks = list(range(st.h_before - 1, st.h_after - 1, -1))
        names = _sheet_list(stack, ks)
        title = f"Lift sheet{'s' if len(ks) > 1 else ''} {', '.join(L.sheet_label(k) for k in ks)}"
        paras.append(f"Take off the brackets, then lift <b>{_h(', '.join(names))}</b>, top one first, straight up. "
                     "Props of those layers stay in place.")
        checks = [f"{n} lifted" for n in names]
    elif op in ("insert_prop", "remove_prop"):
        e = stack.emap.get(s.get("element"))
        lab = L.prop_label(s.get("element"))
        k = e.layer if e else "?"
        if op == "insert_prop":
            title = f"Insert prop {lab}"
            paras.append(f"Drop prop <b>{_h(lab)}</b> (layer {k}) into its compartment in sheet "
                         f"{_h(L.sheet_label(k) if e else '?')}, engraved side up, flat on what is below.")
            paras += _prop_note(mold, s.get("element"))
            checks = [f"prop {lab} seated flat"]
        else:
            title = f"Remove prop {lab}"
            paras.append(f"Pull prop <b>{_h(lab)}</b> (layer {k}) straight up out of its compartment.")
            checks = [f"prop {lab} out, compartment clean"]
    elif op == "cast":
        c = casts_by_step.get(st.index, {})
        m = inst.materials.get(s.get("material"))
        mname = s.get("material")
        els = s.get("elements", [])
        h = st.h_before
        title = f"Cast {mname} into {', '.join(els)}"
        brackets = [p.label for p in mold.by_kind("bracket") if p.extra.get("stack_height") == h]
        if brackets:
            paras.append(f"Clamp the stack of {h} sheet{'s' if h > 1 else ''} with brackets "
                         f"<b>{_h(', '.join(brackets))}</b>: slide each down its slots, then along until its jaws grip.")
            paras += _wedge_note(mold, h)
            checks.append("brackets on, stack squeezed")
        paras.append(f'<div class="mix">Mix <b>{_fmt(c.get("mix_ml", 0.0), 1)} ml</b> '
                     f'(<b>{_fmt(c.get("mix_g", 0.0), 1)} g</b>) of <b>{_h(mname)}</b>'
                     + (f' ({_h(m.description)})' if m and m.description else "")
                     + f'; that is {_fmt(c.get("volume_ml", 0.0), 2)} ml plus {_fmt(100 * stack.plan_spillage, 0)}% '
                     f'for spillage. Pot life {_fmt(m.pot_life_minutes if m else 0, 0)} min; '
                     f'cure {_fmt(m.cure_minutes if m else 0, 0)} min.</div>')
        layers = sorted({stack.emap[e].layer for e in els if e in stack.emap})
        paras.append(f"Pour slowly into compartment{'s' if len(els) > 1 else ''} <b>{_h(', '.join(els))}</b> "
                     f"(layer{'s' if len(layers) > 1 else ''} {_h(', '.join(str(k) for k in layers))}, outlined in red) "
                     f"until level with the top of sheet {_h(L.sheet_label(h - 1))}.")
        vents = [v for v in mold.vents if v["cast"] == c.get("cast")]
        if vents:
            paras.append(f"{len(vents)} vent hole{'s' if len(vents) > 1 else ''} let the air out "
                         "(black dots); pour until material shows in each.")
            checks.append("material showing in every vent")
        checks = [_prepared(m, mname, c.get("mix_ml", 0.0))] + checks + \
            [f"compartment {e} filled" for e in els]
        paras += _cast_notes(m, mname, c, stack)
    elif op == "cure":
        minutes = s.get("minutes")
        title = "Cure"
        if not isinstance(minutes, (int, float)):
            minutes = max((inst.materials[x.get("material")].cure_minutes for x in _liquid_casts(stack, st)
                           if x.get("material") in inst.materials), default=0)
        paras.append(f"Leave the mold untouched for <b>{_fmt(minutes, 0)} min</b> until the cast is firm.")
        checks = ["cast firm to the touch"]
    elif op in _occupants.OPS and _occupants.all_occupants(inst).get(s.get("id")) is not None:
        title, paras, checks = _occupant_text(s, inst)
        paras, checks = paras + _bar_note(mold, s), checks + _bar_checks(mold, s)
    elif op in ("insert_component", "insert_fixture"):
        cid = s.get("id")
        fx = fixtures_by_comp.get(cid)
        title = f"Insert component {cid}"
        if fx:
            paras.append(f"Press component <b>{_h(cid)}</b> ({_h(fx.kind)}) into printed fixture "
                         f"<b>{_h(L.fixture_label(cid))}</b> and set the fixture into its cut-outs in sheets "
                         f"{_h(', '.join(L.sheet_label(k) for k in range(fx.layers[0], fx.layers[1] + 1)))}.")
        else:
            paras.append(f"Place component <b>{_h(cid)}</b> where the model shows it.")
        checks = [f"{cid} seated, wires led out"]
    elif op == "seal":
        itf = list(s.get("interface") or ["?", "?"]) + ["?", "?"]
        title = f"Seal the cured {itf[0]}"
        paras.append(f"Brush <b>{_h(s.get('product', 'a barrier coat'))}</b> on the cured {_h(itf[0])} "
                     f"({_h(', '.join(s.get('elements', [])))}) where {_h(itf[1])} will touch it: {_h(itf[0])} "
                     f"stops {_h(itf[1])} curing on contact. Let it dry before the next step.")
        checks = [f"{itf[0]} surface sealed and dry"]
    elif op == "demold":
        title = "Demold"
        paras.append("Take off the brackets, lift the sheets from the top, and break the frame pieces away "
                     "along the engraved grid lines. Pull out the islands.")
        if mold.by_kind("dissolvable"):
            paras.append("Melt or dissolve the fill (" + _h(", ".join(sorted({p.material for p in mold.by_kind('dissolvable')})))
                         + ") out of the part.")
            paras += _fill_out_notes(inst, sorted({p.material for p in mold.by_kind("dissolvable")}))
        paras.append("Trim the vent sprues flush.")
        checks = ["part out", "sprues trimmed"]
    else:
        title = op or "step"
        paras.append(_h(s))
    return title, paras, checks


def _liquid_casts(stack, st):
    out = []
    for s in stack.plan.steps[:st.index]:
        if s.get("op") == "cast":
            out.append(s)
        elif s.get("op") == "cure":
            out = []
    return out


def manual_html(mold, plan, options, stock_sheets, report, catalog_svg, placements_by_part):
    stack = _Stack(mold, plan)
    stack.plan_spillage = options.spillage
    stack.options = options
    casts_by_step = {c["step"]: c for c in mold.casts}
    fixtures_by_comp = dict(sorted(mold.fixtures.items()))
    counts = report["counts"]
    tm = report["time"]
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           "<title>StackMold casting manual</title>", f"<style>{CSS}</style>", "</head>", "<body>",
           "<h1>Casting manual</h1>",
           f'<p id="summary">{counts["sheets"]} sheets of {_fmt(mold.thickness, 2)} mm, {counts["props"]} props, '
           f'{counts["casts"]} casts, {counts["cures"]} cures, {len(plan.steps)} steps. '
           f'Estimated total time <b>{_fmt(tm["total_hours"], 1)} h</b> '
           f'(laser {_fmt(tm["laser_minutes"], 0)} min, bench {_fmt(tm["bench_minutes"], 0)} min, '
           f'curing {_fmt(tm["cure_minutes"], 0)} min).</p>']
    out += _orientation_section(plan, report)
    if mold.warnings:
        out.append('<div class="warn"><b>Check first:</b><ul>' +
                   "".join(f"<li>{_h(w)}</li>" for w in mold.warnings) + "</ul></div>")
    # materials to have ready
    out.append('<h2 id="materials">Materials</h2><table><tr><th>material</th><th>casts</th>'
               '<th>mix (ml)</th><th>mix (g)</th></tr>')
    for name, m in report["materials"].items():
        out.append(f"<tr><td>{_h(name)}</td><td>{m['casts']}</td><td>{_fmt(m['mix_ml'], 1)}</td>"
                   f"<td>{_fmt(m['mix_g'], 1)}</td></tr>")
    out.append("</table>")
    out += _prepare_section(mold, plan, options)
    out.append('<h2 id="steps">Steps</h2>')
    for st in mold.history:
        op = st.step.get("op")
        title, paras, checks = _step_text(stack, st, mold, casts_by_step, fixtures_by_comp)
        highlight = st.step.get("elements", []) if op == "cast" else (
            [st.step.get("element")] if op in ("insert_prop", "remove_prop") else [])
        h = st.h_after if op != "remove_sheets" else st.h_before
        state = st.after
        n = st.index + 1
        out.append(f'<section class="step {escape(op or "")}" id="step-{n}" data-op="{escape(op or "")}">')
        out.append(f"<h3>Step {n}: {_h(title)}</h3>")
        out.extend(f"<p>{p}</p>" if not p.startswith("<div") else p for p in paras)
        out.append('<div class="drawings">')
        vc = next((c["cast"] for c in mold.casts if c["step"] >= st.index), None)
        out.append(f'<figure class="top">{stack.top_view(h, state, highlight, f"step {n} top view", stack.fixtures_in(st.index), vc)}'
                   f"<figcaption>Top view of the stack ({h} sheet{'s' if h != 1 else ''})</figcaption></figure>")
        out.append(f'<figure class="side">{stack.side_view(h, state, highlight, f"step {n} section")}'
                   "<figcaption>Section through the layers</figcaption></figure>")
        out.append("</div>")
        if checks:
            out.append('<ul class="checklist">' + "".join(f"<li>{_h(c)}</li>" for c in checks) + "</ul>")
        out.append("</section>")
    # cut list
    out.append('<h2 id="cutlist">Cut list</h2><table><tr><th>label</th><th>part</th><th>stock sheet</th>'
               "<th>size (mm)</th><th>small</th></tr>")
    for p in sorted(mold.laser_parts(), key=lambda p: (placements_by_part[p.id].stock, p.id)):
        pl = placements_by_part[p.id]
        b = p.profile.geom.bounds
        out.append(f"<tr><td>{_h(p.label)}</td><td>{_h(p.name)}</td><td>{pl.stock + 1}</td>"
                   f"<td>{_fmt(b[2] - b[0], 1)} x {_fmt(b[3] - b[1], 1)}</td><td>{'yes' if p.small else ''}</td></tr>")
    out.append("</table>")
    printed = mold.print_parts()
    if printed:
        out.append('<h2 id="print">Printed parts</h2><ul>' +
                   "".join(f"<li>{_h(p.label)}: {_h(p.name)} (print/{_h(p.id)}.stl)</li>" for p in printed) + "</ul>")
    out.append('<h2 id="catalog">Small-part catalog</h2>')
    out.append(f'<div class="catalog">{catalog_svg}</div>' if catalog_svg else
               "<p>Every part carries its engraved label.</p>")
    out.append('<h2 id="time">Time estimate</h2><table>')
    for k in ("laser_minutes", "bench_minutes", "cure_minutes", "total_minutes"):
        out.append(f"<tr><td>{_h(k.replace('_', ' '))}</td><td>{_fmt(tm[k], 0)}</td></tr>")
    out.append("</table>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _occupant_text(s, inst):
    """Title, paragraphs and checks of placing or taking out a fixture,
    printed insert or pin (castability rules 4 and 5)."""
    o = _occupants.all_occupants(inst)[s["id"]]
    line = _occupants.describe_step(s, inst)
    if s["op"].startswith("remove_"):
        return f"Take out {o.id}", [_h(line) + "."], [f"{o.id} out"]
    paras = [_h(line) + "."]
    if o.kind == "fixture":
        paras.append("Lower it straight down through the cut-outs until it sits on the sheet below; the "
                     "component's inner half stands in the empty compartment and is cast in.")
        checks = [f"{o.component} seated in {o.id}", "wires led out over the top", "nothing in its compartment"]
        title = f"Place fixture {o.id}"
    elif o.kind == "insert":
        paras.append("Put it in now, after the props of these compartments are out and before the cast: it "
                     "gives the cast its true surface. Pour through its hole; trim the stub after demolding.")
        checks = [f"{o.id} seated, no gap under its lip"]
        title = f"Place printed insert {o.id}"
    else:
        paras.append("The loose pieces it passes would float up in the cast: push it right down into its "
                     "anchor, so that the pieces are held.")
        checks = [f"{o.id} down to its anchor, pieces flat"]
        title = f"Place pin {o.id}"
    return title, paras, checks


def _bar_of(mold, s):
    if s.get("op") != "insert_pin":
        return None
    return next((p for p in mold.by_kind("bar") if (p.extra or {}).get("pin") == s.get("id")), None)


def _bar_note(mold, s):
    """The hold-down bar of a pin: which part it is and how it stays put."""
    bar = _bar_of(mold, s)
    if bar is None:
        return []
    pin = next((p for p in mold.by_kind("pin") if (p.extra or {}).get("pin") == s.get("id")), None)
    x = bar.extra
    hold = max(50, int(math.ceil(float(x.get("hold_g", 0)) / 50.0)) * 50)
    return [f"Lay hold-down bar <b>{_h(bar.label)}</b> ({_fmt(x.get('length_mm', 0), 0)} mm, cut with the sheets) "
            f"on top of sheet {_h(L.sheet_label(bar.layer))}, its outer end on the frame of the sheet against the "
            f"box wall, and push pin <b>{_h(pin.label if pin else s.get('id'))}</b> through its hole. Clamp the "
            f"outer end to the frame or weigh it down with at least {hold} g: the loose pieces would lift "
            f"{_fmt(x.get('uplift_g', 0), 1)} g."]


def _bar_checks(mold, s):
    bar = _bar_of(mold, s)
    return [f"bar {bar.label} flat on the frame, held down"] if bar is not None else []


def catalog_svg(mold, width=180.0, real_mm=False):
    """Contours and ids of the parts too small to carry a label, the
    hold-down bars (kept with the pins they hold) and the bought steel
    pins, laid out in rows (mm), or '' when there are none."""
    small = [p for p in mold.laser_parts() if p.small or p.kind == "bar"]
    pins = list(getattr(mold, "pins", []) or [])
    if not small and not pins:
        return ""
    from shapely import affinity
    items = []
    x = y = 0.0
    row_h = 0.0
    for p in sorted(small, key=lambda p: p.id):
        g = p.profile.geom
        b = g.bounds
        w, h = b[2] - b[0], b[3] - b[1]
        if x > 0 and x + w > width:
            x, y = 0.0, y - row_h - 8.0
            row_h = 0.0
        g2 = affinity.translate(g, x - b[0], y - b[1])
        items.append((g2, "#f4f4f4", "#000000", 1.0, "part"))
        items.append(("text", x, y - 4.0, 3.0, p.label))
        x += max(w, 12.0) + 6.0
        row_h = max(row_h, h)
    # bought steel pins (castability rule 5), drawn to size with their length
    from shapely.geometry import box as _box
    for pin in pins:
        d, ln = float(pin["diameter"]), float(pin["length"])
        if x > 0 and x + d > width:
            x, y = 0.0, y - row_h - 8.0
            row_h = 0.0
        items.append((_box(x, y, x + d, y + ln), "#d0d0d0", "#000000", 1.0, "part"))
        items.append(("text", x, y - 4.0, 3.0, f"{pin['id']} steel pin {d:g} x {ln:g} mm"))
        x += 40.0
        row_h = max(row_h, ln)
    return drawing_svg(items, stroke=0.2, title="small parts", real_mm=real_mm)


# ------------------------------------------- castability rule 9: what the maker does

def _option(options, name):
    from ..castability import THRESHOLDS
    return getattr(options, name, THRESHOLDS[name])


def _prepare_section(mold, plan, options):
    """Before the first cast: seal and release the stock, release on every
    prop, and the joints that will not bond."""
    from ..materials import SHEET_STOCK
    from ..compat import NO_BOND_ADVICE
    stock_name = getattr(options, "sheet_material", "plywood")
    stock = SHEET_STOCK.get(stock_name, SHEET_STOCK["plywood"])
    out = ['<h2 id="prepare">Before the first cast</h2>', "<ol>"]
    if stock["porous"]:
        out.append(f"<li><b>Seal</b> every sheet, prop and bracket ({_h(stock_name)} is porous: a cast soaks in "
                   f"and locks the sheet to the part): {_h(stock['seal'])}.</li>")
    out.append(f"<li><b>Release</b>: {_h(stock['release'])}. Give every prop the same release on all its faces "
               "each time before it goes in.</li>")
    face_down = [p.label for p in mold.laser_parts() if (p.extra or {}).get("engraved_face") == "bottom"]
    if face_down:
        out.append(f"<li>{len(face_down)} parts are engraved on their <b>bottom</b> face (the face that touches no "
                   f"cast): the laser cuts them face down; they go in engraved side down: {_h(', '.join(face_down))}.</li>")
    out.append("</ol>")
    bonds = (plan.summary or {}).get("no_bond") or []
    if bonds:
        out.append('<h3 id="no-bond">Joints that do not bond</h3><ul>')
        seen = set()
        for b in bonds:
            key = (b.get("cured"), b.get("cast"))
            if key in seen:
                continue
            seen.add(key)
            out.append(f"<li>{_h(b.get('cast'))} cast on cured {_h(b.get('cured'))}: {_h(NO_BOND_ADVICE)}.</li>")
        out.append("</ul>")
    return out


def _face_down_note(mold, layers):
    names = [p.label for p in mold.by_kind("sheet") if p.layer in layers
             and (p.extra or {}).get("engraved_face") == "bottom"]
    if not names:
        return []
    return [f"Engraved side <b>down</b> (their top face touches the cast): {_h(', '.join(names))}."]


def _prop_note(mold, eid):
    p = next((x for x in mold.by_kind("prop") if (x.extra or {}).get("element") == eid), None)
    out = ["Brush release agent on it first."]
    if p is not None and (p.extra or {}).get("engraved_face") == "bottom":
        out.append("This prop goes in engraved side <b>down</b>.")
    if p is not None and (p.extra or {}).get("pull"):
        out.append(_h(p.extra["pull"]))
    return out


def _prepared(m, mname, mix_ml):
    if m is not None and m.kind == "wax":
        return f"{_fmt(mix_ml, 1)} ml of {mname} melted"
    if m is not None and m.kind == "plaster":
        return f"{_fmt(mix_ml, 1)} ml of {mname} mixed, bubbles tapped out"
    return f"{_fmt(mix_ml, 1)} ml of {mname} mixed and degassed"


def _cast_notes(m, mname, c, stack):
    out = []
    if m is not None and m.kind == "wax":
        out.append(f"{_h(mname)} is <b>melted, not mixed</b>: warm it to about 70 &deg;C (a double boiler, never "
                   "an open flame) and pour it while fully liquid; it sets as it cools, there is nothing to degas.")
    mix = c.get("mix_ml", 0.0)
    least = _option(getattr(stack, "options", None), "min_batch_ml")
    if m is not None and m.kind != "wax" and mix < least:
        out.append(f"<b>Minimum batch:</b> mix at least {_fmt(least, 1)} ml (less does not mix in the right "
                   f"ratio), pour only the {_fmt(mix, 2)} ml needed and discard the rest.")
    return out


def _fill_out_notes(inst, names):
    out = []
    for name in names:
        m = inst.materials.get(name)
        if m is not None and m.kind == "wax":
            out.append(f"{_h(name)}: stand the part over a tray in an oven at 70-80 &deg;C (or in hot water) "
                       "until the wax has run out, then wash the last film off with hot soapy water.")
        elif m is not None:
            out.append(f"{_h(name)}: soak the part in warm water until the fill has dissolved, then rinse.")
    return out


def _wedge_note(mold, h):
    ws = [p for p in mold.by_kind("wedge") if (p.extra or {}).get("stack_height") == h]
    if not ws:
        return []
    b = next((p for p in mold.by_kind("bracket") if (p.extra or {}).get("stack_height") == h), None)
    rng = ""
    if b is not None and "grip_min_mm" in b.extra:
        rng = (f" Each clamps a stack from {_fmt(b.extra['grip_min_mm'], 1)} to {_fmt(b.extra['grip_max_mm'], 1)} mm "
               f"(nominal {_fmt(b.extra['grip_mm'], 1)} mm): real stock is never its nominal thickness.")
    return [f"Then drive wedge{'s' if len(ws) > 1 else ''} <b>{_h(', '.join(p.label for p in ws))}</b> in under "
            f"the top jaw of each bracket, thin end first towards the stem, and tap until the stack is tight.{rng}"]


def _orientation_section(plan, report):
    """When --direction auto chose the cast direction: which one, what it
    saves against +Z, and the chart of casts per direction."""
    o = report.get("orientation")
    if not o:
        return []
    d = ",".join(f"{x:g}" for x in (round(v, 3) + 0.0 for v in o["chosen"]))
    casts = o["casts"]
    figures = f"{casts} cast{'s' if casts != 1 else ''}, {o['cures']} cure{'s' if o['cures'] != 1 else ''}"
    rank = o.get("rank", 1)
    if rank == 1:
        text = f"Cast direction chosen automatically: {d}, {figures} (the best of {o['candidates']} candidates)"
    else:
        # a row of the advisor's table other than the first was picked
        best = o.get("best_casts")
        text = (f"Cast direction picked from the cast-direction advisor's table: {d}, {figures} "
                f"(number {rank} of {o['candidates']} candidates"
                + (f"; the first needs {best} cast{'s' if best != 1 else ''}" if best is not None else "") + ")")
    z = o.get("plus_z_casts")
    if z is not None:
        text += f"; +Z would need {'' if o.get('plus_z_planned', True) else 'at least '}{z}"
    out = [f'<p id="orientation">{_h(text)}. The sheets are stacked along this direction: '
           "it is the mold's up.</p>"]
    from .report import ORIENTATION_CHART
    chart = (plan.extra or {}).get(ORIENTATION_CHART)
    if chart:
        link = f' (<a href="../{o["chart"]}">{o["chart"]}</a>)' if o.get("chart") else ""
        out.append(f'<figure class="orientation">{chart}<figcaption>Casts per cast direction, seen from above '
                   f"(+Z at the centre, -Z on the outer ring){link}</figcaption></figure>")
    return out
