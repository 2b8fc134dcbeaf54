"""Find cast direction: the advisor's task panel.

The advisor (core/orient.py) slices and plans the mold's current parts,
brushes, components and options along every candidate cast direction, for
each stock thickness asked, and ranks them: fewest casts, then cures, then
time. The panel runs it in a worker thread (one process, so that FreeCAD
is not forked or re-spawned) while a timer shows its progress, so the
window stays responsive; Stop takes effect after the candidate under way.
Then it lists the ranked candidates and draws the polar chart; picking a
row and pressing OK sets CastDirection and SheetThickness on the mold and
recomputes it once, as one undo step recorded as a macro line.

FreeCAD objects are read only in the main thread (the inputs are gathered
and the parts loaded before the worker starts); the worker runs plain core
code.
"""

import re
import threading

import FreeCADGui as Gui
from PySide import QtCore, QtGui

from ..app import make
from ..app import planner_object as po
from ..core import orient, pipeline
from ..core.errors import ParameterError, StackMoldError
from ..core.progress import Cancelled, Progress
from . import commands, qt_buttons

COLUMNS = ("direction", "mm", "casts", "cures", "props", "sheets", "max dev", "total h", "proven")
COLUMN_TIPS = ("Cast direction (bold: the mold's current one)", "Sheet thickness (mm)", "Casts", "Cures",
               "Prop insertions and removals", "Sheets (layers)", "Largest deviation from the model (mm)",
               "Hours to a finished part: laser, bench and curing", "Whether the cast count is proven minimal")
CHART_WIDTH = 270          # px: the chart fits the default Combo View width
POLL_MS = 100
TITLE = "Set cast direction"      # the undo step of OK (make.edit is told the name)

current = None             # the open panel (scripts and tests reach it here)
_last_run = None           # the last advisor run, which may still be finishing after its panel closed


# ---------------------------------------------------------------- the work

def parse_thicknesses(text):
    """'1.5, 3 6' -> [1.5, 3.0, 6.0] (mm)."""
    words = [w for w in re.split(r"[,;\s]+", text.strip()) if w]
    if not words:
        raise ParameterError("no sheet thickness given", "type one or more thicknesses in mm, e.g. 3 or 1.5, 3, 6")
    out = []
    for w in words:
        try:
            t = float(w.replace("mm", ""))
        except ValueError:
            raise ParameterError(f"sheet thickness '{w}' is not a number",
                                 "type thicknesses in mm separated by commas, e.g. 1.5, 3, 6") from None
        if not t > 0:
            raise ParameterError(f"sheet thickness {w} mm is not positive", "give a thickness like 3 (mm)")
        if t not in out:
            out.append(t)
    return out


def advisor_job(planner, thicknesses):
    """What the advisor needs, read from the mold the way its recompute
    reads it (planner_object.gather_inputs): main thread only."""
    inputs = po.gather_inputs(planner)
    opts = inputs.options.checked()
    models = pipeline.load_parts(inputs.specs, opts)
    return dict(models=models, brushes=inputs.brushes, components=inputs.components, options=opts,
                thicknesses=list(thicknesses), given=tuple(opts.direction))


class AdvisorRun(Progress):
    """One advisor run in a worker thread. The panel polls its figures;
    report() returning False after stop() makes the advisor raise Cancelled
    and end (core/orient.py)."""

    def __init__(self, job):
        self.job = job
        self.total = 0
        self.done = 0
        self.label = ""
        self.cancelled = False
        self.finished = False
        self.advice = None
        self.error = None
        self.thread = threading.Thread(target=self._main, name="StackMold advisor", daemon=True)

    def start(self):
        self.thread.start()
        return self

    def stop(self):
        self.cancelled = True

    @property
    def running(self):
        return self.thread.is_alive() and not self.finished

    # Progress, called from the worker
    def stage(self, name, total=None):
        self.total = int(total or 0)

    def report(self, done, message=""):
        self.done, self.label = int(done), str(message)
        return not self.cancelled

    def _main(self):
        j = self.job
        try:
            self.advice = orient.advise(j["models"], j["brushes"], j["components"], j["options"],
                                        thicknesses=j["thicknesses"], jobs=1, given=j["given"], progress=self)
        except Cancelled:
            self.cancelled = True
        except StackMoldError as exc:
            self.error = exc
        except Exception as exc:       # shown, not swallowed by the thread
            self.error = RuntimeError(f"internal error: {type(exc).__name__}: {exc}")
        finally:
            self.finished = True


