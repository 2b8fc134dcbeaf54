"""One place that checks every number that enters StackMold: options (CLI
flags and FreeCAD properties alike), material files, component and brush
specs. Each check names the input the user typed (flag and property) and
says what would be accepted, and a file's errors are listed all at once.

Plain Python: no FreeCAD, no OCP."""

import math
from numbers import Real

from .errors import ParameterError, InputError


def _is_number(v):
    return isinstance(v, Real) and not isinstance(v, bool)


def _as_float(v):
    """float(v), or nan for an integer beyond the float range."""
    try:
        return float(v)
    except OverflowError:
        return math.nan


def number(value, what, lo=None, hi=None, lo_open=False, hi_open=False, fix="", unit=""):
    """`value` as a float if it is a finite number in [lo, hi] (open ends as
    asked), else ParameterError naming `what` and `fix`."""
    u = f" {unit}" if unit else ""
    if not _is_number(value):
        raise ParameterError(f"{what} {value!r} is not a number", fix or "give a plain number")
    v = _as_float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{what} {value}{u} is not a finite number", fix or "give a plain number")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        rel = "above" if lo_open else "at least"
        raise ParameterError(f"{what} {v:g}{u} is out of range: it must be {rel} {lo:g}{u}",
                             fix or f"give a value {rel} {lo:g}{u}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        rel = "below" if hi_open else "at most"
        raise ParameterError(f"{what} {v:g}{u} is out of range: it must be {rel} {hi:g}{u}",
                             fix or f"give a value {rel} {hi:g}{u}")
    return v


def vector(value, what, fix="give three numbers such as 0,0,1"):
    """A finite, non-zero 3-vector as a tuple of floats (any length: a tiny
    vector still has a direction)."""
    try:
        v = tuple(value)
    except TypeError:
        raise ParameterError(f"{what} {value!r} is not a vector", fix) from None
    if len(v) != 3 or not all(_is_number(x) for x in v):
        raise ParameterError(f"{what} {value!r} is not three numbers", fix)
    v = tuple(_as_float(x) for x in v)
    if not all(math.isfinite(x) for x in v):
        raise ParameterError(f"{what} {','.join(f'{x:g}' for x in v)} has a component that is not a finite number",
                             fix)
    if not any(v):
        raise ParameterError(f"{what} is the zero vector, which has no direction", fix)
    return v


def unit(v):
    """`v` scaled to length 1, robust for tiny and huge vectors alike."""
    m = max(abs(x) for x in v)
    w = [x / m for x in v]
    n = math.sqrt(sum(x * x for x in w))
    return tuple(x / n for x in w)


# Option field -> (what the user calls it: words, CLI flag, FreeCAD property), the range it must lie in.
# The ranges are physical: beyond them no laser, printer or pour makes sense, so a value there is a typo.
_OPTION_NAMES = {
    "sheet_thickness": ("sheet thickness", "--thickness", "SheetThickness"),
    "layer_offset": ("layer offset", "--offset", "LayerOffset"),
    "margin": ("wall margin", "--margin", "Margin"),
    "scale": ("scale", "--scale", "Scale"),
    "eps_len": ("touching tolerance", None, None),
    "eps_area": ("overlap tolerance", None, None),
    "chordal_tolerance": ("chordal tolerance", None, "ChordalTolerance"),
    "min_feature": ("minimum feature size", "--min-feature", "MinFeature"),
    "time_limit": ("planner time limit", "--time-limit", "TimeLimit"),
    "kerf": ("laser kerf", "--kerf", "Kerf"),
    "clearance": ("box clearance", None, "Clearance"),
    "part_spacing": ("part spacing", "--spacing", "PartSpacing"),
    "grid_spacing": ("break-away grid spacing", "--grid", "GridSpacing"),
    "vent_diameter": ("vent diameter", "--vent", "VentDiameter"),
    "bracket_width": ("bracket width", None, "BracketWidth"),
    "spillage": ("spillage allowance", None, "Spillage"),
    "direction": ("cast direction", "--direction", "CastDirection"),
    "bed": ("laser bed size", "--bed", "BedWidth, BedHeight"),
}

# field: (lo, hi, lo_open, unit)
_OPTION_RANGES = {
    "sheet_thickness": (0.0, 1000.0, True, "mm"),
    "margin": (0.0, 1000.0, False, "mm"),
    "scale": (0.0, 1e6, True, ""),
    "eps_len": (0.0, 1.0, True, "mm"),
    "eps_area": (0.0, 1.0, True, "mm²"),
    "chordal_tolerance": (1e-4, 10.0, False, "mm"),
    "min_feature": (0.0, 50.0, False, "mm"),
    "time_limit": (0.0, 1e6, True, "s"),
    "kerf": (0.0, 5.0, False, "mm"),
    "clearance": (0.0, 100.0, False, "mm"),
    "part_spacing": (0.0, 1000.0, False, "mm"),
    "grid_spacing": (5.0, 1e5, False, "mm"),      # closer break-away lines leave crumbs, not pieces
    "vent_diameter": (0.5, 100.0, False, "mm"),   # the smallest hole a laser cuts cleanly in sheet stock
    "bracket_width": (1.0, 1000.0, False, "mm"),
    "spillage": (0.0, 10.0, False, ""),
}
MAX_BED = 1e5   # mm: 100 m; no laser bed is larger
MIN_BED = 10.0  # mm


def option_label(field):
    words, flag, prop = _OPTION_NAMES.get(field, (field.replace("_", " "), None, None))
    names = " / ".join(n for n in (flag, prop) if n)
    return f"{words} ({names})" if names else words


def check_options(opts):
    """Every numeric field of a pipeline.Options, finite and in range. Called
    by Options.checked(), so the CLI and FreeCAD get the same messages."""
    for field, (lo, hi, lo_open, u) in _OPTION_RANGES.items():
        if hasattr(opts, field):
            number(getattr(opts, field), option_label(field), lo=lo, hi=hi, lo_open=lo_open, unit=u)
    t = float(opts.sheet_thickness)
    number(opts.layer_offset, option_label("layer_offset"), lo=0.0, hi=t, hi_open=True, unit="mm",
           fix="give an offset smaller than the sheet thickness")
    vector(opts.direction, option_label("direction"))
    if opts.rotation is not None:
        import numpy as np
        try:
            m = np.asarray(opts.rotation, dtype=float).reshape(3, 3)
        except (TypeError, ValueError):
            m = None
        if m is None or not np.isfinite(m).all():
            raise ParameterError("the cast rotation is not a 3x3 matrix of finite numbers",
                                 "give a rotation matrix, or a cast direction instead")
    bed = tuple(opts.bed)
    if len(bed) != 2:
        raise ParameterError(f"{option_label('bed')} {opts.bed!r} is not WIDTH x HEIGHT", "give e.g. 600x400")
    for side in bed:
        number(side, option_label("bed"), lo=MIN_BED, hi=MAX_BED, unit="mm", fix="give e.g. 600x400")
    if not isinstance(opts.seed, int) or isinstance(opts.seed, bool):
        raise ParameterError(f"planner seed {opts.seed!r} is not a whole number", "give e.g. 0")
    return opts


# --- material files ---------------------------------------------------------

# name: (type, required, lo, hi). Numbers must be finite; the ranges cover every real casting material.
MATERIAL_FIELDS = {
    "kind": (str, True, None, None),
    "color": (str, True, None, None),
    "density_g_per_ml": (float, True, 0.05, 25.0),
    "pot_life_minutes": (float, False, 0.1, 10080.0),
    "cure_minutes": (float, True, 0.1, 43200.0),
    "dissolvable": (bool, False, None, None),
    "shore": (str, False, None, None),
    "description": (str, False, None, None),
    "cure_system": (str, False, None, None),
    "inhibited_by": (list, False, None, None),
    "no_bond": (list, False, None, None),
    "seal": (str, False, None, None),
}
MATERIAL_KINDS = ("resin", "silicone", "plaster", "wax", "foam", "concrete", "other")


def material_fields(name, d, strict=True, known=MATERIAL_FIELDS):
    """The checked fields of one material table, or InputError listing every
    bad field of it (wrong type, out of range, and when `strict` -- a user's
    material file -- missing or unknown). Plan files are read with
    strict=False: they may leave fields to the library and carry extra keys."""
    if not isinstance(d, dict):
        raise InputError(f"material '{name}' is not a table of fields",
                         "give " + ", ".join(k for k, v in known.items() if v[1]))
    bad, out = [], {}
    for key in (d if strict else ()):
        if key not in known:
            bad.append(f"unknown field '{key}' (known: {', '.join(known)})")
    for key, (typ, required, lo, hi) in known.items():
        if key not in d:
            if required and strict:
                bad.append(f"'{key}' is missing")
            continue
        v = d[key]
        if typ is float:
            if not _is_number(v):
                bad.append(f"'{key}' = {v!r} is not a number")
            elif not math.isfinite(_as_float(v)):
                bad.append(f"'{key}' = {v} is not a finite number")
            elif not lo <= float(v) <= hi:
                bad.append(f"'{key}' = {float(v):g} is outside {lo:g}..{hi:g}")
            else:
                out[key] = float(v)
        elif typ is bool:
            if not isinstance(v, bool):
                bad.append(f"'{key}' = {v!r} is not true or false (write it without quotes)")
            else:
                out[key] = v
        elif typ is list:
            if isinstance(v, str):
                v = [v]          # one name needs no brackets
            if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
                bad.append(f"'{key}' = {v!r} is not a list of material names, kinds or cure systems")
            else:
                out[key] = tuple(v)
        else:
            if not isinstance(v, str):
                bad.append(f"'{key}' = {v!r} is not text")
            else:
                out[key] = v
    if isinstance(out.get("kind"), str) and out["kind"] not in MATERIAL_KINDS:
        bad.append(f"'kind' = {out['kind']!r} is not one of {', '.join(MATERIAL_KINDS)}")
    if "pot_life_minutes" in out and "cure_minutes" in out and out["pot_life_minutes"] > out["cure_minutes"]:
        bad.append(f"'pot_life_minutes' ({out['pot_life_minutes']:g}) is longer than 'cure_minutes' "
                   f"({out['cure_minutes']:g})")
    if bad:
        raise InputError(f"material '{name}' has {len(bad)} bad field{'s' if len(bad) > 1 else ''}: "
                         + "; ".join(bad),
                         "see `stackmold materials --json` for the fields and their units")
    return out


# --- layered instances and plans (read from files a user may have edited) ---

def layer_problem(inst, tol=1e-6):
    """Why the layers' heights contradict the sheet thickness (a layer as tall
    as one sheet, each starting where the one below ends), or None."""
    t = inst.sheet_thickness
    if not (_is_number(t) and math.isfinite(_as_float(t)) and t > 0):
        return f"the sheet thickness {t!r} is not a positive number"
    tol = max(tol, 1e-9 * t * max(1, len(inst.layers)))
    for k, layer in enumerate(inst.layers):
        if not (math.isfinite(layer.z0) and math.isfinite(layer.z1)):
            return f"layer {k} has a height that is not a finite number"
        if abs((layer.z1 - layer.z0) - t) > tol + 1e-9 * abs(layer.z1):
            return (f"layer {k} is {layer.z1 - layer.z0:g} mm tall (z {layer.z0:g}..{layer.z1:g}) but the sheets "
                    f"are {t:g} mm thick: every layer is one sheet")
        if k and abs(layer.z0 - inst.layers[k - 1].z1) > tol + 1e-9 * abs(layer.z0):
            return (f"layer {k} starts at z = {layer.z0:g} mm but layer {k - 1} ends at "
                    f"z = {inst.layers[k - 1].z1:g} mm: the layers must stack without gaps or overlaps")
    return None


def summary_problem(summary, casts):
    """Why a plan's summary contradicts itself (a bound above the plan it
    bounds), or None. (An optimal plan may sit above its root bound: the
    search, not the bound, proves it.)"""
    lb = summary.get("lower_bound_casts")
    if lb is not None:
        if isinstance(lb, bool) or not isinstance(lb, int) or lb < 0:
            return f"the summary's lower_bound_casts {lb!r} is not a whole number >= 0"
        if lb > casts:
            return (f"the summary's lower_bound_casts ({lb}) is above the plan's own {casts} casts: "
                    f"a lower bound cannot exceed a plan that exists")
    opt = summary.get("optimal")
    if opt is not None and not isinstance(opt, bool):
        return f"the summary's optimal {opt!r} is not true or false"
    proven = summary.get("proven")
    if proven is not None:
        if not isinstance(proven, bool):
            return f"the summary's proven {proven!r} is not true or false"
        if proven and lb is not None and lb != casts:
            return (f"the summary says the {casts} casts are proven minimal but its lower_bound_casts is {lb}: "
                    f"a proven cast count is its own bound")
    gap = summary.get("gap")
    if gap is not None and lb is not None and gap != casts - lb:
        return f"the summary's gap {gap!r} is not casts - lower_bound_casts ({casts} - {lb})"
    for key in ("search_ms",):
        v = summary.get(key)
        if v is not None and (not _is_number(v) or not math.isfinite(_as_float(v)) or v < 0):
            return f"the summary's {key} {v!r} is not a number >= 0"
    return None


def step_problem(step):
    """Why a step's numbers are impossible (negative or non-finite volumes,
    masses, minutes), or None. Structure is checked by the verifier."""
    for key in ("volume_ml", "mass_g", "minutes", "batch_ml"):
        if key in step:
            v = step[key]
            if not _is_number(v) or not math.isfinite(_as_float(v)) or v < 0:
                return f"{step.get('op', 'step')} has {key} = {v!r}: it must be a number >= 0"
    return None
