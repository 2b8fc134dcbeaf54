"""Every file of a build, written into a temporary folder beside `out_dir`
and moved into place only when complete: a failed build leaves the
previous outputs as they were.

    out_dir/
      laser/sheet_01.svg, sheet_01.dxf, ...   one per bed-sized stock sheet
      print/<part>.stl                         fixtures and inserts (all parts with all_stl)
      small_parts.svg                          catalog of parts too small for a label
      mold.step                                the assembly, one named part each
      manual/index.html                        the casting procedure
      plan.json                                the plan (stackmold-plan/1)
      report.json                              counts, cut length, times, amounts

The STEP assembly, the slowest file, is written by a forked child while
the parent writes the rest (see _start_step).
"""

import os
import shutil
import signal
import sys
import tempfile
import threading
from dataclasses import dataclass, field

from ..errors import StackMoldError
from ..progress import NULL, Cancelled
from .. import occ
from .. import planfile
from . import nesting, svg, dxf, manual, report as rep

X = occ.lazy("export")


@dataclass
class BuildResult:
    out_dir: str
    files: list = field(default_factory=list)     # paths relative to out_dir, sorted
    report: dict = field(default_factory=dict)


def _write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def _step(progress, done, message):
    if progress.report(done, message) is False:
        raise Cancelled(message)


def write_outputs(mold, plan, options, out_dir, progress=NULL, all_stl=False, step=True):
    """Write every file of the build into `out_dir` (replaced as a whole)."""
    progress = progress or NULL
    out_dir = os.path.abspath(str(out_dir))
    parent = os.path.dirname(out_dir)
    try:
        os.makedirs(parent, exist_ok=True)
    except OSError as exc:
        raise StackMoldError(f"cannot create the output folder {parent}: {exc.strerror}",
                             "choose a folder you can write to") from None
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise StackMoldError(f"{out_dir} exists and is not a folder", "give a folder path for the outputs")
    tmp = tempfile.mkdtemp(prefix="." + os.path.basename(out_dir) + ".", suffix=".tmp", dir=parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)    # mkdtemp makes it private; the outputs are not
    try:
        files, report = _write_all(mold, plan, options, tmp, progress, all_stl, step)
        _swap(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return BuildResult(out_dir, files, report)


def _swap(tmp, out_dir):
    old = None
    if os.path.exists(out_dir):
        old = out_dir + ".old"
        if os.path.exists(old):
            shutil.rmtree(old)
        os.replace(out_dir, old)
    try:
        os.replace(tmp, out_dir)
    except BaseException:
        if old:
            os.replace(old, out_dir)
        raise
    if old:
        shutil.rmtree(old, ignore_errors=True)


def _start_step(items, path):
    """Write the STEP assembly, in a forked child when that is safe (a
    process with no other threads, outside FreeCAD) so that the parent
    writes the laser files and the manual meanwhile: OCCT's STEP transfer
    is the longest single stage of a build. -> wait(cancel=False)."""
    if not hasattr(os, "fork") or threading.active_count() > 1 or "FreeCAD" in sys.modules:
        X.write_step(items, path)
        return lambda cancel=False: None
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:          # the child: write, answer on the pipe, never return
        code = 0
        try:
            os.close(r)
            X.write_step(items, path)
            answer = b"ok"
        except BaseException as exc:
            code = 1
            answer = b"!" + f"{type(exc).__name__}: {exc}".encode("utf-8", "replace")[:4000]
        try:
            os.write(w, answer)
        except BaseException:
            pass
        os._exit(code)
    os.close(w)
    done = []

    def wait(cancel=False):
        if done:
            return
        done.append(True)
        if cancel:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        # the pipe, not the exit status, tells how it went: with SIGCHLD
        # ignored the child is reaped before waitpid can see it
        with os.fdopen(r, "rb") as f:
            answer = f.read()
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
        if cancel or answer == b"ok":
            return
        if answer.startswith(b"!"):
            raise RuntimeError(answer[1:].decode("utf-8", "replace"))
        raise RuntimeError("the STEP writer stopped before it finished")
    return wait


def _write_all(mold, plan, options, root, progress, all_stl, step):
    wait = None
    if step:
        wait = _start_step([(p.id, p.shape, p.color) for p in mold.parts], os.path.join(root, "mold.step"))
    try:
        files, report = _write_rest(mold, plan, options, root, progress, all_stl, step, wait)
    except BaseException:
        if wait is not None:
            wait(cancel=True)
        raise
    return files, report


def _write_rest(mold, plan, options, root, progress, all_stl, step, wait):
    files = []
    laser = [p for p in mold.laser_parts()]
    progress.stage("nesting", total=len(laser))
    stocks = nesting.nest(laser, options.kerf, options.bed, options.part_spacing)
    placements = {pl.part_id: pl for st in stocks for pl in st.placements}
    progress.stage("export", total=len(stocks) + 4)
    svg.preset(options.laser_preset)   # unknown preset: fail before writing anything
    for st in stocks:
        name = f"laser/sheet_{st.index + 1:02d}"
        title = f"stock sheet {st.index + 1} of {len(stocks)}, {mold.thickness:g} mm"
        _write(os.path.join(root, name + ".svg"), svg.stock_svg(st, options.laser_preset, title))
        _write(os.path.join(root, name + ".dxf"), dxf.stock_dxf(st))
        files += [name + ".svg", name + ".dxf"]
        _step(progress, st.index + 1, name)
    cat = manual.catalog_svg(mold, real_mm=True)
    if cat:
        _write(os.path.join(root, "small_parts.svg"), '<?xml version="1.0" encoding="UTF-8"?>\n' + cat + "\n")
        files.append("small_parts.svg")
    os.makedirs(os.path.join(root, "print"), exist_ok=True)
    for p in mold.parts:
        if p.kind in ("fixture", "insert") or (all_stl and p.kind != "dissolvable"):
            X.write_stl(p.shape, os.path.join(root, "print", p.id + ".stl"))
            files.append(f"print/{p.id}.stl")
    if step:
        files.append("mold.step")     # under way since the start (see _start_step)
    _step(progress, len(stocks) + 2, "mold.step")
    _write(os.path.join(root, "plan.json"), planfile.dumps(rep.without_timings(plan)))
    files.append("plan.json")
    files += ["manual/index.html", "report.json"]
    report = rep.build_report(mold, plan, options, stocks, files)
    progress.stage("manual", total=1)
    html = manual.manual_html(mold, plan, options, stocks, report,
                              manual.catalog_svg(mold), placements)
    _write(os.path.join(root, "manual", "index.html"), html)
    _write(os.path.join(root, "report.json"), rep.dumps(report))
    _step(progress, 1, "manual")
    if wait is not None:
        wait()
    return sorted(files), report