@commands._recorded
def set_cast_direction(planner, direction, thickness, orientation=None):
    """Cast along `direction` with `thickness` mm stock, and recompute the
    mold once (one undo step, "Set cast direction"). `orientation`: how the
    choice compared (orient.choice_record), kept on the mold for its export's
    report and manual."""
    d = tuple(float(x) for x in direction)
    if len(d) != 3 or sum(x * x for x in d) == 0:
        raise ParameterError(f"cast direction {direction!r} is not a direction",
                             "give three numbers that are not all 0, e.g. (0, 0, 1)")
    if not float(thickness) > 0:
        raise ParameterError(f"sheet thickness {thickness} mm is not positive", "give a thickness like 3 (mm)")
    if orientation is not None:
        make.note_orientation(planner, dict(orientation, chosen=[float(x) for x in d], thickness=float(thickness)))
    return make.edit(planner, undo=TITLE, CastDirection=d, SheetThickness=float(thickness))


def macro_line(planner, direction, thickness, orientation=None):
    d = ", ".join(repr(float(x) + 0.0) for x in direction)
    rec = "" if orientation is None else f", {orientation!r}"
    return (f"StackMold.gui.orient_panel.set_cast_direction({commands._ref(planner)}, ({d}), "
            f"{float(thickness)!r}{rec})")


# ---------------------------------------------------------------- display

def _cells(e):
    d = ", ".join(f"{x:+.2f}" for x in e.direction)
    if e.planned:
        proven = "yes" if e.proven else f"gap {e.casts - e.lower_bound}"
        return [d, f"{e.thickness:g}", str(e.casts), str(e.cures), str(e.prop_ops), str(e.sheets),
                f"{e.max_deviation_mm:.2f}", f"{e.total_hours:.1f}", proven]
    if e.pruned:
        return [d, f"{e.thickness:g}", f">={e.lower_bound}", "", "", str(e.sheets or ""), "", "", "not planned"]
    return [d, f"{e.thickness:g}", "-", "", "", "", "", "", "no mold"]


def _tooltip(e):
    src = ", ".join(e.sources)
    if e.planned:
        return (f"{e.casts} casts, {e.cures} cures, {e.prop_ops} prop and {e.sheet_ops} sheet operations, "
                f"{e.sheets} sheets ({e.stack_height_mm:.1f} mm), deviation max {e.max_deviation_mm:.2f} / "
                f"mean {e.mean_deviation_mm:.2f} mm, laser {e.laser_minutes:.0f} min, {e.total_hours:.1f} h "
                f"to a finished part; from: {src}")
    if e.pruned:
        return f"at least {e.lower_bound} casts: its lower bound is above the best, so it was not planned; from: {src}"
    return f"no mold along this direction: {e.error}"


def chart_with_pick(adv, ev):
    """The advisor's chart with the picked candidate ringed in blue."""
    svg = orient.chart_svg(adv)
    if not svg or ev is None:
        return svg
    size = 360
    px, py = orient._polar(ev.direction, size / 2.0, size * 0.42)
    ring = (f'<circle cx="{px:.1f}" cy="{py:.1f}" r="11" fill="none" stroke="#1f5fbf" stroke-width="3">'
            f'<title>picked</title></circle>')
    return svg.replace("</svg>", ring + "\n</svg>")


def svg_pixmap(svg, width=CHART_WIDTH):
    """An SVG drawn at `width` px (None when Qt cannot draw SVG)."""
    try:
        from PySide import QtSvg
    except ImportError:
        return None
    renderer = QtSvg.QSvgRenderer(QtCore.QByteArray(svg.encode("utf-8")))
    if not renderer.isValid():
        return None
    size = renderer.defaultSize()
    height = max(1, int(round(width * size.height() / max(1, size.width()))))
    image = QtGui.QImage(width, height, QtGui.QImage.Format_ARGB32)
    image.fill(QtGui.QColor("white"))
    painter = QtGui.QPainter(image)
    try:
        renderer.render(painter)
    finally:
        painter.end()
    return QtGui.QPixmap.fromImage(image)


class ChartLabel(QtGui.QLabel):
    """The chart, drawn again at the label's width whenever it changes, so
    it fits however wide the Combo View is."""

    def __init__(self):
        super().__init__()
        self.svg = ""
        self.setAlignment(QtCore.Qt.AlignCenter)
        self.setSizePolicy(QtGui.QSizePolicy.Ignored, QtGui.QSizePolicy.Fixed)

    def set_svg(self, svg):
        self.svg = svg or ""
        self._draw()

    def _draw(self):
        if not self.svg:
            self.clear()
            self.setFixedHeight(0)
            return
        width = max(120, min(CHART_WIDTH, self.width() if self.isVisible() else CHART_WIDTH))
        pm = svg_pixmap(self.svg, width)
        if pm is None:
            self.setText("(the chart needs Qt's SVG module)")
            self.setFixedHeight(self.sizeHint().height())
            return
        self.setPixmap(pm)
        self.setFixedHeight(pm.height())

    def resizeEvent(self, event):
        super().resizeEvent(event)
        pm = self.pixmap()
        if self.svg and (pm is None or abs(pm.width() - min(CHART_WIDTH, self.width())) > 2):
            self._draw()


