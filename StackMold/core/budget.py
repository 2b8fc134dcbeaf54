"""What a build will cost, estimated right after slicing, so that a model
that cannot be built here is refused in seconds with its numbers, not after
minutes of work or when memory runs out.

The figures are measured on this code: the plan, its step history and the
parts grow with the square of the element count (every step records every
element's state), and the sections with their vertex count."""

import os

from .errors import ParameterError

MAX_ELEMENTS = 5000            # without --force: more is a typo in the thickness or scale, mostly
BYTES_PER_ELEMENT_PAIR = 200   # step history: ~2 steps per element, each holding every element's state
BYTES_PER_VERTEX = 1500        # section polygons, their prepared copies and the part profiles
MEMORY_SHARE = 0.7             # of the memory available now: leave room for the rest of the machine


def available_memory():
    """Bytes of memory available now (MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def estimate(inst):
    """{'layers', 'elements', 'vertices', 'memory_bytes'} of planning and
    building this instance."""
    n_el = sum(len(layer.elements) for layer in inst.layers)
    n_v = 0
    for layer in inst.layers:
        for e in layer.elements:
            p = e.polygon
            n_v += len(p.exterior.coords) + sum(len(r.coords) for r in p.interiors)
    mem = BYTES_PER_ELEMENT_PAIR * n_el * n_el + BYTES_PER_VERTEX * n_v
    return {"layers": len(inst.layers), "elements": n_el, "vertices": n_v, "memory_bytes": mem}


def check_instance(inst, force=False, available=None):
    """ParameterError when the build would take more than this machine has
    (always), or more elements than a plausible mold (unless `force`)."""
    est = estimate(inst)
    n_el = est["elements"]
    what = (f"{est['layers']} layers with {n_el} elements ({est['vertices']} section vertices), "
            f"about {est['memory_bytes'] / 2**30:.1f} GiB to plan and build")
    if n_el > MAX_ELEMENTS and not force:
        raise ParameterError(f"the mold would have {what}, more than {MAX_ELEMENTS} elements",
                             "check the sheet thickness and scale (thicker sheets mean fewer layers), "
                             "or accept it with --force (ForceLargeMold in FreeCAD)")
    avail = available_memory() if available is None else available
    if avail is not None and est["memory_bytes"] > MEMORY_SHARE * avail:
        raise ParameterError(f"the mold would have {what}, but this machine has "
                             f"{avail / 2**30:.1f} GiB of memory available",
                             "use thicker sheets or a smaller model; --force cannot go past the memory there is")
    return est


def check_layers(n_layers, thickness, height, available=None):
    """Before slicing: every layer holds at least one element, so a layer
    count whose plan alone would not fit in memory is refused at once."""
    need = BYTES_PER_ELEMENT_PAIR * n_layers * n_layers
    avail = available_memory() if available is None else available
    if avail is not None and need > MEMORY_SHARE * avail:
        raise ParameterError(f"{n_layers} layers of {thickness:g} mm for a model {height:.4g} mm tall need at least "
                             f"{need / 2**30:.1f} GiB to plan, but this machine has {avail / 2**30:.1f} GiB available",
                             "use thicker sheets, or check the model's units (--scale / Scale)")


def check_bed(outline, bed, spacing=0.0):
    """ParameterError when a sheet (the outline R) fits the laser bed in
    neither orientation: said before any part is built."""
    if outline is None or outline.is_empty:
        return
    x0, y0, x1, y1 = outline.bounds
    w, h = x1 - x0, y1 - y0
    W, H = bed
    uw, uh = W - 2 * spacing, H - 2 * spacing
    if not any(a <= uw + 1e-9 and b <= uh + 1e-9 for a, b in ((w, h), (h, w))):
        raise ParameterError(f"the sheets ({w:.0f} x {h:.0f} mm, the model's footprint and its wall margin) do "
                             f"not fit the laser bed ({W:g} x {H:g} mm, less {spacing:g} mm spacing each side)",
                             "give a larger bed (--bed / BedWidth, BedHeight), a smaller margin (--margin / Margin), "
                             "or scale the model down (--scale / Scale)")
