"""Progress of the slow stages: the terminal display of the CLI, reports
often enough to cancel, and a cancel that stops cleanly."""

import io
import os
import pty
import re
import signal
import subprocess
import sys
import time

import pytest

import signals_default  # tests/core is on sys.path
from StackMold.core import examples, layering
from StackMold.core.progress import Cancelled, Progress, TerminalProgress

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_terminal_rewrites_one_line_in_place():
    out, clock = io.StringIO(), Clock()
    p = TerminalProgress(out, tty=True, clock=clock)
    p.stage("slicing", total=10)
    assert p.report(3, "left half")
    text = out.getvalue()
    assert text.startswith("\r\033[Kslicing")
    assert "\n" not in text                     # in place, no new lines
    clock.t = 1.0
    p.report(4)
    assert out.getvalue().endswith("\r\033[Kslicing 4/10 (40%)")
    before = out.getvalue()
    p.report(5)                                 # at once again: not redrawn
    assert out.getvalue() == before
    p.stage("planning")                         # open-ended: a count, no percent
    clock.t = 2.0
    p.report(2048)
    assert out.getvalue().split("\n")[-1].endswith("planning 2048")
    assert out.getvalue().count("\n") == 1      # the slicing line was ended, the planning one is open
    assert "slicing 5/10 (50%)\n" in out.getvalue()   # ended with its last count, though not redrawn at once
    p.end_line()
    assert out.getvalue().endswith("\n")


def test_plain_lines_when_not_a_terminal():
    out, clock = io.StringIO(), Clock()
    p = TerminalProgress(out, tty=False, clock=clock)
    p.stage("slicing", total=200)
    for k in range(1, 201):
        clock.t = k * 0.1
        p.report(k)
    lines = out.getvalue().splitlines()
    assert lines[0] == "[slicing]"
    assert "\r" not in out.getvalue() and "\033" not in out.getvalue()
    counts = lines[1:]
    assert 1 <= len(counts) <= 5                # a line every few seconds, not one per report
    assert all(c.strip().startswith("slicing ") and "/200 (" in c for c in counts)


def test_cancel_makes_every_later_report_say_stop():
    p = TerminalProgress(io.StringIO(), tty=False)
    p.stage("planning")
    assert p.report(1)
    p.cancel()
    assert p.report(2) is False
    p.stage("parts", total=3)
    assert p.report(1) is False
    assert p.where() == "parts 1/3"


class Record(Progress):
    def __init__(self, stop_at=None):
        self.seen = []
        self.stage_name = ""
        self.stop_at = stop_at

    def stage(self, name, total=None):
        self.stage_name = name

    def report(self, done, message=""):
        self.seen.append((self.stage_name, done))
        return not (self.stop_at and self.stop_at == (self.stage_name, len(
            [s for s in self.seen if s[0] == self.stage_name])))


@pytest.fixture(scope="module")
def figurine():
    ex = examples.get("figurine")
    opts = ex.options.checked()
    return ex, opts, layering.load_parts(ex.parts, opts)


def test_slicing_a_solid_reports_each_layer(figurine):
    ex, opts, models = figurine
    rec = Record()
    layered = layering.make_instance(models, ex.brushes, ex.components, opts, rec)
    slicing = [d for s, d in rec.seen if s == "slicing"]
    n = len(layered.instance.layers)
    # one report per layer of each part, not one per part
    assert len(slicing) >= len(models) * n
    assert slicing == sorted(slicing)


def test_cancel_while_slicing_stops_at_once(figurine):
    ex, opts, models = figurine
    rec = Record(stop_at=("slicing", 3))
    with pytest.raises(Cancelled):
        layering.make_instance(models, ex.brushes, ex.components, opts, rec)
    assert [s for s, _ in rec.seen].count("slicing") == 3
    assert "elements" not in [s for s, _ in rec.seen]


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))


def test_cli_plan_on_a_terminal_shows_progress_in_place(tmp_path):
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "StackMold", "plan", "--example", "four-layer-ab"],
                            cwd=str(tmp_path), env=_env(), stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    err = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        err += chunk
    out, _ = proc.communicate(timeout=120)
    os.close(master)
    assert proc.returncode == 0, err
    text = err.decode()
    assert "\r\033[Kplanning" in text
    assert b"\033" not in out and b"planning" not in out.split(b"\n")[0]   # the plan itself stays clean


def test_cli_build_without_a_terminal_prints_stage_lines(tmp_path):
    r = subprocess.run([sys.executable, "-m", "StackMold", "build", "--example", "four-layer-ab", "--out",
                        str(tmp_path / "mold"), "--no-step"], cwd=str(tmp_path), env=_env(),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for stage in ("[planning]", "[parts]", "[export]"):
        assert stage in r.stderr.splitlines(), r.stderr
    assert "\r" not in r.stderr and "\033" not in r.stderr


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals")
def test_ctrl_c_names_the_stage_it_stopped(tmp_path):
    out = tmp_path / "mold"
    env = dict(_env(), STACKMOLD_TEST_SLOW_OUTPUT="30")
    proc = subprocess.Popen([sys.executable, "-m", "StackMold", "build", "--example", "four-layer-ab",
                             "--out", str(out)], cwd=str(tmp_path), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=signals_default.PREEXEC)
    t0 = time.monotonic()
    while not (out.is_dir() and any(n.endswith(".tmp") for n in os.listdir(out))):
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() - t0 < 120, "gave up waiting"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert re.search(r"stopped by signal 2 \(Ctrl-C\) during (parts|nesting|export) \d+/\d+;", err), err
    assert "no half-written output is left" in err and "Traceback" not in err
    assert not out.exists()