# ---------------------------------------------------------------- the panel

class OrientPanel:
    """Task panel: thicknesses to try, the run with its progress and Stop,
    then the ranked table and the chart. OK applies the picked row."""

    def __init__(self, planner, start=True):
        global current
        self.planner = planner
        self.run = None
        self.advice = None
        self.form = QtGui.QWidget()
        self.form.setWindowTitle("Find cast direction")
        lay = QtGui.QVBoxLayout(self.form)
        row = QtGui.QHBoxLayout()
        row.addWidget(QtGui.QLabel("Sheets (mm):"))
        self.thicknesses = QtGui.QLineEdit(f"{float(planner.SheetThickness.Value):g}")
        self.thicknesses.setToolTip("Stock thicknesses to try, in mm, e.g. 1.5, 3, 6")
        row.addWidget(self.thicknesses, 1)
        self.run_button = QtGui.QPushButton("Run")
        self.run_button.setToolTip("Evaluate every candidate cast direction at these thicknesses")
        row.addWidget(self.run_button)
        lay.addLayout(row)
        row = QtGui.QHBoxLayout()
        self.bar = QtGui.QProgressBar()
        self.bar.setRange(0, 1)
        self.bar.setValue(0)
        row.addWidget(self.bar, 1)
        self.stop_button = QtGui.QPushButton("Stop")
        self.stop_button.setToolTip("Cancel the run (after the candidate under way)")
        self.stop_button.setEnabled(False)
        row.addWidget(self.stop_button)
        lay.addLayout(row)
        self.status = QtGui.QLabel("")
        self.status.setWordWrap(True)
        lay.addWidget(self.status)
        self.table = QtGui.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(list(COLUMNS))
        for c, tip in enumerate(COLUMN_TIPS):
            self.table.horizontalHeaderItem(c).setToolTip(tip)
        self.table.setSelectionBehavior(QtGui.QAbstractItemView.SelectRows)
        self.table.setSelectionMode(QtGui.QAbstractItemView.SingleSelection)
        self.table.setEditTriggers(QtGui.QAbstractItemView.NoEditTriggers)
        self.table.setHorizontalScrollMode(QtGui.QAbstractItemView.ScrollPerPixel)
        self.table.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarAsNeeded)
        self.table.verticalHeader().setDefaultSectionSize(self.table.fontMetrics().height() + 6)
        self.table.setMinimumHeight(160)
        self.table.setSizePolicy(QtGui.QSizePolicy.Ignored, QtGui.QSizePolicy.Expanding)
        lay.addWidget(self.table, 2)
        self.chart = ChartLabel()
        lay.addWidget(self.chart)
        self.pick = QtGui.QLabel("Pick a row and press OK: the mold gets that cast direction and sheet "
                                 "thickness and is recomputed.")
        self.pick.setWordWrap(True)
        lay.addWidget(self.pick)
        self.timer = QtCore.QTimer()
        self.timer.setInterval(POLL_MS)
        self.timer.timeout.connect(self._poll)
        self.run_button.clicked.connect(self.start)
        self.stop_button.clicked.connect(self.stop)
        self.table.itemSelectionChanged.connect(self._picked)
        current = self
        if start:
            self.start()

    # -- running
    def start(self):
        global _last_run
        if self.run is not None and self.run.running:
            return False
        try:
            thicknesses = parse_thicknesses(self.thicknesses.text())
            job = advisor_job(self.planner, thicknesses)
        except StackMoldError as exc:
            self.status.setText(f"Cannot run: {exc}")
            return False
        if _last_run is not None and _last_run.thread.is_alive():
            _last_run.stop()              # a run from a closed panel: it ends after its candidate
            _last_run.thread.join()
        self.advice = None
        self.table.setRowCount(0)
        self.chart.set_svg("")
        self.run = _last_run = AdvisorRun(job).start()
        self.bar.setRange(0, 0)           # busy until the first stage says how many
        self.run_button.setEnabled(False)
        self.stop_button.setEnabled(True)
        self.status.setText(f"Evaluating cast directions at {', '.join(f'{t:g}' for t in thicknesses)} mm...")
        self.timer.start()
        return True

    def stop(self):
        if self.run is not None:
            self.run.stop()
            self.stop_button.setEnabled(False)
            self.status.setText("Stopping after the candidate under way...")

    def _poll(self):
        run = self.run
        if run is None:
            self.timer.stop()
            return
        if run.total:
            self.bar.setRange(0, run.total)
            self.bar.setValue(run.done)
        if not run.finished:
            if run.label and not run.cancelled:
                self.status.setText(f"{run.done} of {run.total}: {run.label}")
            return
        self.timer.stop()
        self.run_button.setEnabled(True)
        self.stop_button.setEnabled(False)
        if run.error is not None:
            self.bar.setRange(0, 1)
            self.bar.setValue(0)
            self.status.setText(f"No advice: {run.error}")
        elif run.cancelled or run.advice is None:
            self.bar.setRange(0, max(1, run.total))
            self.status.setText(f"Cancelled after {run.done} of {run.total} candidates; nothing was changed.")
        else:
            self.bar.setValue(self.bar.maximum())
            self.show_advice(run.advice)

    def wait(self, timeout=None):
        """Scripts and tests: process events until the run is over."""
        import time
        end = None if timeout is None else time.time() + timeout
        while self.run is not None and (self.run.running or self.timer.isActive()):
            QtGui.QApplication.processEvents()
            if end is not None and time.time() > end:
                return False
            time.sleep(0.02)
        return True

    # -- results
    def show_advice(self, adv):
        self.advice = adv
        evs = adv.evaluations
        self.table.blockSignals(True)
        self.table.setRowCount(len(evs))
        for i, e in enumerate(evs):
            tip = _tooltip(e)
            for c, text in enumerate(_cells(e)):
                item = QtGui.QTableWidgetItem(text)
                item.setToolTip(tip)
                if c > 0:
                    item.setTextAlignment(qt_buttons.as_int(QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter))
                if not e.planned and not e.pruned:
                    item.setFlags(item.flags() & ~QtCore.Qt.ItemIsSelectable)
                if c == 0 and "given" in e.sources:      # where the mold casts now
                    font = item.font()
                    font.setBold(True)
                    item.setFont(font)
                self.table.setItem(i, c, item)
        self.table.resizeColumnsToContents()
        self.table.blockSignals(False)
        best = adv.best
        planned = sum(1 for e in evs if e.planned)
        self.status.setText(f"Best: {best.casts} casts, {best.cures} cures along "
                            f"{', '.join(f'{x:+.2f}' for x in best.direction)} at {best.thickness:g} mm "
                            f"({len(evs)} candidates, {planned} planned, {adv.pruned} not planned as their "
                            f"bound was worse; {adv.seconds:.1f} s).")
        self.table.selectRow(0)
        self._picked()

    def picked(self):
        """The evaluation of the picked row, or None."""
        if self.advice is None:
            return None
        rows = sorted({i.row() for i in self.table.selectedIndexes()})
        if not rows or rows[0] >= len(self.advice.evaluations):
            return None
        return self.advice.evaluations[rows[0]]

    def _picked(self):
        ev = self.picked()
        if self.advice is None:
            return
        self.chart.set_svg(chart_with_pick(self.advice, ev))
        if ev is not None:
            casts = f"{ev.casts} casts" if ev.planned else f"at least {ev.lower_bound} casts"
            self.pick.setText(f"OK casts along {', '.join(f'{x:+.3f}' for x in ev.direction)} "
                              f"with {ev.thickness:g} mm sheets ({casts}) and recomputes the mold.")

    # -- task dialog
    def getStandardButtons(self):
        return qt_buttons.standard_buttons("Ok", "Cancel")

    def accept(self):
        ev = self.picked()
        if self.run is not None and self.run.running:
            self.status.setText("Still evaluating: wait for the table, or Stop, then pick a row.")
            return False
        if ev is None:
            self.status.setText("Pick a row of the table first (Run, if the table is empty).")
            return False
        if not ev.planned and not ev.pruned:
            self.status.setText(f"That direction gives no mold ({ev.error}): pick another row.")
            return False
        planner = self.planner
        try:
            alive = planner.Document is not None and planner.Document.getObject(planner.Name) is not None
        except Exception:          # deleted while the panel was open
            alive = False
        if not alive:
            self._close()
            commands._report("Find cast direction", "the mold was deleted while the panel was open: nothing set")
            return True
        Gui.addModule("StackMold.gui.orient_panel")
        record = orient.choice_record(self.advice, ev)
        commands._do(planner.Document, TITLE, macro_line(planner, ev.direction, ev.thickness, record))
        self._close()
        if commands.failed(planner):
            commands._report("Find cast direction", planner.Status)
        return True

    def reject(self):
        self._close()
        return True

    def _close(self):
        global current
        if self.run is not None:
            self.run.stop()
        self.timer.stop()
        if current is self:
            current = None
        Gui.Control.closeDialog()


def open_panel(planner):
    panel = OrientPanel(planner)
    Gui.Control.showDialog(panel)
    return panel
