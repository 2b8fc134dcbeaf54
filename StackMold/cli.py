"""`stackmold`: plan, verify and build multi-stage laser-cut molds from the
command line. Uses only the FreeCAD-free core."""

import argparse
import json
import os
import sys
import time

from . import __version__
from .core.errors import StackMoldError


def _vector(text):
    from .core.validate import vector
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not X,Y,Z (e.g. 0,0,1)") from None
    try:
        return vector(v, "the vector")
    except StackMoldError as exc:
        raise argparse.ArgumentTypeError(f"'{text}': {exc}") from None


# Options whose value may start with '-' (a vector such as -1,0,0): argparse
# takes such a word for an option, so it is joined to its flag first.
_VECTOR_FLAGS = ("--direction",)


def _join_negative_values(argv):
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in _VECTOR_FLAGS and i + 1 < len(argv) and argv[i + 1][:1] == "-" and argv[i + 1][1:2].isdigit() \
                or a in _VECTOR_FLAGS and i + 1 < len(argv) and argv[i + 1][:2] == "-.":
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _direction(text):
    """--direction X,Y,Z, or 'auto' (the advisor's best)."""
    return "auto" if text.strip().lower() == "auto" else _vector(text)


def _thicknesses(text):
    """--thickness 1.5,3,6 for the advisor: one or more stock thicknesses."""
    try:
        out = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a list of thicknesses in mm (e.g. 1.5,3,6)") from None
    if not out:
        raise argparse.ArgumentTypeError("give at least one thickness in mm (e.g. 3)")
    return out


