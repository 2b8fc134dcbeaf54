"""The stages of StackMold as one facade, used by the CLI and by the FreeCAD
planner object alike:

    parts + materials + options
      -> load_parts      (exact B-rep or mesh, in the model's own frame)
      -> make_instance   (mold frame, mid-plane sections, elements, dissolvable fills)
      -> plan            (steps; proven optimal or best found)   <-> verify
      -> make_parts      (exact solids: sheets, props, brackets, box, fixtures, inserts)
      -> write_outputs   (SVG/DXF, STL, STEP, manual, report)

Every stage takes and returns plain values; none imports FreeCAD.
"""

from .castability import THRESHOLDS
from .progress import NULL


# the value types live in core.options; they are named here for the callers
from .options import BrepText, Brush, ComponentSpec, Options, PartSpec  # noqa: F401


def load_parts(specs, options=Options(), progress=NULL):
    from . import layering
    return layering.load_parts(specs, options.checked(), progress)


def make_instance(models, brushes=(), components=(), options=Options(), progress=NULL):
    from . import layering
    """-> model.Layered (its .instance is what the planner plans)."""
    from . import budget
    options = options.checked()
    layered = layering.make_instance(models, list(brushes), list(components), options, progress,
                                     dissolvable=options.dissolvable, force=options.force)
    budget.check_instance(layered.instance, force=options.force)   # before the costly stages
    return layered


def plan(instance, options=Options(), progress=NULL):
    """-> model.Plan with summary (casts, cures, lower bound, optimal...)."""
    from . import planner
    return planner.plan(instance, time_limit=options.time_limit, progress=progress, seed=options.seed,
                        castability={k: getattr(options, k) for k in THRESHOLDS},
                        vent_diameter=options.vent_diameter, spillage=options.spillage)


def verify(plan_):
    from . import verify as _verify
    return _verify.verify(plan_)


def make_parts(plan_, layered, options=Options(), progress=NULL, high_fidelity=()):
    """-> fabrication.parts.Mold: every named exact solid of the mold.

    `high_fidelity`: [(part index, faces)] reproduced by printed inserts. An
    insert that cannot be made is only a rougher surface, not a broken mold:
    it is reported in `mold.insert_notes` and the rest stands."""
    from .errors import StackMoldError
    from .fabrication import parts, inserts
    from . import budget
    budget.check_bed(plan_.instance.outline, options.bed, options.part_spacing)
    mold = parts.make_parts(plan_, layered, options.checked(), progress)
    mold.insert_notes = []
    for part_index, faces in high_fidelity:
        try:
            mold.parts.extend(inserts.inserts_for_faces(mold, layered, part_index, faces, options))
        except StackMoldError as exc:
            name = getattr(layered.models[part_index], "name", "") if part_index < len(layered.models) else ""
            note = f"no printed insert for part {name or part_index}: {exc}"
            mold.insert_notes.append(note)
    return mold


def write_outputs(mold, plan_, options, out_dir, progress=NULL, step=True, all_stl=False):
    """Laser SVG/DXF, print STL, the STEP assembly (unless step=False), the
    manual, plan.json and report.json into out_dir, replaced only when complete."""
    from .fabrication import outputs
    return outputs.write_outputs(mold, plan_, options.checked(), out_dir, progress, all_stl=all_stl, step=step)
