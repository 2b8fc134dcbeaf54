"""The command line: help for every sub-command, clear errors, no tracebacks."""

import json
import subprocess
import sys

import pytest

from StackMold import cli

SUBCOMMANDS = ["plan", "verify", "build", "demo", "materials", "examples"]


def run(*argv):
    return subprocess.run([sys.executable, "-m", "StackMold", *argv], capture_output=True, text=True, timeout=600)


def test_help_lists_subcommands():
    r = run("--help")
    assert r.returncode == 0
    for s in SUBCOMMANDS:
        assert s in r.stdout


@pytest.mark.parametrize("sub", SUBCOMMANDS)
def test_each_subcommand_has_help(sub, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([sub, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: stackmold " + sub)


def test_materials_lists_the_library(capsys):
    assert cli.main(["materials"]) == 0
    out = capsys.readouterr().out
    for name in ("resin_black", "resin_white", "silicone_blue", "silicone_red", "silicone_green", "plaster", "beeswax"):
        assert name in out
    assert cli.main(["materials", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["beeswax"]["dissolvable"] is True


def test_user_materials_file(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('[jesmonite]\nkind = "plaster"\ncolor = "#ddccbb"\ndensity_g_per_ml = 1.8\ncure_minutes = 45\n')
    assert cli.main(["materials", "--materials", str(f)]) == 0
    assert "jesmonite" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert cli.main(["materials", "--materials", str(bad)]) == 2
    assert "not valid JSON" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["plan"], "no input given"),
    (["plan", "model.stl"], "has no material"),
    (["plan", "model.stl:unobtainium"], "unknown material"),
    (["plan", "--example", "four-layer-ab", "--thickness", "0"], "not positive"),
    (["plan", "--example", "four-layer-ab", "--thickness", "-2"], "not positive"),
    (["verify", "/nonexistent/plan.json"], "cannot read"),
])
def test_user_errors_are_clear(argv, words):
    r = run(*argv)
    assert r.returncode != 0
    assert words in r.stderr
    assert "Traceback" not in r.stderr


def test_plan_then_verify_round_trip(tmp_path):
    plan = tmp_path / "ab.json"
    r = run("plan", "--example", "four-layer-ab", "--json", str(plan))
    assert r.returncode == 0, r.stderr
    assert "3 casts" in r.stdout and "proven optimal" in r.stdout
    assert "Add sheet S00" in r.stdout
    r = run("verify", str(plan))
    assert r.returncode == 0 and "valid" in r.stdout
    # the all-A-first cast order: invalid, with the step and the reason
    doc = json.loads(plan.read_text())
    doc["steps"] = [{"op": "add_sheets", "to": 4}, {"op": "insert_prop", "element": "e2"},
                    {"op": "insert_prop", "element": "e4"},
                    {"op": "cast", "material": "resin_black", "elements": ["e0", "e1", "e3", "e5"]},
                    {"op": "cure", "minutes": 240}, {"op": "demold"}]
    doc.pop("summary")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    r = run("verify", str(bad))
    assert r.returncode == 1
    assert "e2" in r.stderr and "Traceback" not in r.stderr
    truncated = tmp_path / "cut.json"
    truncated.write_text(plan.read_text()[:200])
    r = run("verify", str(truncated))
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_plan_a_layered_instance_file():
    from pathlib import Path
    inst = Path(__file__).resolve().parents[2] / "resources" / "examples" / "figurine-layers.json"
    r = run("plan", str(inst))
    assert r.returncode == 0, r.stderr
    assert "3 casts" in r.stdout


def test_plan_mesh_parts_with_materials(tmp_path):
    from meshes import box, write_stl   # tests/core is on sys.path
    # two stacked boxes as binary STL, the second overriding the first where they overlap
    write_stl(tmp_path / "body.stl", *box(0, 0, 0, 30, 20, 12))
    write_stl(tmp_path / "cap.stl", *box(0, 0, 6, 30, 20, 12))
    out = tmp_path / "plan.json"
    r = run("plan", f"{tmp_path / 'body.stl'}:resin_white", f"{tmp_path / 'cap.stl'}:silicone_red",
            "--thickness", "3", "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert "4 layers of 3 mm" in r.stdout
    assert run("verify", str(out)).returncode == 0


def test_component_off_the_surface_is_refused():
    r = run("plan", "--example", "figurine", "--component", "led5:500,500,500:0,0,1")
    assert r.returncode == 2
    assert "off the surface" in r.stderr and "Traceback" not in r.stderr
    r = run("plan", "--example", "figurine", "--component", "lamp:0,0,44:0,0,1")
    assert r.returncode == 2 and "not known" in r.stderr


def test_build_with_a_component_and_an_insert(tmp_path):
    out = tmp_path / "mold"
    from StackMold.core.examples import DEMO_EXTRAS
    led = DEMO_EXTRAS["figurine"]["component"][0]      # on the face, not 4 mm inside the head
    r = run("build", "--example", "figurine", "--component", led,
            "--insert", "0:top:20", "--out", str(out))
    assert r.returncode == 0, r.stderr
    plan = json.loads((out / "plan.json").read_text())
    assert [c["id"] for c in plan["components"]] == ["led5_1"]
    assert any(s["op"] in ("insert_component", "insert_fixture") for s in plan["steps"])
    stls = sorted(p.name for p in (out / "print").glob("*.stl"))
    assert any(n.startswith("F_") for n in stls) and any(n.startswith("I_") for n in stls)


def test_demo_writes_every_kind_of_output(tmp_path):
    out = tmp_path / "demo"
    r = run("demo", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout
    for f in ("laser/sheet_01.svg", "laser/sheet_01.dxf", "mold.step", "manual/index.html", "plan.json",
              "report.json", "small_parts.svg"):
        assert (out / f).is_file(), f
    assert list((out / "print").glob("F_*.stl")) and list((out / "print").glob("I_*.stl"))
    assert run("verify", str(out / "plan.json")).returncode == 0


def test_help_says_which_files_out_and_json_replace(capsys):
    with pytest.raises(SystemExit):
        cli.main(["build", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert ".stackmold-manifest.json" in out and "refused" in out
    with pytest.raises(SystemExit):
        cli.main(["plan", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "--overwrite" in out and "plan file StackMold wrote is replaced" in out


def test_build_into_a_folder_of_other_files_exits_2_and_keeps_them(tmp_path):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "notes.txt").write_text("keep me")
    r = run("build", "--example", "four-layer-ab", "--no-step", "--out", str(d))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "did not write" in r.stderr and str(d / "stackmold-mold") in r.stderr
    assert sorted(p.name for p in d.iterdir()) == ["notes.txt"]