def _bed(text):
    try:
        w, h = (float(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT in mm (e.g. 600x400)") from None
    from .core.validate import number, MAX_BED, MIN_BED
    try:
        return tuple(number(x, "a bed side", lo=MIN_BED, hi=MAX_BED, unit="mm") for x in (w, h))
    except StackMoldError as exc:
        raise argparse.ArgumentTypeError(f"'{text}': {exc}") from None


def _add_model_options(p, advisor=False):
    p.add_argument("inputs", nargs="*", metavar="INPUT",
                   help="FILE:MATERIAL parts (STEP, BREP, IGES, STL, OBJ, PLY, 3MF; later parts override "
                        "earlier ones where they overlap)" + ("" if advisor else ", or a layered instance .json"))
    p.add_argument("--example", metavar="NAME", help="use a built-in example instead of files "
                   "(see `stackmold examples`)")
    if advisor:
        p.add_argument("--thickness", type=_thicknesses, metavar="MM[,MM...]",
                       help="stock thicknesses to try in mm, e.g. 1.5,3,6 (default 3)")
    else:
        p.add_argument("--thickness", type=float, metavar="MM", help="sheet thickness in mm (default 3)")
        p.add_argument("--direction", type=_direction, metavar="X,Y,Z|auto",
                       help="cast direction in the model's frame; it becomes the mold's up (default 0,0,1); "
                            "'auto' takes the best of `stackmold orient` at this thickness")
    p.add_argument("--offset", type=float, metavar="MM", help="layer phase offset in mm, 0 <= offset < thickness")
    p.add_argument("--margin", type=float, metavar="MM", help="sheet wall around the model in mm (default 10)")
    p.add_argument("--scale", type=float, metavar="F", help="scale every part by F about its origin (STL/PLY/OBJ carry no units; STEP is read in mm)")
    p.add_argument("--repair", action="store_true",
                   help="repair meshes (merge vertices, fix winding, close small holes) and report what changed")
    p.add_argument("--brush", action="append", default=[], metavar="PART:FACES:MATERIAL[:DEPTH[:MODE]]",
                   help="paint MATERIAL onto faces of part number PART (0-based). FACES: indices 3,5-9; "
                        "'z>40' / 'z<10' (centroid above/below a height; quote them in a shell); "
                        "top:15 / bottom:15 (the top or bottom 15%% of the part's height); "
                        "normal:+z:30 (normal within 30 degrees of +z); "
                        "near:X,Y,Z:R (within R of a point). Heights and points are in mm in the model's own "
                        "frame (its +Z up, its lowest point at z = 0), so a selector paints the same faces "
                        "whatever the cast direction. DEPTH in mm (default 2), "
                        "MODE depth|chord (default depth)")
    p.add_argument("--component", action="append", default=[], metavar="KIND:X,Y,Z:NX,NY,NZ",
                   help="embed a component (led5, switch6, button12, speaker28, box, cylinder) at a point of "
                        "the surface, its axis along the outward normal N (model frame, after --scale); its "
                        "fixture holds it during the pour")
    p.add_argument("--time-limit", type=float, metavar="S", help="planner time limit in seconds (default 10)")
    p.add_argument("--materials", metavar="FILE", help="extra materials (JSON or TOML)")
    p.add_argument("--force", action="store_true", help="accept more than 2000 sheets")
    p.add_argument("--dissolvable", metavar="MATERIAL",
                   help="material for trapped regions that cannot be cut from a sheet (default beeswax)")
    _add_castability_options(p)


# mold-model/2 thresholds (castability.md): flag -> (metavar, help); fields in _OPTION_MAP
_CASTABILITY_FLAGS = {
    "min_feature": ("MM", "narrower parts cannot be cut or filled: sections are regularised at it (default 1)"),
    "min_batch": ("ML", "smallest batch worth mixing; smaller casts are reported (default 1)"),
    "min_inlet": ("MM", "every pour opening holds a disc this wide, or gets a sprue (default 4)"),
    "vent_spacing": ("MM", "no covered ceiling point farther than half this from a vent (default 20)"),
    "sheet_density": ("G/ML", "density of the sheet stock, for island pieces that float (default 0.6)"),
    "stock_tolerance": ("F", "thickness tolerance of the stock as a fraction (default 0.05)"),
    "print_clearance": ("MM", "clearance per side for printed parts in the sheets (default 0.2)"),
    "prop_fit": ("MM", "clearance per side for props in their compartments (default 0.05)"),
}


def _add_castability_options(p):
    g = p.add_argument_group("castability (mold-model/2)")
    for flag, spec in _CASTABILITY_FLAGS.items():
        g.add_argument("--" + flag.replace("_", "-"), type=float, metavar=spec[0], help=spec[1])


def _add_build_options(p):
    p.add_argument("--out", metavar="DIR", required=True,
                   help="folder for the outputs: a new folder, or one an earlier build wrote (its "
                        ".stackmold-manifest.json lists the files; only those are replaced, when the new ones "
                        "are complete, and anything else in it stays). A non-empty folder StackMold did not "
                        "write, the current folder and an input's folder are refused")
    p.add_argument("--kerf", type=float, metavar="MM", help="laser kerf in mm (default 0.1; 0 = off)")
    p.add_argument("--bed", type=_bed, metavar="WxH", help="laser bed / stock sheet size in mm (default 600x400)")
    p.add_argument("--spacing", type=float, metavar="MM", help="gap between nested parts (default 3)")
    p.add_argument("--grid", type=float, metavar="MM", help="break-away grid spacing (default 30)")
    p.add_argument("--grid-mode", choices=["engrave", "perforate", "off"], help="break-away lines (default engrave)")
    p.add_argument("--vent", type=float, metavar="MM", help="vent hole diameter (default 3)")
    p.add_argument("--insert", action="append", default=[], metavar="PART:FACES",
                   help="reproduce faces of B-rep part PART smoothly with a 3D-printed insert (FACES as for "
                        "--brush); written as STL for flexible filament")
    p.add_argument("--no-step", action="store_true",
                   help="skip the STEP assembly (the slowest output; the laser files do not need it)")
    p.add_argument("--all-stl", action="store_true",
                   help="also write an STL of every part, for printing the mold without a laser")
    p.add_argument("--preset", metavar="NAME", help="SVG colour preset of your laser software (default: red cut, blue engrave)")


_OPTION_MAP = {  # CLI flag -> Options field
    "thickness": "sheet_thickness", "direction": "direction", "offset": "layer_offset", "margin": "margin",
    "scale": "scale", "time_limit": "time_limit", "materials": "materials_file", "kerf": "kerf", "bed": "bed",
    "spacing": "part_spacing", "grid": "grid_spacing", "grid_mode": "grid_mode", "vent": "vent_diameter",
    "preset": "laser_preset", "dissolvable": "dissolvable",
    "min_feature": "min_feature", "min_batch": "min_batch_ml", "min_inlet": "min_inlet",
    "vent_spacing": "vent_spacing", "sheet_density": "sheet_density", "stock_tolerance": "stock_tolerance",
    "print_clearance": "print_clearance", "prop_fit": "prop_fit",
}


def _options(args, base=None):
    from .core.pipeline import Options
    opts = base or Options()
    kw = {}
    for flag, field in _OPTION_MAP.items():
        v = getattr(args, flag, None)
        if v is not None and not (flag == "direction" and v == "auto"):   # auto: chosen after loading
            kw[field] = v
    for flag in ("repair", "force"):
        if getattr(args, flag, False):
            kw[flag] = True
    return opts.with_(**kw).checked()


def _library(args):
    from .core.materials import MaterialLibrary
    lib = MaterialLibrary()
    if getattr(args, "materials", None):
        lib.load_file(args.materials)
    return lib


def _brushes(args, nparts):
    """--brush PART:FACES:MATERIAL[:DEPTH[:MODE]]; FACES is an index list or
    a selector (brushes.py) that the layering resolves on the loaded part."""
    from .core.pipeline import Brush
    from .core.errors import ParameterError
    from .core import brushes
    out = []
    for spec in args.brush:
        bits = spec.split(":")
        try:
            part = int(bits[0])
            faces, used = brushes.take(bits[1:])
            rest = bits[1 + used:]
            mat = rest[0]
            depth = float(rest[1]) if len(rest) > 1 and rest[1] else 2.0
            mode = rest[2] if len(rest) > 2 else "depth"
            if len(rest) > 3 or not mat:
                raise ValueError
        except (IndexError, ValueError):
            raise ParameterError(f"--brush '{spec}' is not PART:FACES:MATERIAL[:DEPTH[:MODE]]",
                                 "e.g. --brush 0:12-20:silicone_red:3 or --brush 0:top:15:silicone_red "
                                 "(" + brushes.HELP + ")") from None
        if not 0 <= part < nparts:
            raise ParameterError(f"--brush '{spec}' names part {part}, but there are {nparts} parts",
                                 "parts are numbered from 0 in the order given")
        if mode not in ("depth", "chord"):
            raise ParameterError(f"--brush mode '{mode}' is not depth or chord", "use depth or chord")
        from .core.validate import number
        depth = number(depth, f"--brush '{spec}': the depth", lo=0.0, hi=1000.0, lo_open=True, unit="mm",
                       fix="give the depth in mm the material reaches into the part, e.g. 2")
        out.append(Brush(part, faces, mat, depth, mode))
    return out


def _components(args):
    """--component KIND:X,Y,Z:NX,NY,NZ -> ComponentSpec, ids kind1, kind2..."""
    from .core.pipeline import ComponentSpec
    from .core.errors import ParameterError
    from .core import components
    out, seen = [], {}
    for spec in getattr(args, "component", []) or []:
        bits = spec.split(":")
        try:
            kind = bits[0]
            point = tuple(float(x) for x in bits[1].split(","))
            normal = tuple(float(x) for x in bits[2].split(","))
            if len(bits) != 3 or len(point) != 3 or len(normal) != 3:
                raise ValueError
        except (IndexError, ValueError):
            raise ParameterError(f"--component '{spec}' is not KIND:X,Y,Z:NX,NY,NZ",
                                 "e.g. --component led5:0,0,40:0,0,1") from None
        if kind not in components.KINDS:
            raise ParameterError(f"--component kind '{kind}' is not known",
                                 "use one of " + ", ".join(sorted(components.KINDS)))
        from .core.validate import vector, number
        for x in point:
            number(x, f"--component '{spec}': the point's coordinate", lo=-1e6, hi=1e6, unit="mm",
                   fix="give the point on the model's surface in mm, e.g. 0,0,40")
        normal = vector(normal, f"--component '{spec}': the normal",
                        fix="give the outward axis of the component, e.g. 0,0,1")
        for other in out:
            if sum((a - b) ** 2 for a, b in zip(other.point, point)) < 1e-6:
                raise ParameterError(f"--component '{spec}' sits at the same point as {other.id}",
                                     "give each component its own point on the surface")
        seen[kind] = seen.get(kind, 0) + 1
        out.append(ComponentSpec(f"{kind}_{seen[kind]}", kind, point, normal))
    return out


def _inserts(args, layered):
    """--insert PART:FACES -> [(part index, face indices)] on the loaded parts."""
    from .core.errors import ParameterError
    from .core import brushes
    out = []
    for spec in getattr(args, "insert", []) or []:
        bits = spec.split(":")
        try:
            part = int(bits[0])
            sel, used = brushes.take(bits[1:])
            if 1 + used != len(bits):
                raise ValueError
        except (IndexError, ValueError):
            raise ParameterError(f"--insert '{spec}' is not PART:FACES", "e.g. --insert 0:top:20") from None
        if not 0 <= part < len(layered.models):
            raise ParameterError(f"--insert '{spec}' names part {part}, but there are {len(layered.models)} parts",
                                 "parts are numbered from 0 in the order given")
        faces = [int(f) for f in brushes.resolve(sel, layered.models[part])]
        if not faces:
            raise ParameterError(f"--insert '{spec}' selects no face of part {part}", "widen the selector")
        out.append((part, faces))
    return out


_ORIENTATION = {}   # what --direction auto chose, for the plan summary


def _auto_direction(args, models, brushes, comps, opts):
    """--direction auto: the advisor's best direction at the given thickness."""
    if getattr(args, "direction", None) != "auto":
        return opts
    from .core import orient
    adv = orient.advise(models, brushes, comps, opts, jobs=getattr(args, "jobs", None))
    best = adv.best
    plus_z = next((e for e in adv.evaluations if e.direction == (0.0, 0.0, 1.0)), None)
    z_casts = None if plus_z is None else plus_z.casts if plus_z.planned else plus_z.lower_bound
    d = ",".join(f"{x:+.3f}" for x in best.direction)
    vs = "" if z_casts is None else f"; +Z needs {'' if plus_z.planned else 'at least '}{z_casts}"
    print(f"cast direction: auto -> {d}, {best.casts} casts, {best.cures} cures "
          f"(best of {len(adv.evaluations)} candidates in {adv.seconds:.1f} s{vs})", file=sys.stderr)
    _ORIENTATION.clear()
    _ORIENTATION.update(chosen=[round(x, 6) for x in best.direction], casts=best.casts, cures=best.cures,
                        candidates=len(adv.evaluations), plus_z_casts=z_casts,
                        plus_z_planned=bool(plus_z and plus_z.planned),
                        chart_svg=orient.chart_svg(adv))
    return opts.with_(direction=best.direction, rotation=None)


def _layered(args, progress):
    """Inputs -> (model.Layered, Options). Layered instances and plans in
    JSON are planned as they are; files and examples are sliced."""
    _ORIENTATION.clear()      # what an earlier command of this process chose is not this one's
    from .core import pipeline, planfile
    from .core.model import Layered, Plan
    from .core.errors import InputError
    lib = _library(args)
    if args.example:
        if args.inputs:
            raise InputError("give either --example or input files, not both", "drop one of them")
        from .core.instances import LAYERED_EXAMPLES
        if args.example in LAYERED_EXAMPLES:
            opts = _options(args)
            return Layered(LAYERED_EXAMPLES[args.example]()), opts
        from .core import examples
        ex = examples.get(args.example)
        opts = _options(args, ex.options)
        models = pipeline.load_parts(ex.parts, opts, progress)
        comps = list(ex.components) + _components(args)
        opts = _auto_direction(args, models, ex.brushes, comps, opts)
        return pipeline.make_instance(models, ex.brushes, comps, opts, progress), opts
    if not args.inputs:
        raise InputError("no input given", "give FILE:MATERIAL parts, a layered instance .json, or --example NAME")
    opts = _options(args)
    if len(args.inputs) == 1 and args.inputs[0].lower().endswith(".json") and ":" not in os.path.basename(args.inputs[0]):
        doc = planfile.read(args.inputs[0], lib)
        inst = doc.instance if isinstance(doc, Plan) else doc
        from .core.verify import instance_problem, _Geometry
        problem = instance_problem(_Geometry(inst))
        if problem:
            raise InputError(f"{args.inputs[0]} is not a plannable layered instance: {problem}",
                             "fix the instance (it is read exactly as stackmold verify reads it)")
        return Layered(inst), opts
    specs = []
    for text in args.inputs:
        path, sep, mat = text.rpartition(":")
        if not sep or not path or not mat:
            raise InputError(f"input '{text}' has no material",
                             "write FILE:MATERIAL, e.g. body.step:resin_black (see `stackmold materials`)")
        lib[mat]  # unknown material -> clear error before any slicing
        specs.append(pipeline.PartSpec(path, mat, name=os.path.splitext(os.path.basename(path))[0]))
    models = pipeline.load_parts(specs, opts, progress)
    brushes, comps = _brushes(args, len(specs)), _components(args)
    opts = _auto_direction(args, models, brushes, comps, opts)
    return pipeline.make_instance(models, brushes, comps, opts, progress), opts


def _note_orientation(plan, chart=False):
    """The plan summary says what --direction auto chose; a build also
    carries the chart (plan.extra, written as orientation.svg, not into plan.json)."""
    if _ORIENTATION:
        plan.summary["orientation"] = {k: v for k, v in _ORIENTATION.items() if k != "chart_svg"}
        if chart and _ORIENTATION.get("chart_svg"):
            from .core.fabrication.report import ORIENTATION_CHART
            plan.extra[ORIENTATION_CHART] = _ORIENTATION["chart_svg"]


def cmd_orient(args):
    """Rank candidate cast directions x stock thicknesses by casts, cures and time."""
    from .core import pipeline, orient
    from .core.progress import PrintProgress
    lib = _library(args)
    thicknesses, args.thickness = args.thickness, None   # a list here; the options take one
    if args.example:
        if args.inputs:
            from .core.errors import InputError
            raise InputError("give either --example or input files, not both", "drop one of them")
        from .core import examples
        ex = examples.get(args.example)
        opts = _options(args, ex.options)
        models = pipeline.load_parts(ex.parts, opts)
        brushes, comps = list(ex.brushes), list(ex.components) + _components(args)
    else:
        from .core.errors import InputError
        if not args.inputs:
            raise InputError("no input given", "give FILE:MATERIAL parts or --example NAME")
        opts = _options(args)
        specs = []
        for text in args.inputs:
            path, sep, mat = text.rpartition(":")
            if not sep or not path or not mat:
                raise InputError(f"input '{text}' has no material", "write FILE:MATERIAL, e.g. body.step:resin_black")
            lib[mat]
            specs.append(pipeline.PartSpec(path, mat, name=os.path.splitext(os.path.basename(path))[0]))
        models = pipeline.load_parts(specs, opts)
        brushes, comps = _brushes(args, len(specs)), _components(args)
    adv = orient.advise(models, brushes, comps, opts, thicknesses=thicknesses, sphere=args.candidates,
                        jobs=args.jobs, prefer=args.prefer, time_limit=args.time_limit,
                        progress=PrintProgress() if args.verbose else NULL_PROGRESS())
    print(orient.table(adv, args.top))
    b = adv.best
    print(f"\nbest: --direction {b.direction[0]:.6g},{b.direction[1]:.6g},{b.direction[2]:.6g} "
          f"--thickness {b.thickness:g}: {b.casts} casts, {b.cures} cures, {b.total_hours:.1f} h to a finished part"
          f"{'' if b.proven else f' (not proven: lower bound {b.lower_bound})'}; {len(adv.evaluations)} candidates "
          f"in {adv.seconds:.1f} s on {adv.jobs} process{'es' if adv.jobs > 1 else ''}, {adv.pruned} pruned by "
          f"their lower bound")
    if args.json:
        _write_text(args.json, json.dumps(adv.to_json(), indent=1) + "\n")
        print(f"candidates written to {args.json}")
    if args.chart:
        _write_text(args.chart, orient.chart_svg(adv))
        print(f"chart written to {args.chart}")
    return 0


def NULL_PROGRESS():
    from .core.progress import NULL
    return NULL


def _write_text(path, text):
    """Write a file the user named, whole or not at all."""
    from .core.errors import InputError
    if os.path.isdir(path):
        raise InputError(f"{path} is a folder", "name a file, e.g. orient.json")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise InputError(f"the folder of {path} does not exist", "create it first, or name a file in an existing folder")
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise InputError(f"cannot write {path}: {exc.strerror or exc}", "check the folder's permissions") from None


def cmd_plan(args):
    from .core import pipeline, planfile
    from .core.describe import describe_plan
    progress = _progress(args, plain=args.verbose)
    if args.json is not None:    # refuse a bad output path before the slow part
        from .core import outdir
        outdir.check_file(args.json, _input_paths(args), overwrite=args.overwrite)
    layered, opts = _layered(args, progress)
    for w in layered.warnings:
        print(f"warning: {w}", file=sys.stderr)
    plan = pipeline.plan(layered.instance, opts, progress)
    _progress_done()
    _note_orientation(plan)
    inst = plan.instance
    print(f"{len(inst.layers)} layers of {inst.sheet_thickness:g} mm, "
          f"{sum(len(l.elements) for l in inst.layers)} elements, materials: {', '.join(inst.used_materials())}")
    print(describe_plan(plan))
    if args.json is not None:
        from .core import outdir
        path = outdir.check_file(args.json, _input_paths(args), overwrite=args.overwrite)
        outdir.write_atomic(path, planfile.dumps(plan))
        print(f"plan written to {args.json}")
    return 0


def cmd_verify(args):
    from .core import verify
    if os.path.isdir(args.plan):      # a build folder: the plan, then its files read back
        from .core import readback
        code, text = readback.verify_folder(args.plan)
        print(text, file=sys.stdout if code == 0 else sys.stderr)
        return code
    code, text = verify.verify_file(args.plan)
    print(text, file=sys.stdout if code == 0 else sys.stderr)
    return code


def _build(args, layered, opts):
    from .core import pipeline
    from .core.describe import describe_plan
    progress = _progress(args)
    _progress_done()
    for w in layered.warnings:
        print(f"warning: {w}", file=sys.stderr)
    from .core import budget
    budget.check_bed(layered.instance.outline, opts.bed, opts.part_spacing)   # before planning
    high_fidelity = _inserts(args, layered)
    if high_fidelity:
        # printed inserts are occupants: made before planning so that the plan places them
        from .core.fabrication.inserts import insert_occupants
        for w in insert_occupants(layered, high_fidelity, opts):
            print(f"note: {w}", file=sys.stderr)
    plan = pipeline.plan(layered.instance, opts, progress)
    _note_orientation(plan, chart=True)
    res = pipeline.verify(plan)
    if not res.ok:
        raise StackMoldError(f"internal check failed: the plan does not verify at step {res.step}: {res.reason}",
                             "please report this model")
    mold = pipeline.make_parts(plan, layered, opts, progress, high_fidelity=high_fidelity)
    for w in mold.insert_notes:
        print(f"warning: {w}", file=sys.stderr)
    from .core.fabrication import outputs
    result = outputs.write_outputs(mold, plan, opts.checked(), args.out, progress, step=not args.no_step,
                                   all_stl=args.all_stl, inputs=_input_paths(args))
    _progress_done()
    print(describe_plan(plan))
    print(f"\nmold written to {os.path.abspath(args.out)} in {time.perf_counter() - _START[0]:.1f} s:")
    for f in getattr(result, "files", []):
        print(f"  {f}")
    return 0


def _input_paths(args):
    """The files a command reads (FILE of FILE:MATERIAL, a .json, --materials)."""
    out = []
    for text in getattr(args, "inputs", None) or []:
        path = text if text.lower().endswith(".json") and ":" not in os.path.basename(text) else text.rpartition(":")[0]
        if path:
            out.append(path)
    if getattr(args, "materials", None):
        out.append(args.materials)
    return out


def _check_out(args):
    """Refuse a bad --out before slicing and planning (core/outdir.py)."""
    from .core import outdir
    outdir.check_folder(args.out, _input_paths(args))


def cmd_build(args):
    from .core.progress import PrintProgress
    _check_out(args)
    layered, opts = _layered(args, _progress(args))
    return _build(args, layered, opts)


# What the demo adds to an example so that every kind of output shows
# (examples.DEMO_EXTRAS: an LED in the figurine's head, a printed insert).
from .core.examples import DEMO_EXTRAS  # noqa: E402


def cmd_demo(args):
    from .core.progress import PrintProgress
    args.inputs, args.brush = [], []   # demo takes no files; _options skips flags it lacks
    extras = DEMO_EXTRAS.get(args.example, {})
    args.component, args.insert = extras.get("component", []), extras.get("insert", [])
    _check_out(args)
    layered, opts = _layered(args, _progress(args))
    return _build(args, layered, opts)


def cmd_materials(args):
    lib = _library(args)
    if args.json:
        print(json.dumps({n: lib[n].to_json() for n in lib.names()}, indent=1))
        return 0
    print(f"{'name':22s} {'kind':9s} {'colour':8s} {'shore':6s} {'g/ml':>5s} {'pot life':>9s} {'cure':>7s}")
    for n in lib.names():
        m = lib[n]
        flag = "  (dissolvable)" if m.dissolvable else ""
        print(f"{n:22s} {m.kind:9s} {m.color:8s} {m.shore:6s} {m.density_g_per_ml:5.2f} "
              f"{m.pot_life_minutes:6g} min {m.cure_minutes:4g} min{flag}")
    return 0


def cmd_examples(args):
    from .core.instances import LAYERED_EXAMPLES
    print("3D examples (sliced, built by `stackmold demo --example NAME`):")
    try:
        from .core import examples
        for n in examples.NAMES:
            print(f"  {n:18s} {examples.get(n).description}")
    except ImportError:
        pass
    print("layered instances (planning only):")
    for n, f in LAYERED_EXAMPLES.items():
        print(f"  {n:18s} {(f.__doc__ or '').strip().splitlines()[0]}")
    return 0


def parser():
    p = argparse.ArgumentParser(
        prog="stackmold",
        description="Turn a multi-material 3D model into a multi-stage laser-cut mold and its casting plan.")
    p.add_argument("--version", action="version", version=f"stackmold {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    sp = sub.add_parser("plan", help="slice the model and plan the fewest-cast mold buildup",
                        description="Slice the parts at the sheet thickness and print the casting plan "
                                    "(which sheets to add or lift, which props to insert or remove, what to "
                                    "cast where, how long to cure). Exit 0 with a plan.")
    _add_model_options(sp)
    sp.add_argument("--json", metavar="FILE",
                    help="write the plan (stackmold-plan/1) to FILE; FILE's folder must exist. An existing "
                         "plan file StackMold wrote is replaced (atomically); any other existing file is "
                         "refused unless --overwrite")
    sp.add_argument("--overwrite", action="store_true",
                    help="let --json replace an existing file that is not a StackMold plan")
    sp.add_argument("-v", "--verbose", action="store_true",
                    help="print progress of each stage even when stderr is not a terminal (a terminal always shows it)")
    sp.set_defaults(func=cmd_plan)

    so = sub.add_parser("orient", help="find the cast direction and sheet thickness with the fewest casts",
                        description="Slice and plan the parts along candidate cast directions (the 26 directions "
                                    "of a 3x3x3 grid, the parts' principal axes, the normals of their largest flat "
                                    "faces, and --candidates more spread over the sphere) for each thickness, and "
                                    "print them ranked: fewest casts, then cures, then time to a finished part "
                                    "plus deviation from the model weighted by --prefer. A candidate whose lower "
                                    "bound is above the best cast count found is not planned. Brush selectors "
                                    "keep meaning the same faces whatever the direction.")
    _add_model_options(so, advisor=True)
    so.add_argument("--candidates", type=int, default=0, metavar="N",
                    help="N more directions spread evenly over the sphere (default 0)")
    so.add_argument("--jobs", type=int, metavar="N", help="processes (default: one per core)")
    so.add_argument("--prefer", choices=["speed", "balanced", "fidelity"], default="balanced",
                    help="weight of the deviation from the model against time (default balanced)")
    so.add_argument("--top", type=int, metavar="N", help="print only the N best")
    so.add_argument("--json", metavar="FILE", help="write every candidate (stackmold-orient/1) to FILE")
    so.add_argument("--chart", metavar="FILE.svg", help="write the casts-per-direction chart to FILE.svg")
    so.add_argument("-v", "--verbose", action="store_true", help="print each candidate as it is done")
    so.set_defaults(func=cmd_orient)

    sv = sub.add_parser("verify", help="check a plan by simulating it",
                        description="Simulate a plan JSON step by step under the mold model. Exit 0 if valid "
                                    "(prints the counts), 1 if invalid (prints the step and why), 2 if the file "
                                    "cannot be read. Given a build folder (stackmold build --out DIR), also read "
                                    "back its laser SVG/DXF, STEP and STL files and check them against the plan; "
                                    "exit 1 naming the part that differs.")
    sv.add_argument("plan", metavar="PLAN.json|DIR")
    sv.set_defaults(func=cmd_verify)

    sb = sub.add_parser("build", help="plan and write every file to cut, print and pour the mold",
                        description="Plan, build the exact mold parts and write laser files (SVG/DXF), print "
                                    "files (STL), a STEP assembly, the instruction manual and report.json.")
    _add_model_options(sb)
    _add_build_options(sb)
    sb.set_defaults(func=cmd_build)

    sd = sub.add_parser("demo", help="build the mold of a built-in example",
                        description="Build every output for a built-in example (default: the figurine, "
                                    "with an LED in its head and a printed insert for the top of its head).")
    sd.add_argument("--example", default="figurine", metavar="NAME", help="built-in example (default figurine)")
    sd.add_argument("--thickness", type=float, metavar="MM", help="sheet thickness in mm")
    sd.add_argument("--time-limit", type=float, metavar="S", help="planner time limit in seconds")
    _add_build_options(sd)
    sd.set_defaults(func=cmd_demo)

    sm = sub.add_parser("materials", help="list the material library",
                        description="List the built-in materials (and those of --materials FILE).")
    sm.add_argument("--materials", metavar="FILE", help="extra materials (JSON or TOML)")
    sm.add_argument("--json", action="store_true", help="print as JSON (the layout of a materials file)")
    sm.set_defaults(func=cmd_materials)

    se = sub.add_parser("examples", help="list the built-in examples", description="List the built-in examples.")
    se.set_defaults(func=cmd_examples)
    return p


_START = [time.perf_counter()]   # the build time reported includes slicing
_SIGNAL_NAMES = {2: "Ctrl-C", 15: "SIGTERM", 1: "SIGHUP"}
_PROGRESS = []   # the one progress display of this run (core/progress.TerminalProgress)


def _progress(args, plain=True):
    """The run's progress on stderr: in place on a terminal, else plain
    lines (or nothing when `plain` is False)."""
    from .core.progress import TerminalProgress, NULL
    if not _PROGRESS:
        tp = TerminalProgress(sys.stderr)
        if not (tp.tty or plain):
            return NULL
        _PROGRESS.append(tp)
    return _PROGRESS[0]


def _progress_done():
    """End the line in place before other output."""
    if _PROGRESS:
        _PROGRESS[0].end_line()


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP: unwinds like Ctrl+C, so every writer
    removes its temp files and the STEP child is ended (outputs.py)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum, frame):
    import signal
    for s in _SIGNALS:   # one unwinding at a time: a second signal must not cut the clean-up short
        signal.signal(s, signal.SIG_IGN)
    _RECEIVED.append(int(signum))
    raise Interrupted(signum)


def _install_signals():
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        return {}
    old = {}
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        s = getattr(signal, name, None)
        if s is not None and signal.getsignal(s) is not signal.SIG_IGN:
            old[s] = signal.signal(s, _on_signal)
            _SIGNALS.append(s)
    return old


_SIGNALS = []
_RECEIVED = []


def main(argv=None):
    _START[0] = time.perf_counter()
    p = parser()
    args = p.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    if not getattr(args, "func", None):
        p.print_help()
        return 2
    old = _install_signals()
    try:
        return args.func(args)
    except BaseException as exc:
        _progress_done()
        if _RECEIVED:
            # The signal may surface as another exception (e.g. when it cut
            # into an extension module's import); the unwinding cleaned up.
            where = _PROGRESS[0].where() if _PROGRESS else ""
            print(f"stackmold: stopped by signal {_RECEIVED[0]}"
                  f"{f' ({_SIGNAL_NAMES.get(_RECEIVED[0], _RECEIVED[0])}) during {where}' if where else ''}; "
                  f"no half-written output is left", file=sys.stderr)
            return 128 + int(_RECEIVED[0])
        if isinstance(exc, StackMoldError):
            print(f"stackmold {args.command}: {exc}", file=sys.stderr)
            return 2
        if isinstance(exc, KeyboardInterrupt):
            print("stackmold: interrupted", file=sys.stderr)
            return 130
        if isinstance(exc, BrokenPipeError):
            # the reader of our output went away (`| head`): not an error of ours
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        raise
    finally:
        import signal
        for s, h in old.items():
            signal.signal(s, h)
        _SIGNALS.clear()
        _RECEIVED.clear()
        _PROGRESS.clear()


if __name__ == "__main__":
    sys.exit(main())
