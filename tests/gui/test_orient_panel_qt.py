"""The Find cast direction panel's widgets under both Qt bindings (PySide2
through FreeCAD's shim, PySide6 through a shim laid out like FreeCAD 1.1's),
on Qt's offscreen platform with FreeCAD itself stubbed out: the ranked
table, the picked row, the chart drawn within the panel's width, and Stop
ending a real advisor run in its worker thread. The whole command in real
FreeCAD is test_orient_gui.py."""

import os

import pytest

import freecad_env
from test_gui import _site_packages
from test_qt_bindings import ROOT, _pyside6_python, _run

CHILD = r"""
import json, os, sys
from unittest import mock
for m in ("FreeCAD", "FreeCADGui", "Part", "Mesh", "MeshPart"):
    sys.modules[m] = mock.MagicMock()      # the panel's widgets need none of them
sys.path.insert(0, os.path.join(os.getcwd(), "tests", "core"))
from PySide import QtGui
app = QtGui.QApplication.instance() or QtGui.QApplication([])
from StackMold.gui import orient_panel as op
from StackMold.core import orient, pipeline
from test_orient import _tee, OPTS
models = pipeline.load_parts(_tee(), OPTS)
adv = orient.advise(models, options=OPTS, jobs=1)
planner = mock.MagicMock()
planner.SheetThickness.Value = 3.0
p = op.OrientPanel(planner, start=False)
p.form.resize(280, 900)
p.form.show()
app.processEvents()
p.show_advice(adv)
first = p.picked() is adv.evaluations[0]
p.table.selectRow(1)
app.processEvents()
pm = p.chart.pixmap()
out = {"binding": QtGui.QDialogButtonBox.__module__, "buttons": p.getStandardButtons(),
       "rows": p.table.rowCount(), "evaluations": len(adv.evaluations), "first_picked": first,
       "second_picked": p.picked() is adv.evaluations[1], "pick_text": p.pick.text(),
       "chart": [pm.width(), pm.height()] if pm is not None and not pm.isNull() else None,
       "chart_label": p.chart.width(), "min_width": p.form.minimumSizeHint().width(),
       "casts_cell": p.table.item(0, 2).text(), "best_casts": adv.best.casts}
job = dict(models=models, brushes=[], components=[], options=OPTS, thicknesses=[3.0], given=(0.0, 0.0, 1.0))
p.run = op.AdvisorRun(job).start()
p.timer.start()
p.stop()
out["stopped"] = p.wait(60)
out["cancelled"] = [p.run.cancelled, p.run.advice is None, p.run.done, p.run.total, p.status.text(),
                    p.run.thread.is_alive()]
print("RESULT " + json.dumps(out))
"""


def _shim(tmp_path):
    # FreeCAD 1.1's shim, with QtSvg as FreeCAD has it
    shim = tmp_path / "shim" / "PySide"
    shim.mkdir(parents=True)
    (shim / "__init__.py").write_text("from PySide6 import __version__\n")
    (shim / "QtCore.py").write_text("from PySide6.QtCore import *\n")
    (shim / "QtGui.py").write_text("from PySide6.QtGui import *\nfrom PySide6.QtWidgets import *\n")
    (shim / "QtSvg.py").write_text("from PySide6.QtSvg import *\n")
    return str(tmp_path / "shim")


def _check(res):
    assert res["rows"] == res["evaluations"] > 2
    assert res["first_picked"] and res["second_picked"] and "OK casts along" in res["pick_text"]
    assert res["casts_cell"] == str(res["best_casts"])
    assert res["chart"] is not None and res["chart"][0] <= res["chart_label"] + 1
    assert res["min_width"] <= 320          # fits the default Combo View
    stopped, (cancelled, no_advice, done, total, status, alive) = res["stopped"], res["cancelled"]
    assert stopped and cancelled and no_advice and done < total and not alive
    assert status.startswith("Cancelled after")
    assert isinstance(res["buttons"], int) and res["buttons"] > 0


def _in_root(fn, *args):
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        return fn(*args)
    finally:
        os.chdir(here)


@pytest.mark.slow
def test_orient_panel_under_pyside6(tmp_path):
    res = _in_root(_run, _pyside6_python(), [_shim(tmp_path), _site_packages()], CHILD)
    assert res["binding"].startswith("PySide6.")
    _check(res)


def test_orient_panel_under_freecads_pyside2():
    info = freecad_env.probe()
    res = _in_root(_run, info["python"], [info["ext"], _site_packages()], CHILD)
    assert res["binding"].startswith("PySide2.")
    _check(res)
