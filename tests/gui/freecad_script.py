"""What the scripts the GUI tests run inside real FreeCAD share: the JSON
verdict (`check`, `finish`), pumping Qt events, and `start`, which runs
the script's main once FreeCAD's event loop is up, under a watchdog.
FreeCAD exits 0 even when a command raised, so the result file is the
verdict; `finish` writes it and quits FreeCAD itself."""

import json
import os
import sys
import time
import traceback

RESULT = os.environ.get("STACKMOLD_GUI_RESULT", "/tmp/stackmold-gui-result.json")
OUT = os.environ.get("STACKMOLD_GUI_OUT", "/tmp/stackmold-gui-out")

report = {"pass": False, "checks": {}, "errors": [], "files": {}, "timings": {}, "sizes": {}}
_done = []
_timers = []   # the started callables, kept alive until they run


def check(name, ok, detail=""):
    report["checks"][name] = {"ok": bool(ok), "detail": str(detail)[:2000]}
    return ok


def finish():
    if _done:
        return
    _done.append(True)
    report["pass"] = bool(report["checks"]) and not report["errors"] and all(
        c["ok"] for c in report["checks"].values())
    try:
        with open(RESULT + ".tmp", "w") as f:
            json.dump(report, f, indent=1)
        os.replace(RESULT + ".tmp", RESULT)
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            import FreeCAD
            for name in list(FreeCAD.listDocuments()):
                FreeCAD.closeDocument(name)
        except Exception:
            pass
        os._exit(0)


def process_events(seconds=0.2):
    from PySide import QtGui
    end = time.time() + seconds
    while time.time() < end:
        QtGui.QApplication.processEvents()
        time.sleep(0.02)


def start(main, timeout):
    """Run main() 0.5 s after FreeCAD's event loop starts (so the 3D view
    is realised); after `timeout` seconds the watchdog writes the verdict."""
    os.environ["STACKMOLD_NO_DIALOGS"] = "1"
    from PySide import QtCore

    def run():
        try:
            main()
        except Exception:
            report["errors"].append(traceback.format_exc())
        finish()

    def watchdog():
        report["errors"].append(f"timed out after {timeout} s (a dialog may have blocked)")
        finish()

    _timers.extend([run, watchdog])
    QtCore.QTimer.singleShot(500, run)
    QtCore.QTimer.singleShot(int(timeout * 1000), watchdog)
