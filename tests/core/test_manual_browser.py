"""The manual renders in a real browser: headless Chromium loads
manual/index.html, and every step section comes out with its drawings,
its text and nothing left unresolved."""

import os
import re
import shutil
import subprocess
from html.parser import HTMLParser

import pytest

from StackMold.core.pipeline import Options
from StackMold.core.fabrication import parts as P, outputs

from test_fabrication import hand_plan, _block_with_component

CHROMIUM = next((p for p in ("/usr/bin/chromium", shutil.which("chromium") or "",
                             shutil.which("chromium-browser") or "") if p and os.path.exists(p)), None)


def _browser():
    if CHROMIUM:
        return CHROMIUM
    if os.environ.get("STACKMOLD_REQUIRE_BROWSER"):
        pytest.fail("STACKMOLD_REQUIRE_BROWSER is set but chromium is not installed "
                    "(apt-get install -y chromium)")
    pytest.skip("chromium is not installed")


def dump_dom(path):
    r = subprocess.run([_browser(), "--headless", "--no-sandbox", "--disable-gpu",
                        "--disable-background-networking", "--disable-extensions",
                        "--no-first-run", "--user-data-dir=" + os.path.join(os.path.dirname(path), ".chromium"),
                        "--dump-dom", "file://" + os.path.abspath(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


class Sections(HTMLParser):
    """Step sections of the rendered DOM and what each contains."""

    def __init__(self):
        super().__init__()
        self.sections = []
        self.depth = 0
        self.cur = None
        self.external = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if key in a and not a[key].startswith(("#", "data:")):
                self.external.append(a[key])
        if tag == "section" and "step" in (a.get("class") or "").split():
            self.cur = {"id": a.get("id"), "op": a.get("data-op"), "svgs": 0, "paths": 0,
                        "figures": [], "text": "", "checks": 0}
            self.depth = 1
            return
        if self.cur is None:
            return
        if tag == "section":
            self.depth += 1
        if tag == "svg":
            self.cur["svgs"] += 1
        if tag == "path":
            self.cur["paths"] += 1
        if tag == "figure":
            self.cur["figures"].append(a.get("class"))
        if tag == "li":
            self.cur["checks"] += 1

    def handle_endtag(self, tag):
        if self.cur is not None and tag == "section":
            self.depth -= 1
            if self.depth == 0:
                self.sections.append(self.cur)
                self.cur = None

    def handle_data(self, data):
        if self.cur is not None:
            self.cur["text"] += data


def _check_manual(out_dir, plan):
    html_path = os.path.join(out_dir, "manual", "index.html")
    dom = dump_dom(html_path)
    p = Sections()
    p.feed(dom)
    assert not p.external, p.external                     # self-contained
    assert len(p.sections) == len(plan.steps)
    for i, (sec, step) in enumerate(zip(p.sections, plan.steps)):
        assert sec["id"] == f"step-{i + 1}"
        assert sec["op"] == step["op"]
        assert sec["svgs"] == 2 and sec["figures"] == ["top", "side"], sec["id"]
        assert sec["paths"] >= 3, sec["id"]               # the drawing has content
        assert sec["checks"] >= 1, sec["id"]
        assert f"Step {i + 1}" in sec["text"]
        assert "None" not in sec["text"] and "{" not in sec["text"], sec["id"]
        if step["op"] == "cast":
            assert re.search(r"\d+(\.\d+)? ml", sec["text"]) and re.search(r"\d+(\.\d+)? g", sec["text"])
            assert "Pot life" in sec["text"] and "cure" in sec["text"]
            for e in step["elements"]:
                assert e in sec["text"]
        if step["op"] in ("insert_prop", "remove_prop"):
            assert step["element"] in sec["text"]
    for anchor in ('id="cutlist"', 'id="catalog"', 'id="time"', 'id="materials"'):
        assert anchor in dom
    return dom


def test_manual_renders_every_step_with_its_drawing(tmp_path):
    plan, lay = hand_plan()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    res = outputs.write_outputs(mold, plan, o, tmp_path / "m", step=False)
    dom = _check_manual(res.out_dir, plan)
    # the cut list names every laser part by its engraved label
    for part in mold.laser_parts():
        assert f"<td>{part.label}</td>" in dom


def test_manual_with_a_component(tmp_path):
    plan, lay = _block_with_component()
    o = Options()
    mold = P.make_parts(plan, lay, o)
    res = outputs.write_outputs(mold, plan, o, tmp_path / "m", step=False)
    dom = _check_manual(res.out_dir, plan)
    assert "F-led1" in dom and "print/F_led1.stl" in dom
