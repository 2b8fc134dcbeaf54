"""Every file of a build, written into a staging folder inside `out_dir`
and moved into place only when complete: a failed build leaves the
previous outputs as they were. `out_dir` is a folder StackMold owns
(core/outdir.py): its manifest lists what it wrote, and nothing else in it
is replaced.

    out_dir/
      laser/sheet_01.svg, sheet_01.dxf, ...   one per bed-sized stock sheet
      print/<part>.stl                         fixtures and inserts (all parts with all_stl)
      small_parts.svg                          catalog of parts too small for a label
      orientation.svg                          casts per cast direction (when --direction auto chose it)
      mold.step                                the assembly, one named part each
      manual/index.html                        the casting procedure
      plan.json                                the plan (stackmold-plan/1)
      report.json                              counts, cut length, times, amounts

The STEP assembly, the slowest file, is written by a forked child while
the parent writes the rest (see _start_step).
"""

import os
import signal
import sys
import threading
from dataclasses import dataclass, field

from ..progress import NULL, Cancelled
from .. import occ, outdir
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


def write_outputs(mold, plan, options, out_dir, progress=NULL, all_stl=False, step=True, inputs=()):
    """Write every file of the build into `out_dir`, a new folder or one an
    earlier build wrote (core/outdir.py): only the files of the earlier
    build are replaced or removed, anything else there stays. `inputs`:
    files the build read, which must not lie in `out_dir`."""
    progress = progress or NULL
    with outdir.OwnedFolder(out_dir, inputs) as out:
        files, report = _write_all(mold, plan, options, out.staging, progress, all_stl, step)
        out.commit(files)
    return BuildResult(out.path, files, report)


def _hold(what):
    """Test hook: STACKMOLD_TEST_SLOW_OUTPUT=SECONDS makes the writing last
    that long, so that tests can signal or race a build while it writes."""
    s = os.environ.get("STACKMOLD_TEST_SLOW_OUTPUT")
    if s:
        import time
        time.sleep(float(s))


def _child_setup():
    # The STEP child dies with its parent, and leaves signals to the parent.
    for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, signal.SIG_DFL)
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)    # PR_SET_PDEATHSIG
    except Exception:
        pass


def _start_step(items, path):
    """Write the STEP assembly, in a forked child when that is safe (a
    process with no other threads, outside FreeCAD) so that the parent
    writes the laser files and the manual meanwhile: OCCT's STEP transfer
    is the longest single stage of a build. -> wait(cancel=False); a
    cancelled or interrupted wait kills the child and reaps it."""
    if not hasattr(os, "fork") or threading.active_count() > 1 or "FreeCAD" in sys.modules:
        X.write_step(items, path)
        return lambda cancel=False: None
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:          # the child: write, answer on the pipe, never return
        code = 0
        try:
            _child_setup()
            os.close(r)
            _hold("step")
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
    state = {"reaped": False, "answer": None}

    def _kill_and_reap():
        if state["reaped"]:
            return
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
        state["reaped"] = True
        try:
            os.close(r)
        except OSError:
            pass

    def wait(cancel=False):
        if state["reaped"]:
            return
        if cancel:
            _kill_and_reap()
            return
        try:
            # the pipe, not the exit status, tells how it went: with SIGCHLD
            # ignored the child is reaped before waitpid can see it
            with os.fdopen(os.dup(r), "rb") as f:
                answer = f.read()
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass
            state["reaped"] = True
            os.close(r)
        except BaseException:
            _kill_and_reap()      # a signal while waiting: the child goes too
            raise
        if answer == b"ok":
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
    chart = (plan.extra or {}).get(rep.ORIENTATION_CHART)
    if chart:     # --direction auto: casts per direction, the chosen one ringed
        _write(os.path.join(root, rep.ORIENTATION_FILE), '<?xml version="1.0" encoding="UTF-8"?>\n' + chart + "\n")
        files.append(rep.ORIENTATION_FILE)
    os.makedirs(os.path.join(root, "print"), exist_ok=True)
    for p in mold.parts:
        if p.kind in ("fixture", "insert") or (all_stl and p.kind != "dissolvable"):
            X.write_stl(p.shape, os.path.join(root, "print", p.id + ".stl"))
            files.append(f"print/{p.id}.stl")
            _step(progress, len(stocks) + 1, p.id)
    if step:
        files.append("mold.step")     # under way since the start (see _start_step)
    _step(progress, len(stocks) + 2, "mold.step")
    _write(os.path.join(root, "plan.json"), planfile.dumps(rep.without_timings(plan)))
    files.append("plan.json")
    files += ["manual/index.html", "report.json"]
    report = rep.build_report(mold, plan, options, stocks, files)
    progress.stage("manual", total=1)
    _hold("manual")
    html = manual.manual_html(mold, plan, options, stocks, report,
                              manual.catalog_svg(mold), placements)
    _write(os.path.join(root, "manual", "index.html"), html)
    _write(os.path.join(root, "report.json"), rep.dumps(report))
    _step(progress, 1, "manual")
    if wait is not None:
        wait()
    return sorted(files), report
