"""Mold parts (exact solids) and the files a maker takes to the laser
cutter, the printer and the bench.

    parts.make_parts(plan, layered, options, progress) -> parts.Mold
    outputs.write_outputs(mold, plan, options, out_dir, progress) -> outputs.BuildResult
"""
