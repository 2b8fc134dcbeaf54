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
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not X,Y,Z (e.g. 0,0,1)") from None
    if len(v) != 3 or not any(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a non-zero X,Y,Z vector (e.g. 0,0,1)")
    return v


def _bed(text):
    try:
        w, h = (float(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT in mm (e.g. 600x400)") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError("bed sizes must be positive")
    return (w, h)


def _add_model_options(p):
    p.add_argument("inputs", nargs="*", metavar="INPUT",
                   help="FILE:MATERIAL parts (STEP, BREP, IGES, STL, OBJ, PLY, 3MF; later parts override "
                        "earlier ones where they overlap), or a layered instance .json")
    p.add_argument("--example", metavar="NAME", help="use a built-in example instead of files "
                   "(see `stackmold examples`)")
    p.add_argument("--thickness", type=float, metavar="MM", help="sheet thickness in mm (default 3)")
    p.add_argument("--direction", type=_vector, metavar="X,Y,Z",
                   help="cast direction in the model's frame; it becomes the mold's up (default 0,0,1)")
    p.add_argument("--offset", type=float, metavar="MM", help="layer phase offset in mm, 0 <= offset < thickness")
    p.add_argument("--margin", type=float, metavar="MM", help="sheet wall around the model in mm (default 10)")
    p.add_argument("--scale", type=float, metavar="F", help="scale meshes by F (STL/PLY/OBJ carry no units)")
    p.add_argument("--repair", action="store_true",
                   help="repair meshes (merge vertices, fix winding, close small holes) and report what changed")
    p.add_argument("--brush", action="append", default=[], metavar="PART:FACES:MATERIAL[:DEPTH[:MODE]]",
                   help="paint MATERIAL onto faces of part number PART (0-based). FACES: indices 3,5-9; "
                        "'z>40' / 'z<10' (centroid above/below a height; quote them in a shell); "
                        "top:15 / bottom:15 (the top or bottom 15%% of the part's height); "
                        "normal:+z:30 (normal within 30 degrees of +z); "
                        "near:X,Y,Z:R (within R of a point). Heights and points are in mm in the mold frame: "
                        "cast direction up, the model's lowest point at z = 0. DEPTH in mm (default 2), "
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


def _add_build_options(p):
    p.add_argument("--out", metavar="DIR", required=True, help="folder for the outputs (replaced only when complete)")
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
}


def _options(args, base=None):
    from .core.pipeline import Options
    opts = base or Options()
    kw = {}
    for flag, field in _OPTION_MAP.items():
        v = getattr(args, flag, None)
        if v is not None:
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


def _layered(args, progress):
    """Inputs -> (model.Layered, Options). Layered instances and plans in
    JSON are planned as they are; files and examples are sliced."""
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
        return pipeline.make_instance(models, ex.brushes, comps, opts, progress), opts
    if not args.inputs:
        raise InputError("no input given", "give FILE:MATERIAL parts, a layered instance .json, or --example NAME")
    opts = _options(args)
    if len(args.inputs) == 1 and args.inputs[0].lower().endswith(".json") and ":" not in os.path.basename(args.inputs[0]):
        doc = planfile.read(args.inputs[0], lib)
        return Layered(doc.instance if isinstance(doc, Plan) else doc), opts
    specs = []
    for text in args.inputs:
        path, sep, mat = text.rpartition(":")
        if not sep or not path or not mat:
            raise InputError(f"input '{text}' has no material",
                             "write FILE:MATERIAL, e.g. body.step:resin_black (see `stackmold materials`)")
        lib[mat]  # unknown material -> clear error before any slicing
        specs.append(pipeline.PartSpec(path, mat, name=os.path.splitext(os.path.basename(path))[0]))
    models = pipeline.load_parts(specs, opts, progress)
    return pipeline.make_instance(models, _brushes(args, len(specs)), _components(args), opts, progress), opts


def cmd_plan(args):
    from .core import pipeline, planfile
    from .core.describe import describe_plan
    from .core.progress import PrintProgress
    progress = PrintProgress() if args.verbose else None
    from .core.progress import NULL
    layered, opts = _layered(args, progress or NULL)
    for w in layered.warnings:
        print(f"warning: {w}", file=sys.stderr)
    plan = pipeline.plan(layered.instance, opts, progress or NULL)
    inst = plan.instance
    print(f"{len(inst.layers)} layers of {inst.sheet_thickness:g} mm, "
          f"{sum(len(l.elements) for l in inst.layers)} elements, materials: {', '.join(inst.used_materials())}")
    print(describe_plan(plan))
    if args.json:
        planfile.write(plan, args.json)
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
    from .core.progress import PrintProgress
    progress = PrintProgress()
    for w in layered.warnings:
        print(f"warning: {w}", file=sys.stderr)
    plan = pipeline.plan(layered.instance, opts, progress)
    res = pipeline.verify(plan)
    if not res.ok:
        raise StackMoldError(f"internal check failed: the plan does not verify at step {res.step}: {res.reason}",
                             "please report this model")
    mold = pipeline.make_parts(plan, layered, opts, progress, high_fidelity=_inserts(args, layered))
    for w in mold.insert_notes:
        print(f"warning: {w}", file=sys.stderr)
    result = pipeline.write_outputs(mold, plan, opts, args.out, progress,
                                    step=not args.no_step, all_stl=args.all_stl)
    print(describe_plan(plan))
    print(f"\nmold written to {os.path.abspath(args.out)} in {time.perf_counter() - _START[0]:.1f} s:")
    for f in getattr(result, "files", []):
        print(f"  {f}")
    return 0


def cmd_build(args):
    from .core.progress import PrintProgress
    layered, opts = _layered(args, PrintProgress())
    return _build(args, layered, opts)


# What the demo adds to an example so that every kind of output shows: an
# LED in the figurine's head (a fixture, printed) and a printed insert that
# reproduces the top of its head smoothly.
DEMO_EXTRAS = {
    "figurine": {"component": ["led5:0,0,44:0,0,1"], "insert": ["0:top:20"]},
}


def cmd_demo(args):
    from .core.progress import PrintProgress
    args.inputs, args.brush = [], []   # demo takes no files; _options skips flags it lacks
    extras = DEMO_EXTRAS.get(args.example, {})
    args.component, args.insert = extras.get("component", []), extras.get("insert", [])
    layered, opts = _layered(args, PrintProgress())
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
    sp.add_argument("--json", metavar="FILE", help="write the plan (stackmold-plan/1) to FILE")
    sp.add_argument("-v", "--verbose", action="store_true", help="print progress of each stage")
    sp.set_defaults(func=cmd_plan)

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


def main(argv=None):
    _START[0] = time.perf_counter()
    p = parser()
    args = p.parse_args(argv)
    if not getattr(args, "func", None):
        p.print_help()
        return 2
    try:
        return args.func(args)
    except StackMoldError as exc:
        print(f"stackmold {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stackmold: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
